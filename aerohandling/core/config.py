"""Validated parameter files.

Every number in a parameter file is a :class:`Quantity`: a value with its SI unit and either
its ``source`` or ``estimate: true`` (with a ``note`` saying how it was estimated). Files are
YAML and are validated on load into typed pydantic models; any error names the file, the
field and what is allowed.

Example entry::

    mass: {value: 1400.0, unit: kg, source: "domain.md §2, C-segment synthesis"}
    roll_steer_front: {value: 0.0, unit: rad/rad, estimate: true, note: "no roll steer"}
"""

from __future__ import annotations

import copy
import functools
import hashlib
import math
import os
import reprlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    ValidationError,
    field_validator,
    model_validator,
)

from .catalog import CONFIG_DIR, shipped_names  # CONFIG_DIR: the shipped parameter files


class ConfigError(ValueError):
    """A parameter or campaign file is malformed; the message names file, field and rule."""


class Quantity(BaseModel):
    """A physical parameter: value in SI units, unit string, and provenance."""

    model_config = ConfigDict(extra="forbid")

    value: float
    unit: str = "1"
    source: str | None = None
    estimate: bool = False
    note: str | None = None

    @field_validator("value", mode="before")
    @classmethod
    def _not_bool(cls, v: Any) -> Any:
        if isinstance(v, bool):  # YAML true/false would pass as 1.0/0.0
            raise ValueError(f"value must be a number, got {v!r}")
        return v

    @model_validator(mode="after")
    def _provenance(self) -> Quantity:
        if not math.isfinite(self.value):
            raise ValueError(f"value must be finite, got {self.value}")
        if not self.source and not self.estimate:
            raise ValueError(
                "needs a 'source' or 'estimate: true' (every parameter has provenance)"
            )
        return self

    def __float__(self) -> float:
        return self.value


def _bounds(
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Callable[[Quantity], Quantity]:
    def check(q: Quantity) -> Quantity:
        v = q.value
        rules = []
        if gt is not None:
            rules.append(("> ", gt, v > gt))
        if ge is not None:
            rules.append((">= ", ge, v >= ge))
        if lt is not None:
            rules.append(("< ", lt, v < lt))
        if le is not None:
            rules.append(("<= ", le, v <= le))
        if not all(ok for _, _, ok in rules):
            allowed = " and ".join(f"{op}{lim:g}" for op, lim, _ in rules)
            raise ValueError(f"value {v:g} {q.unit} out of range: allowed {allowed}")
        return q

    return check


def bounded(
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """A :class:`Quantity` type whose value must satisfy the given bounds."""
    return Annotated[Quantity, AfterValidator(_bounds(gt=gt, ge=ge, lt=lt, le=le))]


Positive = bounded(gt=0.0)
NonNegative = bounded(ge=0.0)
Any_ = Quantity
Fraction = bounded(ge=0.0, le=1.0)


class Section(BaseModel):
    """Base of every typed parameter section: unknown fields are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    def values(self) -> dict[str, float]:
        """Flat mapping field -> SI value (nested sections are not included)."""
        return {k: v.value for k, v in self if isinstance(v, Quantity)}


M = TypeVar("M", bound=BaseModel)
T = TypeVar("T")


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring = 1, 8, 8, 120
_REPR.maxlong = _REPR.maxother = 120


def short_repr(value: Any) -> str:
    """``repr(value)`` shortened for a message: a huge list or nested value (YAML aliases can
    expand to millions of items) must not flood the terminal."""
    return _REPR.repr(value)


class _UniqueKeyLoader(yaml.SafeLoader):
    """safe_load that refuses a key given twice in one mapping: PyYAML keeps the last one
    silently, so ``seeds: 3`` followed later by ``seeds: 5`` would run 5 seeds."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # '<<: *anchor' keys may be overridden on purpose
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.get(key)
            except TypeError:
                continue  # an unhashable key: SafeLoader refuses it below with its own error
            if first is None:
                seen[key] = key_node.start_mark.line + 1
            else:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice (first on line {first})",
                    key_node.start_mark,
                )  # fmt: skip
        return super().construct_mapping(node, deep=deep)


def format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"{source}: invalid parameters"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        got = e.get("input")
        got_s = "" if isinstance(got, dict) else f" (got {short_repr(got)})"
        if e["type"] == "missing":
            msg = "missing required field"
            got_s = ""
        elif e["type"] == "extra_forbidden":
            msg = "unknown field"
        # a whole-file check names its own fields in the message
        lines.append(f"  field '{loc}': {msg}{got_s}" if loc else f"  {msg}{got_s}")
    return "\n".join(lines)


def validate_mapping(data: Any, model: type[M], source: str) -> M:
    """Validate an already-parsed mapping, wrapping errors in :class:`ConfigError`."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping at top level, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source)) from None


def read_yaml(path: str | Path) -> Any:
    """The parsed content of a YAML file (a fresh copy: callers may change it). A file is
    parsed once per version (path, size, mtime, ctime, inode): a campaign builds the same
    vehicle, aero and profile files into every batch, and parsing costs ~50 ms a file."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p} is a folder: give a YAML file")
    if not p.is_file():
        raise ConfigError(f"{p}: file not found")
    try:
        st = p.stat()
    except OSError:
        return _parse_yaml(p)
    version = (str(p.resolve()), st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino)
    return copy.deepcopy(_parse_yaml_version(p, version))


@functools.lru_cache(maxsize=256)
def _parse_yaml_version(p: Path, version: tuple) -> Any:
    return _parse_yaml(p)


def _parse_yaml(p: Path) -> Any:
    try:
        with p.open(encoding="utf-8") as fh:
            return yaml.load(fh, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as err:
        raise ConfigError(f"{p}: not valid YAML: {err}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{p}: not UTF-8 text (byte {err.object[err.start]:#04x} at offset {err.start}); "
            "save the file as UTF-8"
        ) from None


def load_config(path: str | Path, model: type[M]) -> M:
    """Load and validate a YAML parameter file into ``model``."""
    return validate_mapping(read_yaml(path), model, str(path))


def build_from_sections(
    factory: Callable[..., T], units: Mapping[str, str], source: str, *sections: Section
) -> T:
    """``factory(**values)`` of the quantities of ``sections`` (SI values), each unit first
    checked against ``units`` (field -> unit). ConfigError naming ``source`` and the field for
    a wrong unit, or with the factory's own message (a ValueError naming the parameter and
    its range) for a value it refuses."""
    values: dict[str, float] = {}
    for part in sections:
        for key, q in part:
            if isinstance(q, Quantity) and q.unit != units[key]:
                raise ConfigError(
                    f"{source}: field '{key}': unit must be {units[key]!r}, got {q.unit!r}"
                )
        values.update(part.values())
    try:
        return factory(**values)
    except ValueError as err:
        raise ConfigError(f"{source}: {err}") from None


def config_path(*parts: str) -> Path:
    """Path of a shipped parameter file, e.g. ``config_path("vehicles", "hatchback.yaml")``."""
    return CONFIG_DIR.joinpath(*parts)


def shipped_file(name_or_path: str | os.PathLike, folder: str, what: str) -> Path:
    """The file behind a command-line value that takes a file or a shipped name: a bare name
    (no suffix, no folder, not an existing file) is ``configs/<folder>/<name>.yaml``.

    ConfigError naming the value and listing the shipped names (``what``: e.g. ``campaign``)
    for an unknown name or a missing file."""
    p = Path(os.fspath(name_or_path)).expanduser()
    if p.is_file():
        return p
    names = shipped_names(folder)
    if p.suffix == "" and not p.parent.parts:
        if p.name in names:
            return config_path(folder, f"{p.name}.yaml")
        raise ConfigError(
            f"unknown {what} {p.name!r}: not a file, and the shipped {what}s "
            f"(configs/{folder}/) are {names}"
        )
    if p.is_dir():
        raise ConfigError(f"{p} is a folder: give a {what} file (or a shipped {what}: {names})")
    raise ConfigError(f"{p}: file not found (or give a shipped {what}: {names})")


YAML_SUFFIXES = (".yaml", ".yml")


def is_yaml_path(value: object) -> bool:
    """True for a path (str or os.PathLike) ending in .yaml or .yml: where a shipped name is
    accepted, such a value means a user's parameter file instead."""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    return isinstance(value, str) and value.lower().endswith(YAML_SUFFIXES)


def resolve_path(value: str | os.PathLike, base_dir: str | Path | None = None) -> Path:
    """``value`` as an absolute path: a relative one is taken relative to ``base_dir``
    (default: the working directory); ``~`` is expanded."""
    p = Path(os.fspath(value)).expanduser()
    if not p.is_absolute():
        p = Path(base_dir or ".") / p
    return p.resolve()


def file_sha256(path: str | Path) -> str:
    """SHA-256 of the file's bytes, hex (what ``sha256sum`` prints)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
