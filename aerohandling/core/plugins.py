"""User extensions: objects named ``module:attribute`` or registered as entry points.

Two ways to hand the framework an object it does not ship (a driver class, a metric):

- ``"mypkg.drivers:MyDriver"``: import ``mypkg.drivers`` (it must be importable: installed, or
  on ``sys.path``/``PYTHONPATH``) and take its attribute ``MyDriver`` (dotted attributes such
  as ``Outer.Inner`` work);
- a bare name registered by an installed distribution in an entry point group
  (``aerohandling.drivers``, ``aerohandling.metrics``), discovered with the standard
  :func:`importlib.metadata.entry_points`, e.g. in the plugin's ``pyproject.toml``::

      [project.entry-points."aerohandling.drivers"]
      lane_keeper = "mypkg.drivers:LaneKeeper"

Built-in names always win over an entry point of the same name. Every error names the value
as given and what is allowed.
"""

from __future__ import annotations

import importlib
import re
import sys
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

_DOTTED = r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*"
_REF = re.compile(rf"^(?P<module>{_DOTTED}):(?P<attr>{_DOTTED})$")


class PluginError(ValueError):
    """A ``module:attribute`` or entry point that cannot be loaded or is of the wrong kind."""


@dataclass(frozen=True)
class Plugin:
    """A loaded extension object.

    ``name``: the value as given (``module:attr`` or the entry point name); ``obj``: the
    object; ``target``: ``module:qualname`` it was loaded from; ``distribution``:
    ``"<dist> <version>"`` of the entry point's distribution (None for ``module:attr``).
    """

    name: str
    obj: Any
    target: str
    distribution: str | None = None

    def source(self) -> dict[str, str]:
        """What a stored run records about where this object came from."""
        out = {"target": self.target}
        if self.distribution:
            out["distribution"] = self.distribution
        return out


def is_object_ref(value: object) -> bool:
    """True when ``value`` is written as ``module:attribute`` (it holds a colon)."""
    return isinstance(value, str) and ":" in value


def load_object(ref: str, what: str) -> Plugin:
    """Import ``module`` and return ``module.attr`` of ``ref = "module:attr"``.

    ``what`` names the kind of object in errors (e.g. "driver type").
    """
    m = _REF.match(ref.strip())
    if not m:
        raise PluginError(
            f"{what} {ref!r}: expected 'module:attribute' such as 'mypkg.drivers:MyDriver'"
        )
    mod_name, attr = m["module"], m["attr"]
    try:
        obj: Any = importlib.import_module(mod_name)
    except ImportError as err:
        raise PluginError(
            f"{what} {ref!r}: cannot import module {mod_name!r} ({type(err).__name__}: {err}); "
            "it must be installed or on sys.path"
        ) from err
    for part in attr.split("."):
        if not hasattr(obj, part):
            public = sorted(n for n in dir(obj) if not n.startswith("_"))
            raise PluginError(
                f"{what} {ref!r}: {getattr(obj, '__name__', mod_name)!r} has no attribute "
                f"{part!r} (it has {public[:20]}{' and more' if len(public) > 20 else ''})"
            )
        obj = getattr(obj, part)
    return Plugin(ref, obj, f"{mod_name}:{attr}")


_DISCOVERED: dict[tuple[str, tuple[str, ...]], dict[str, list[EntryPoint]]] = {}


def discover(group: str) -> dict[str, list[EntryPoint]]:
    """Entry points of ``group`` by name (distinct values only; one list per name).

    Cached per ``sys.path``: adding a folder to ``sys.path`` finds what it holds.
    """
    key = (group, tuple(sys.path))
    if key not in _DISCOVERED:
        found: dict[str, list[EntryPoint]] = {}
        for ep in entry_points(group=group):
            same = found.setdefault(ep.name, [])
            if all(e.value != ep.value for e in same):  # one dist seen on two paths: once
                same.append(ep)
        _DISCOVERED[key] = found
    return _DISCOVERED[key]


def clear_cache() -> None:
    """Forget discovered entry points (for a process that installs plugins as it runs)."""
    _DISCOVERED.clear()


def _dist(ep: EntryPoint) -> str | None:
    dist = getattr(ep, "dist", None)
    return None if dist is None else f"{dist.metadata['Name']} {dist.version}"


def load_entry_point(group: str, name: str, what: str) -> Plugin | None:
    """The object registered as ``name`` in ``group``; None when nothing is registered."""
    eps = discover(group).get(name)
    if not eps:
        return None
    if len(eps) > 1:
        given = [f"{e.value} ({_dist(e)})" for e in eps]
        raise PluginError(
            f"{what} {name!r}: entry point group {group!r} registers it more than once: {given}; "
            "uninstall one, or name the object as 'module:attribute'"
        )
    ep = eps[0]
    try:
        obj = ep.load()
    except Exception as err:  # a plugin's import can fail in any way: say which one failed
        raise PluginError(
            f"{what} {name!r}: entry point '{ep.name} = {ep.value}' in group {group!r} "
            f"({_dist(ep)}) failed to load: {type(err).__name__}: {err}"
        ) from err
    return Plugin(name, obj, ep.value.replace(" ", ""), _dist(ep))


def resolve(value: str, group: str, what: str, builtins: list[str] | tuple[str, ...]) -> Plugin:
    """``value`` as ``module:attr`` or as an entry point name of ``group`` (``value`` must not
    be one of the ``builtins``, which the caller handles); PluginError listing what is allowed
    otherwise."""
    if is_object_ref(value):
        return load_object(value, what)
    plugin = load_entry_point(group, value, what) if isinstance(value, str) else None
    if plugin is None:
        registered = sorted(n for n in discover(group) if n not in builtins)
        raise PluginError(
            f"unknown {what} {value!r}: allowed {list(builtins)}"
            + (f", the registered {registered}" if registered else "")
            + f" (entry point group {group!r}), or 'module:attribute'"
        )
    return plugin


__all__ = [
    "Plugin",
    "PluginError",
    "clear_cache",
    "discover",
    "is_object_ref",
    "load_entry_point",
    "load_object",
    "resolve",
]
