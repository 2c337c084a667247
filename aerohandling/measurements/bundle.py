"""Measurement bundles (``aerohandling-measurement/1``, data/FORMAT.md §1).

A bundle is ``NAME.csv`` or ``NAME.csv.gz`` plus the sidecar ``NAME.json``. Column ``t`` is
time (s) from the start of its run, optional column ``run`` (string) splits several runs, every
other column is a signal named in the sidecar. :func:`load_bundle` validates and refuses bad
bundles with a :class:`BundleError` naming the file, the field, column or run, and what is
allowed.

Units are honoured: each signal's declared ``unit`` (and each ``X_unit`` beside a sidecar
number ``X``, e.g. ``runs.*.amplitude_unit``) is converted to the contract's SI unit
(:data:`CONTRACT`, table in :mod:`.units`); what :func:`load_bundle` returns is SI, and
:attr:`Bundle.conversions` records every conversion it made. A unit it does not know, or one of
the wrong dimension, is refused with the allowed ones.
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError

from aerohandling.core.config import short_repr
from aerohandling.core.files import atomic_write_bytes, atomic_write_text

from . import units as U

FORMAT = "aerohandling-measurement/1"


def forced_oscillation_signals() -> dict[str, dict[str, str]]:
    """The sidecar ``signals`` of a forced-oscillation bundle (FORMAT.md §1): inputs z (m,
    up) and theta (rad, nose up), outputs CX, CZ, CMY; a fresh copy for each bundle."""
    return {
        "t": {"unit": "s"},
        "z": {"unit": "m", "role": "input"},
        "theta": {"unit": "rad", "role": "input"},
        "CX": {"unit": "1", "role": "output"},
        "CZ": {"unit": "1", "role": "output"},
        "CMY": {"unit": "1", "role": "output"},
    }


KINDS = ("forced_oscillation", "vehicle_test", "load_time_series")
#: Signals a bundle of each kind must have (FORMAT.md §1 table; optional ones are not listed).
REQUIRED_SIGNALS: dict[str, tuple[str, ...]] = {
    "forced_oscillation": ("z", "theta", "CZ", "CMY"),
    "vehicle_test": ("delta_sw", "v", "r", "ay"),
    "load_time_series": ("CY", "CMZ", "CMX"),
}
#: The contract's SI unit of each signal of a kind (FORMAT.md §1); ``p_*`` pressures of a
#: load series are Pa or dimensionless (pressure coefficients); ``t`` is s in every kind.
CONTRACT: dict[str, dict[str, str]] = {
    "forced_oscillation": {"z": "m", "theta": "rad", "CX": "1", "CZ": "1", "CMY": "1"},
    "vehicle_test": {
        "delta_sw": "rad",
        "v": "m/s",
        "r": "rad/s",
        "ay": "m/s^2",
        "ax": "m/s^2",
        "phi": "rad",
        "T_sw": "N m",
        "y": "m",
        # optional (issue #13): ISO 8855 roll rate p (about x, right side down +), pitch rate
        # q (about y, nose down +), sideslip at the CG beta = atan(vy / vx) (left +) and the
        # road-wheel angle delta (left +)
        "p": "rad/s",
        "q": "rad/s",
        "beta": "rad",
        "delta": "rad",
    },
    "load_time_series": {"CY": "1", "CMZ": "1", "CMX": "1"},
}
#: Plausible magnitude of a signal in SI (|x| <= bound; docs/data_formats.md): a value beyond
#: it is a wrong unit or a broken sensor, refused before anything is fitted.
BOUNDS: dict[str, float] = {
    "z": 1.0,  # m: shaker heave
    "theta": 1.0,  # rad: shaker pitch (57 deg)
    "delta_sw": 20.0,  # rad: steering-wheel angle (about 3 turns each way)
    "v": 150.0,  # m/s
    "r": 10.0,  # rad/s
    "ay": 200.0,  # m/s^2 (20 g: raw IMU spikes included)
    "ax": 200.0,  # m/s^2
    "phi": 1.5,  # rad: roll
    "T_sw": 200.0,  # N m: steering torque
    "p": 10.0,  # rad/s: roll rate (as r)
    "q": 10.0,  # rad/s: pitch rate
    "beta": 1.6,  # rad: sideslip, |atan(vy / vx)| <= pi / 2
    "delta": 1.0,  # rad: road-wheel angle (57 deg; lock is ~0.7 rad)
}
COEFFICIENT_BOUND = 100.0  # |C| of any dimensionless signal (force/moment/pressure coefficient)
MAX_ABS = 1e6  # |x| in SI of any other signal, t included
#: Signals that must move for identification (a constant one carries no information).
MUST_VARY: dict[str, tuple[str, ...]] = {
    "forced_oscillation": ("z", "theta", "CZ", "CMY"),
    "vehicle_test": ("delta_sw", "r", "ay"),  # a constant speed is a valid test
    "load_time_series": ("CY", "CMZ", "CMX"),
}
RESERVED = ("t", "run")
SINGLE_RUN_ID = "0"


class BundleError(ValueError):
    """A measurement bundle is malformed; the message names file, column or run, and rule."""


@dataclass(frozen=True)
class Run:
    """One run: ``t`` (n,) s from its start, ``signals`` name -> (n,) float64, sidecar ``meta``."""

    id: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return self.t.size


@dataclass(frozen=True)
class Bundle:
    """A validated measurement bundle, every value in SI.

    ``signals[name]["unit"]`` is the SI unit of the values; where the sidecar declared
    another, ``signals[name]["declared_unit"]`` keeps it. ``conversions`` lists each
    conversion :func:`load_bundle` made: ``{"field", "declared_unit", "unit", "scale"}``
    (``si = declared * scale``)."""

    path: Path
    sidecar_path: Path
    kind: str
    description: str
    sample_rate_hz: float
    signals: dict[str, dict[str, Any]]
    body: dict[str, Any]
    vehicle: dict[str, Any]
    runs: dict[str, Run]
    sidecar: dict[str, Any]
    conversions: list[dict[str, Any]] = field(default_factory=list)

    @property
    def run_ids(self) -> list[str]:
        return list(self.runs)

    @property
    def signal_names(self) -> list[str]:
        """Data signals (sidecar names without ``t`` and ``run``)."""
        return [s for s in self.signals if s not in RESERVED]

    def concatenated(self, name: str) -> np.ndarray:
        """One signal over all runs, end to end."""
        return np.concatenate([r.signals[name] for r in self.runs.values()])


def bundle_paths(path: str | Path) -> tuple[Path, Path]:
    """(data file, sidecar) of a bundle given NAME, NAME.csv, NAME.csv.gz or NAME.json."""
    p = Path(path)
    if p.is_dir():
        raise BundleError(
            f"{p} is a folder: give a bundle, NAME.csv or NAME.csv.gz with NAME.json beside it"
        )
    name = p.name
    for suffix in (".csv.gz", ".csv", ".json"):
        if name.endswith(suffix):
            stem = p.with_name(name[: -len(suffix)])
            break
    else:
        stem = p
    sidecar = stem.with_name(stem.name + ".json")
    if name.endswith((".csv", ".csv.gz")):
        data = p
    else:
        cands = [stem.with_name(stem.name + s) for s in (".csv", ".csv.gz")]
        found = [c for c in cands if c.is_file()]
        if len(found) > 1:
            raise BundleError(f"{stem}: both {found[0].name} and {found[1].name} exist; name one")
        data = found[0] if found else cands[0]
    return data, sidecar


# ----------------------------------------------------------------------------- sidecar model


def _num(rule: str, **limits: float) -> Any:
    """A finite JSON number (not a bool, not a string) within ``limits``; ``rule`` says what
    is allowed, with the unit, for the error message."""
    return Annotated[float, Strict(), Field(allow_inf_nan=False, description=rule, **limits)]


def _opt(rule: str, **limits: float) -> Any:
    """:func:`_num`, or absent / null."""
    return Annotated[
        float | None, Strict(), Field(allow_inf_nan=False, description=rule, **limits)
    ]  # fmt: skip


class _Section(BaseModel):
    # free fields are allowed (FORMAT.md: "add fields freely"); known ones are typed
    model_config = ConfigDict(extra="allow")


class SignalMeta(_Section):
    unit: Annotated[str | None, Field(description="a unit string such as 'm' or 'deg'")] = None
    role: Annotated[str | None, Field(description="a string ('input' or 'output')")] = None


class BodyMeta(_Section):
    L_m: _opt("a number > 0 and <= 100 (m)", gt=0, le=100) = None
    A_m2: _opt("a number > 0 and <= 100 (m^2)", gt=0, le=100) = None
    V_m3: _opt("a number > 0 and <= 1000 (m^3)", gt=0, le=1000) = None
    IV_m5: _opt("a number > 0 and <= 1e4 (m^5)", gt=0, le=1e4) = None
    rho_kgm3: _opt("a number > 0 and <= 2000 (kg/m^3)", gt=0, le=2000) = None
    U_mps: _opt("a number > 0 and <= 150 (m/s)", gt=0, le=150) = None


class RunMeta(_Section):
    motion: Annotated[Literal["heave", "pitch"] | None, Field(description="'heave' or 'pitch'")] = (
        None
    )
    f_hz: _opt("a number >= 0 and <= 1e4 (Hz; 0 = static run)", ge=0, le=1e4) = None
    amplitude: _opt("a finite number (in amplitude_unit; m or rad by default)") = None
    amplitude_unit: Annotated[str | None, Field(description="a unit string")] = None
    U_mps: _opt("a number > 0 and <= 150 (m/s)", gt=0, le=150) = None


class VehicleMeta(_Section):
    name: Annotated[str | None, Field(description="a string")] = None
    wheelbase_m: _opt("a number > 0 and <= 20 (m)", gt=0, le=20) = None
    a_m: _opt("a number > 0 and <= 20 (m, CG to front axle)", gt=0, le=20) = None
    yaw_radius_of_gyration_m: _opt("a number > 0 and <= 20 (m)", gt=0, le=20) = None
    steering_ratio: _opt("a number > 1 and <= 40 (steering-wheel / road-wheel angle)", gt=1,
                         le=40) = None  # fmt: skip
    mass_kg: _opt("a number > 0 and <= 1e5 (kg)", gt=0, le=1e5) = None
    yaw_inertia_kgm2: _opt("a number > 0 and <= 1e7 (kg m^2)", gt=0, le=1e7) = None


class Sidecar(BaseModel):
    """The sidecar ``NAME.json`` (FORMAT.md §1), free fields allowed."""

    model_config = ConfigDict(extra="allow")

    format: Annotated[Literal[FORMAT], Field(description=f"'{FORMAT}'")]  # type: ignore[valid-type]
    kind: Annotated[
        Literal["forced_oscillation", "vehicle_test", "load_time_series"],
        Field(description=f"one of {', '.join(KINDS)}"),
    ]
    description: Annotated[str, Field(description="a string")] = ""
    sample_rate_hz: _num("a number > 0 and <= 1e6 (Hz)", gt=0, le=1e6)
    signals: Annotated[
        dict[str, SignalMeta],
        Field(min_length=1, description="a non-empty object name -> {unit, role}"),
    ]
    body: Annotated[BodyMeta, Field(description="an object")] = BodyMeta()
    runs: Annotated[dict[str, RunMeta], Field(description="an object run id -> {...}")] = {}
    vehicle: Annotated[VehicleMeta, Field(description="an object")] = VehicleMeta()


_SECTIONS: dict[str, type[BaseModel]] = {
    "body": BodyMeta,
    "vehicle": VehicleMeta,
    "runs": RunMeta,
    "signals": SignalMeta,
}


def _rule(loc: tuple[Any, ...]) -> str | None:
    """What the field at ``loc`` allows (its description), or None for a free field."""
    top = Sidecar.model_fields.get(str(loc[0]))
    if top is None:
        return None
    if len(loc) == 1:
        return top.description
    sec = _SECTIONS.get(str(loc[0]))
    if sec is None:
        return None
    keyed = loc[0] in ("runs", "signals")  # loc: (section, id, field)
    if keyed and len(loc) == 2:
        return "an object" if loc[0] == "runs" else "an object {unit, role}"
    f = sec.model_fields.get(str(loc[2 if keyed else 1]))
    return None if f is None else f.description


def _sidecar_error(sidecar: Path, err: ValidationError) -> BundleError:
    errs = err.errors()
    e = errs[0]
    loc = ".".join(str(p) for p in e["loc"])
    rule = _rule(e["loc"]) or e["msg"]
    got = "it is missing" if e["type"] == "missing" else f"got {e['input']!r}"
    more = f" (and {len(errs) - 1} more problem(s))" if len(errs) > 1 else ""
    return BundleError(f"{sidecar}: field '{loc}' must be {rule}; {got}{more}")


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key(s) {dup}")
    return dict(pairs)


def _non_finite(obj: Any, path: str) -> str | None:
    """Path of the first non-finite number in a JSON value (free fields too), or None."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return path
    if isinstance(obj, dict):
        items: Any = obj.items()
    elif isinstance(obj, list):
        items = enumerate(obj)
    else:
        return None
    for k, v in items:
        hit = _non_finite(v, f"{path}.{k}" if path else str(k))
        if hit:
            return hit
    return None


def _decode(path: Path, raw: bytes, what: str) -> str:
    """UTF-8 text (a byte-order mark is dropped) or a BundleError saying where it is not."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        hint = " (it looks gzip-compressed: name it NAME.csv.gz)" if raw[:2] == b"\x1f\x8b" else ""
        raise BundleError(
            f"{path}: {what} is not UTF-8 text: byte 0x{raw[err.start]:02x} at offset "
            f"{err.start}{hint}; save it as UTF-8"
        ) from None


def _read_sidecar(sidecar: Path, data: Path) -> tuple[dict[str, Any], Sidecar]:
    if not sidecar.is_file():
        raise BundleError(f"{data}: sidecar {sidecar.name} not found beside it")
    try:
        raw = sidecar.read_bytes()
    except OSError as err:
        raise BundleError(f"{sidecar}: cannot read the sidecar: {err.strerror or err}") from None
    text = _decode(sidecar, raw, "the sidecar")
    try:
        meta = json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except ValueError as err:  # JSONDecodeError is a ValueError, so are duplicate keys
        raise BundleError(f"{sidecar}: not valid JSON: {err}") from None
    if not isinstance(meta, dict):
        raise BundleError(
            f"{sidecar}: expected a JSON object at top level, got {type(meta).__name__}"
        )
    try:
        model = Sidecar.model_validate(meta)
    except ValidationError as err:
        raise _sidecar_error(sidecar, err) from None
    for key in ("body", "runs", "vehicle"):
        hit = _non_finite(meta.get(key), key)
        if hit:
            raise BundleError(f"{sidecar}: field '{hit}' must be a finite number; got NaN/inf")
    return meta, model


# ----------------------------------------------------------------------------- units


def _expected_si(kind: str, name: str) -> tuple[str, ...]:
    """SI unit(s) the contract fixes for signal ``name`` of ``kind``; () if it fixes none."""
    if name == "t":
        return ("s",)
    if kind == "load_time_series" and name.startswith("p_"):
        return ("Pa", "1")
    si = CONTRACT[kind].get(name)
    return (si,) if si else ()


def _allowed_text(si: Sequence[str]) -> str:
    if not si:
        return "known units: " + ", ".join(U.UNITS)
    return ", ".join(u for s in si for u in U.allowed(U.dimension_of(s)))


def _conversion(
    where: str, what: str, declared: Any, expected: Sequence[str]
) -> tuple[str, float, str | None]:
    """(SI unit, factor to it, the declared spelling or None) of ``declared`` for a value
    whose contract unit is one of ``expected`` (any known unit if empty); BundleError naming
    ``where`` and ``what`` if the unit is unknown or of another dimension."""
    if declared is None:
        return (expected[0] if expected else "1"), 1.0, None  # undeclared: the contract unit
    if not isinstance(declared, str):
        raise BundleError(f"{where}: {what} must be a unit string, got {declared!r}")
    if U.normalise(declared) in ("1/s", "s^-1") and "rad/s" in expected:
        return "rad/s", 1.0, declared  # a yaw rate declared "1/s": rad/s in SI (rad is 1)
    u = U.lookup(declared)
    if u is None:
        raise BundleError(
            f"{where}: {what} {declared!r} is not a known unit; allowed: {_allowed_text(expected)}"
        )
    if u.si == "1" and "rad" in expected and u.scale == 1.0:
        return "rad", 1.0, declared  # an angle declared "1": rad is 1 in SI
    if expected and u.si not in expected:
        dims = " or ".join(f"{s} ({U.dimension_of(s)})" for s in expected)
        raise BundleError(
            f"{where}: {what} {declared!r} is of dimension {u.dimension}, the contract's unit is "
            f"{dims}; allowed: {_allowed_text(expected)}"
        )
    return u.si, u.scale, declared


def _bound(kind: str, name: str, si: str) -> float:
    if name in BOUNDS and name in CONTRACT[kind]:
        return BOUNDS[name]
    if si == "1" and name in CONTRACT[kind]:
        return COEFFICIENT_BOUND
    return MAX_ABS


def _convert_meta(
    section: dict[str, Any], path: str, sidecar: Path, expected: Mapping[str, Sequence[str]]
) -> list[dict[str, Any]]:
    """Convert, in place, every number ``X`` of ``section`` that has a unit ``X_unit`` beside
    it to SI (``expected`` gives the SI unit a field must have); return the conversions."""
    done = []
    for key in [k for k in section if k.endswith("_unit")]:
        base = key.removesuffix("_unit")
        if base not in section:
            continue
        val = section[base]
        si, scale, declared = _conversion(
            str(sidecar), f"field '{path}.{key}'", section[key], expected.get(base, ())
        )
        if isinstance(val, (int, float)) and not isinstance(val, bool):
            section[base] = float(val) * scale
        section[key] = si
        if declared is not None and U.normalise(declared) != si:
            done.append({"field": f"{path}.{base}", "declared_unit": declared, "unit": si,
                         "scale": scale})  # fmt: skip
    return done


# ----------------------------------------------------------------------------- data file


def _read_table(data: Path) -> tuple[list[str], list[list[str]]]:
    if not data.is_file():
        raise BundleError(f"{data}: data file not found")
    try:
        raw = data.read_bytes()
    except OSError as err:
        raise BundleError(f"{data}: cannot read the data file: {err.strerror or err}") from None
    if data.name.endswith(".gz"):
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as err:  # BadGzipFile is an OSError
            raise BundleError(
                f"{data}: not a readable gzip file ({err or type(err).__name__}): it is corrupt "
                "or truncated; copy it again"
            ) from None
    text = _decode(data, raw, "the data file")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = list(reader)
    except csv.Error as err:
        raise BundleError(f"{data}: not readable as CSV at line {reader.line_num}: {err}") from None
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise BundleError(f"{data}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
    if header and header[0].startswith("#"):
        raise BundleError(
            f"{data}: line 1 is a comment ({header[0][:40]!r}...): the first line must be the "
            "header (t and the signal names, comma-separated); put notes in the sidecar's "
            "'description'"
        )
    if len(header) == 1:  # a tab- or semicolon-separated export reads as one column
        seps = [
            name for sep, name in ((";", "';'"), ("\t", "tab"), ("|", "'|'")) if sep in header[0]
        ]
        if seps:
            raise BundleError(
                f"{data}: the header {short_repr(header[0])} is one column separated by "
                f"{seps[0]}: a bundle's data file is comma-separated with '.' as the decimal "
                "point (docs/data_formats.md §1); convert it"
            )
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise BundleError(f"{data}: duplicate column(s) {dup} in the header")
    body = rows[1:]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise BundleError(
                f"{data}: row {i + 2} has {len(r)} fields, the header has {len(header)}"
            )
    return header, body


def _to_float(data: Path, name: str, values: Sequence[str], row0: Sequence[int]) -> np.ndarray:
    try:
        return np.asarray(values, dtype=np.float64)
    except ValueError:
        for k, v in enumerate(values):
            try:
                float(v)
            except ValueError:
                raise BundleError(
                    f"{data}: column '{name}' is not numeric: {v!r} at row {row0[k] + 2}"
                ) from None
        raise  # pragma: no cover


# ----------------------------------------------------------------------------- load


def load_bundle(
    path: str | Path,
    *,
    min_samples: int = 16,
    min_runs: int = 1,
    rate_tolerance: float = 0.01,
) -> Bundle:
    """Read and validate a measurement bundle; every value comes back in SI.

    Args:
        path: NAME, NAME.csv, NAME.csv.gz or NAME.json.
        min_samples: fewest samples a run may have.
        min_runs: fewest runs the bundle may have.
        rate_tolerance: allowed relative deviation of each time step from 1/sample_rate_hz
            (the mean step must match within a tenth of it).
    Raises:
        BundleError: on anything FORMAT.md §1 does not allow: a missing or malformed file, a
            sidecar field of the wrong type or range, an unknown unit or one of the wrong
            dimension, a value beyond its signal's plausible magnitude (:data:`BOUNDS`).
    """
    data, sidecar = bundle_paths(path)
    if not data.is_file():
        raise BundleError(f"{data}: data file not found")
    meta, model = _read_sidecar(sidecar, data)
    kind = model.kind
    fs = float(model.sample_rate_hz)
    sig_meta: dict[str, dict[str, Any]] = {
        k: v.model_dump(exclude_none=True) for k, v in model.signals.items()
    }
    header, rows = _read_table(data)
    if "t" not in header:
        raise BundleError(f"{data}: missing column 't' (time, s)")
    unknown = [h for h in header if h not in RESERVED and h not in sig_meta]
    if unknown:
        raise BundleError(f"{data}: column(s) {unknown} not in the sidecar's 'signals'")
    declared = [s for s in sig_meta if s not in RESERVED]
    missing = [s for s in declared if s not in header]
    if missing:
        raise BundleError(f"{data}: signal(s) {missing} declared in {sidecar.name} have no column")
    req_missing = [s for s in REQUIRED_SIGNALS[kind] if s not in header]
    if req_missing:
        raise BundleError(f"{data}: kind '{kind}' needs column(s) {req_missing}")
    if not rows:
        raise BundleError(f"{data}: no data rows")

    # units: the declared unit of every column, converted to the contract's SI unit
    conversions: list[dict[str, Any]] = []
    scales: dict[str, float] = {}
    names = [h for h in header if h != "run"]
    for n in names:
        m = sig_meta.setdefault(n, {})
        si, scale, decl = _conversion(
            str(sidecar), f"field 'signals.{n}.unit'", m.get("unit"), _expected_si(kind, n)
        )
        scales[n] = scale
        m["unit"] = si
        if decl is not None and U.normalise(decl) != si:
            m["declared_unit"] = decl
            conversions.append({"field": f"signals.{n}", "declared_unit": decl, "unit": si,
                                "scale": scale})  # fmt: skip

    cols = list(zip(*rows, strict=True))
    col = dict(zip(header, cols, strict=True))
    run_meta: dict[str, Any] = {k: v.model_dump(exclude_unset=True) for k, v in model.runs.items()}
    if "run" in col:
        groups: dict[str, list[int]] = {}
        for i, rid in enumerate(col["run"]):
            groups.setdefault(rid.strip(), []).append(i)
    else:
        rid = next(iter(run_meta)) if len(run_meta) == 1 else SINGLE_RUN_ID
        groups = {rid: list(range(len(rows)))}
    if run_meta:
        absent = [r for r in groups if r not in run_meta]
        if absent:
            raise BundleError(f"{data}: run(s) {absent[:5]} have no entry in the sidecar's 'runs'")
        unused = [r for r in run_meta if r not in groups]
        if unused:
            raise BundleError(f"{data}: run(s) {unused[:5]} of the sidecar have no rows")
    if len(groups) < min_runs:
        raise BundleError(f"{data}: {len(groups)} run(s), at least {min_runs} needed")

    all_rows = list(range(len(rows)))
    arrays = {n: _to_float(data, n, col[n], all_rows) for n in names}
    for n, a in arrays.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise BundleError(
                f"{data}: column '{n}' has {bad.size} NaN/inf value(s), first at row {bad[0] + 2}"
            )
        a *= scales[n]
        unit = sig_meta[n]["unit"]
        lim = _bound(kind, n, unit)
        k = int(np.argmax(np.abs(a)))
        if abs(a[k]) > lim:
            us = "" if unit == "1" else f" {unit}"
            as_declared = sig_meta[n].get("declared_unit")
            shown = f" ({a[k] / scales[n]:.6g} {as_declared})" if as_declared else ""
            raise BundleError(
                f"{data}: column '{n}' reaches {a[k]:.6g}{us}{shown} at row {k + 2}, beyond "
                f"the plausible |{n}| <= {lim:g}{us}: is signals.{n}.unit right?"
            )

    runs: dict[str, Run] = {}
    dt = 1.0 / fs
    for rid, idx in groups.items():
        ix = np.asarray(idx)
        t = arrays["t"][ix]
        label = f"{data}: run '{rid}'" if "run" in col else f"{data}"
        if t.size < min_samples:
            raise BundleError(f"{label}: {t.size} samples, at least {min_samples} needed")
        steps = np.diff(t)
        back = np.flatnonzero(steps <= 0)
        if back.size:
            k = back[0]
            raise BundleError(
                f"{label}: column 't' not increasing at row {ix[k + 1] + 2} "
                f"({t[k]:.6g} -> {t[k + 1]:.6g} s)"
            )
        if abs(t[0]) > 0.5 * dt:
            raise BundleError(f"{label}: column 't' must start at 0 s, starts at {t[0]:.6g} s")
        dev = np.abs(steps * fs - 1.0)
        k = int(np.argmax(dev))
        mean_dev = abs((t[-1] - t[0]) * fs / (t.size - 1) - 1.0)
        if dev[k] > rate_tolerance or mean_dev > 0.1 * rate_tolerance:
            raise BundleError(
                f"{label}: sampling not uniform at sample_rate_hz={fs:g}: step "
                f"{steps[k]:.6g} s at row {ix[k + 1] + 2} (expected {dt:.6g} s), mean rate "
                f"{(t.size - 1) / (t[-1] - t[0]):.6g} Hz"
            )
        m = run_meta.get(rid, {})
        conversions += _convert_run(m, rid, sidecar, kind)
        runs[rid] = Run(rid, t, {n: arrays[n][ix] for n in names if n != "t"}, m)
        if kind == "forced_oscillation":
            _check_amplitude(sidecar, runs[rid], sig_meta)

    body = model.body.model_dump(exclude_unset=True)
    vehicle = model.vehicle.model_dump(exclude_unset=True)
    conversions += _convert_meta(body, "body", sidecar, {})
    conversions += _convert_meta(vehicle, "vehicle", sidecar, {})
    _check_kind(kind, data, sidecar, body, vehicle, runs)
    return Bundle(
        path=data,
        sidecar_path=sidecar,
        kind=kind,
        description=model.description,
        sample_rate_hz=fs,
        signals=sig_meta,
        body=body,
        vehicle=vehicle,
        runs=runs,
        sidecar=meta,
        conversions=conversions,
    )


_MOTION_INPUT = {"heave": "z", "pitch": "theta"}


def _convert_run(m: dict[str, Any], rid: str, sidecar: Path, kind: str) -> list[dict[str, Any]]:
    """Run fields with units to SI: ``amplitude`` of a heave run is a length (m), of a pitch
    run an angle (rad); beyond that signal's plausible magnitude it is refused."""
    inp = _MOTION_INPUT.get(m.get("motion", "")) if kind == "forced_oscillation" else None
    expected = {"amplitude": (CONTRACT[kind][inp],)} if inp else {}
    done = _convert_meta(m, f"runs.{rid}", sidecar, expected)
    if inp and m.get("amplitude") is not None:
        si = CONTRACT[kind][inp]
        if "amplitude_unit" not in m:
            m["amplitude_unit"] = si
        lim = BOUNDS[inp]
        if abs(m["amplitude"]) > lim:
            raise BundleError(
                f"{sidecar}: field 'runs.{rid}.amplitude' is {m['amplitude']:.6g} {si}, beyond "
                f"the plausible |amplitude| <= {lim:g} {si} of a {m['motion']} run: is "
                f"runs.{rid}.amplitude_unit right?"
            )
    return done


AMPLITUDE_RATIO = 3.0  # declared vs measured amplitude: further apart is a unit mistake


def _check_amplitude(sidecar: Path, run: Run, sig_meta: Mapping[str, Mapping[str, Any]]) -> None:
    """The declared ``amplitude`` of a forced run against its motion input: the half range
    (dynamic run) or the mean (static run, a position). A factor beyond
    :data:`AMPLITUDE_RATIO` apart is a unit mistake (mm as m, deg as rad) on one side."""
    m = run.meta
    inp = _MOTION_INPUT.get(m.get("motion", ""))
    a = m.get("amplitude")
    if inp is None or inp not in run.signals or a is None or m.get("f_hz") is None:
        return
    x = run.signals[inp]
    static = m["f_hz"] == 0
    if static and a == 0:
        return  # a static run at the zero position: no ratio to check
    measured = float(np.mean(x)) if static else 0.5 * float(np.ptp(x))
    ratio = measured / (a if static else abs(a)) if a else math.inf
    if not 1 / AMPLITUDE_RATIO <= ratio <= AMPLITUDE_RATIO:
        unit = sig_meta[inp]["unit"]
        mean = float(np.mean(x))
        if not static and a and 1 / AMPLITUDE_RATIO <= mean / a <= AMPLITUDE_RATIO:
            raise BundleError(
                f"{sidecar}: run '{run.id}': declared runs.{run.id}.f_hz = {m['f_hz']:g} Hz, but "
                f"signal '{inp}' barely moves (half range {measured:.3g} {unit}) and sits at "
                f"{mean:.6g} {unit}, the declared amplitude: a static run (f_hz = 0)?"
            )
        how = "mean" if static else "half range"
        what = f"signals.{inp}.unit or runs.{run.id}.amplitude_unit"
        if ratio < 0:
            what = f"signals.{inp}.unit, runs.{run.id}.amplitude_unit or the amplitude's sign"
        raise BundleError(
            f"{sidecar}: run '{run.id}': declared runs.{run.id}.amplitude {a:.6g} {unit}, but "
            f"signal '{inp}' has a {how} of {measured:.6g} {unit} ({ratio:.3g} x): is {what} "
            "right?"
        )


def _check_kind(
    kind: str,
    data: Path,
    sidecar: Path,
    body: Mapping[str, Any],
    vehicle: Mapping[str, Any],
    runs: Mapping[str, Run],
) -> None:
    """What a kind needs from the sidecar (types and ranges are already checked)."""
    if kind in ("forced_oscillation", "load_time_series"):
        for key in ("L_m", "A_m2"):  # reference length and area of the coefficients
            if body.get(key) is None:
                raise BundleError(
                    f"{sidecar}: field 'body.{key}' must be a positive number; it is missing"
                )
    if kind == "forced_oscillation":
        for rid, r in runs.items():
            m = r.meta
            if m.get("motion") not in ("heave", "pitch"):
                raise BundleError(
                    f"{sidecar}: field 'runs.{rid}.motion' must be 'heave' or 'pitch', "
                    f"got {m.get('motion')!r}"
                )
            for key in ("f_hz", "amplitude"):
                if m.get(key) is None:
                    raise BundleError(f"{sidecar}: field 'runs.{rid}.{key}' must be a number; "
                                      "it is missing")  # fmt: skip
            if m.get("U_mps", body.get("U_mps")) is None:
                raise BundleError(
                    f"{sidecar}: field 'runs.{rid}.U_mps' (or body.U_mps) must be a number > 0 "
                    "(m/s); it is missing"
                )
    elif kind == "load_time_series":
        for rid, r in runs.items():
            if r.meta.get("U_mps", body.get("U_mps")) is None:
                raise BundleError(
                    f"{sidecar}: field 'body.U_mps' (or runs.{rid}.U_mps) must be a number > 0 "
                    "(m/s); it is missing"
                )
    elif kind == "vehicle_test":
        L, a = vehicle.get("wheelbase_m"), vehicle.get("a_m")
        if L is not None and a is not None and not a < L:
            raise BundleError(
                f"{sidecar}: field 'vehicle.a_m' ({a:g} m) must be below vehicle.wheelbase_m "
                f"({L:g} m)"
            )


def check_identifiable(bundle: Bundle, names: Sequence[str] | None = None) -> None:
    """Refuse a bundle whose data carry nothing to fit: a signal of ``names`` (default
    :data:`MUST_VARY` of its kind) that is constant over all runs (a motionless input, a dead
    sensor). Called by identification before any fit."""
    for n in names if names is not None else MUST_VARY.get(bundle.kind, ()):
        if n not in bundle.signal_names:
            continue
        x = bundle.concatenated(n)
        span = float(np.ptp(x)) if x.size else 0.0
        if span == 0.0 or span <= 1e-12 * float(np.max(np.abs(x))):
            unit = bundle.signals.get(n, {}).get("unit", "1")
            us = "" if unit == "1" else f" {unit}"
            raise BundleError(
                f"{bundle.path}: signal '{n}' is constant ({x[0]:.6g}{us}) over all "
                f"{len(bundle.runs)} run(s): a motionless input or a dead sensor carries nothing "
                "to identify"
            )


def write_bundle(
    path: str | Path,
    kind: str,
    sample_rate_hz: float,
    runs: Mapping[str, Mapping[str, Any]] | Mapping[str, Any],
    signals: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    body: Mapping[str, Any] | None = None,
    runs_meta: Mapping[str, Mapping[str, Any]] | None = None,
    vehicle: Mapping[str, Any] | None = None,
    description: str = "",
    fmt: str = "%.10g",
    **extra: Any,
) -> Path:
    """Write a bundle: ``NAME.csv`` (or ``.csv.gz`` if ``path`` ends so) and ``NAME.json``,
    each atomically.

    ``runs`` maps run id -> {signal: (n,) array}; a plain {signal: array} mapping writes a
    single run without a ``run`` column. ``t`` is made from the sample rate unless given.
    ``signals`` gives each signal's meta (default: the contract's SI unit of the kind,
    :data:`CONTRACT`, or "1"). Returns the data file path.
    """
    p = Path(path)
    if not p.name.endswith((".csv", ".csv.gz")):
        p = p.with_name(p.name + ".csv")
    data, sidecar = bundle_paths(p)
    first = next(iter(runs.values()))
    single = not isinstance(first, Mapping)
    run_map: dict[str, Mapping[str, Any]] = {SINGLE_RUN_ID: runs} if single else dict(runs)  # type: ignore[dict-item]
    names = [n for n in next(iter(run_map.values())) if n != "t"]
    lines = [",".join((["run"] if not single else []) + ["t"] + names)]
    for rid, sig in run_map.items():
        n = len(np.asarray(sig[names[0]]))
        t = np.asarray(sig["t"], float) if "t" in sig else np.arange(n) / sample_rate_hz
        table = np.column_stack([t] + [np.asarray(sig[k], float) for k in names])
        buf = io.StringIO()
        np.savetxt(buf, table, fmt=fmt, delimiter=",")
        body_lines = buf.getvalue().splitlines()
        if not single:
            body_lines = [f"{rid},{ln}" for ln in body_lines]
        lines.extend(body_lines)
    text = "\n".join(lines) + "\n"
    if data.name.endswith(".gz"):
        atomic_write_bytes(data, gzip.compress(text.encode("utf-8"), mtime=0))
    else:
        atomic_write_text(data, text)
    sig_meta: dict[str, Any] = {"t": {"unit": "s"}}
    contract = CONTRACT.get(kind, {})
    for k in names:
        default = {"unit": contract.get(k, "1")}
        sig_meta[k] = dict((signals or {}).get(k, default))
    meta: dict[str, Any] = {
        "format": FORMAT,
        "kind": kind,
        "description": description,
        "sample_rate_hz": float(sample_rate_hz),
        "signals": sig_meta,
    }
    if body:
        meta["body"] = dict(body)
    if runs_meta:
        meta["runs"] = {k: dict(v) for k, v in runs_meta.items()}
    if vehicle:
        meta["vehicle"] = dict(vehicle)
    meta.update(extra)
    atomic_write_text(sidecar, json.dumps(meta, indent=1))
    return data
