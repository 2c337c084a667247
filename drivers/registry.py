"""Drivers by name, for campaigns and the CLI.

A driver type is a built-in name (:data:`BUILTIN_DRIVERS`), a ``module:Class`` (any
importable class or factory, e.g. ``mypkg.drivers:MyDriver``), or a name registered by an
installed distribution in the entry point group ``aerohandling.drivers`` (name -> class or
factory). A class or factory is called with the campaign's driver ``options`` as keyword
arguments (plus ``profile=`` and ``path=`` when the campaign sets them) and must return an
object satisfying :class:`~aerohandling.drivers.base.Driver` (checked; the error names the
type and what is missing). See docs/extending.md.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from aerohandling.core.plugins import Plugin, PluginError, discover, resolve

from .base import BatchDriver, Driver, PerCarDriver

BUILTIN_DRIVERS = ("mpc", "two_point", "crossover", "learned", "open_loop")
ENTRY_POINT_GROUP = "aerohandling.drivers"


class OpenLoopDriver:
    """Zero action: hands on the wheel, no correction (open-loop scenarios such as the weave,
    where the environment steers itself)."""

    name = "open_loop"
    privileged = False

    def reset(self, info: dict[str, Any], seed: int | None = None) -> None:
        return None

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)


def build_driver(
    kind: str,
    profile: str | None = None,
    path: str | None = None,
    options: dict[str, Any] | None = None,
    name: str | None = None,
) -> Driver:
    """A fresh driver of type ``kind`` ('mpc', 'two_point', 'crossover', 'learned',
    'open_loop', a ``module:Class`` or an ``aerohandling.drivers`` entry point name);
    ``profile`` names a human driver profile (for 'mpc': an MPC profile such as
    'human_like', ``configs/drivers/mpc/``), ``path`` a learned policy file, ``options`` the
    driver's own options."""
    options = dict(options or {})
    if kind == "open_loop":
        drv: Any = OpenLoopDriver()
    elif kind == "mpc":
        from .mpc import MPCDriver, MPCOptions

        if profile is not None:  # a named MPC profile (configs/drivers/mpc/), options override
            drv = MPCDriver.from_profile(profile, **options)
        else:
            drv = MPCDriver(options=MPCOptions(**options))
    elif kind in ("two_point", "crossover"):
        from .human import make_human_driver

        drv = make_human_driver(kind, profile=profile, **options)
    elif kind == "learned":
        from .learned import LearnedDriver

        drv = LearnedDriver(path, **options) if path else LearnedDriver(**options)
    else:
        drv = _build_custom(load_driver_type(kind), profile, path, options)
    if name:
        drv.name = name
    return drv


def build_batch_driver(
    kind: str,
    n: int,
    profile: str | None = None,
    path: str | None = None,
    options: dict[str, Any] | None = None,
    name: str | None = None,
) -> BatchDriver:
    """A driver of type ``kind`` (as :func:`build_driver`) for ``n`` cars: the driver itself
    when it is a :class:`~aerohandling.drivers.base.BatchDriver`, else a
    :class:`~aerohandling.drivers.base.PerCarDriver` of ``n`` fresh instances."""
    if int(n) < 1:
        raise ValueError(f"a batch driver needs n >= 1 cars, got {n}")
    first = build_driver(kind, profile, path, options, name)
    if isinstance(first, BatchDriver):
        return first
    if kind in _STATELESS and type(first) is _STATELESS[kind]():
        # no per-episode state: one instance serves every car (a policy loads in ~0.3 s)
        return PerCarDriver([first] * int(n))
    rest = [build_driver(kind, profile, path, options, name) for _ in range(int(n) - 1)]
    return PerCarDriver([first, *rest])


def _learned_type() -> type:
    from .learned import LearnedDriver

    return LearnedDriver


#: built-in types whose act depends on the observation alone (shared across cars)
_STATELESS = {"open_loop": lambda: OpenLoopDriver, "learned": _learned_type}


def driver_types() -> list[str]:
    """The built-in driver types and the names registered in ``aerohandling.drivers``."""
    extra = sorted(n for n in discover(ENTRY_POINT_GROUP) if n not in BUILTIN_DRIVERS)
    return [*BUILTIN_DRIVERS, *extra]


def load_driver_type(kind: str) -> Plugin:
    """The class or factory of a custom driver type (``module:Class`` or an entry point name).

    Loads it and checks what can be checked before building one: it is callable and, for a
    class, defines ``reset`` and ``act``. PluginError (a ValueError) naming ``kind`` otherwise.
    """
    plugin = resolve(kind, ENTRY_POINT_GROUP, "driver type", BUILTIN_DRIVERS)
    obj = plugin.obj
    if not callable(obj):
        raise PluginError(
            f"driver type {kind!r}: {plugin.target} is a {type(obj).__name__}, not a driver "
            "class or a factory returning a driver"
        )
    if inspect.isclass(obj):
        missing = [m for m in ("reset", "act") if not callable(getattr(obj, m, None))]
        if missing:
            raise PluginError(
                f"driver type {kind!r}: class {plugin.target} does not satisfy the Driver "
                f"protocol (aerohandling.drivers.base.Driver): no method(s) {missing}; a "
                "driver has name: str, privileged: bool, reset(info, seed) and "
                "act(observation, info)"
            )
    return plugin


def driver_source(kind: str) -> dict[str, str]:
    """Where a driver type comes from, for a stored run: {} for built-ins, else ``target``
    (``module:attr``) and, for an entry point, ``distribution`` (name and version)."""
    return {} if kind in BUILTIN_DRIVERS else load_driver_type(kind).source()


def check_driver(obj: object, kind: str) -> None:
    """PluginError naming ``kind`` and every missing or wrong member unless ``obj`` satisfies
    :class:`~aerohandling.drivers.base.Driver` (name: str, privileged: bool, reset and act)."""
    problems = []
    for attr, typ in (("name", str), ("privileged", bool)):
        if not hasattr(obj, attr):
            problems.append(f"no attribute {attr!r} ({typ.__name__})")
        elif not isinstance(getattr(obj, attr), typ):
            problems.append(f"{attr!r} must be a {typ.__name__}, got {getattr(obj, attr)!r}")
    for m, sig in (("reset", "reset(info, seed=None)"), ("act", "act(observation, info)")):
        if not callable(getattr(obj, m, None)):
            problems.append(f"no method {sig}")
    if problems:
        raise PluginError(
            f"driver type {kind!r} built a {type(obj).__module__}.{type(obj).__qualname__} "
            "that does not satisfy the Driver protocol (aerohandling.drivers.base.Driver): "
            + "; ".join(problems)
        )


def _build_custom(
    plugin: Plugin, profile: str | None, path: str | None, options: dict[str, Any]
) -> Any:
    kwargs = dict(options)
    if profile is not None:
        kwargs["profile"] = profile
    if path is not None:
        kwargs["path"] = path
    try:
        inspect.signature(plugin.obj).bind(**kwargs)
    except TypeError as err:  # options that do not fit: name them before calling user code
        raise PluginError(
            f"driver type {plugin.name!r}: {plugin.target} does not take the options "
            f"{sorted(kwargs)}: {err}"
        ) from None
    except ValueError:  # no signature (some builtins): just call it
        pass
    drv = plugin.obj(**kwargs)
    check_driver(drv, plugin.name)
    return drv
