"""Measurement bundles (``aerohandling-measurement/1``, data/FORMAT.md §1).

A bundle is ``NAME.csv`` or ``NAME.csv.gz`` plus the sidecar ``NAME.json``. Column ``t`` is
time (s) from the start of its run, optional column ``run`` (string) splits several runs, every
other column is a signal named in the sidecar. :func:`load_bundle` validates and refuses bad
bundles with a :class:`BundleError` naming the file, the column or run, and what is wrong.
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "aerohandling-measurement/1"
KINDS = ("forced_oscillation", "vehicle_test", "load_time_series")
#: Signals a bundle of each kind must have (FORMAT.md §1 table; optional ones are not listed).
REQUIRED_SIGNALS: dict[str, tuple[str, ...]] = {
    "forced_oscillation": ("z", "theta", "CZ", "CMY"),
    "vehicle_test": ("delta_sw", "v", "r", "ay"),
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
    """A validated measurement bundle."""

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


def _read_sidecar(sidecar: Path, data: Path) -> dict[str, Any]:
    if not sidecar.is_file():
        raise BundleError(f"{data}: sidecar {sidecar.name} not found beside it")
    try:
        meta = json.loads(sidecar.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise BundleError(f"{sidecar}: not valid JSON: {err}") from None
    if not isinstance(meta, dict):
        raise BundleError(f"{sidecar}: expected a JSON object at top level")
    fmt = meta.get("format")
    if fmt != FORMAT:
        raise BundleError(f"{sidecar}: field 'format' must be '{FORMAT}', got {fmt!r}")
    kind = meta.get("kind")
    if kind not in KINDS:
        raise BundleError(
            f"{sidecar}: field 'kind' must be one of {', '.join(KINDS)}; got {kind!r}"
        )
    fs = meta.get("sample_rate_hz")
    if isinstance(fs, bool) or not isinstance(fs, (int, float)) or not math.isfinite(fs) or fs <= 0:
        raise BundleError(
            f"{sidecar}: field 'sample_rate_hz' must be a positive number, got {fs!r}"
        )
    sig = meta.get("signals")
    if not isinstance(sig, dict) or not sig:
        raise BundleError(f"{sidecar}: field 'signals' must be a non-empty object name -> meta")
    for name, m in sig.items():
        if not isinstance(m, dict):
            raise BundleError(f"{sidecar}: signals.{name} must be an object (unit, role)")
    for key in ("body", "runs", "vehicle"):
        if key in meta and not isinstance(meta[key], dict):
            raise BundleError(f"{sidecar}: field '{key}' must be an object")
    return meta


def _read_table(data: Path) -> tuple[list[str], list[list[str]]]:
    if not data.is_file():
        raise BundleError(f"{data}: data file not found")
    try:
        if data.name.endswith(".gz"):
            with gzip.open(data, "rt", encoding="utf-8", newline="") as fh:
                text = fh.read()
        else:
            text = data.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError, EOFError) as err:
        raise BundleError(f"{data}: cannot read: {err}") from None
    rows = list(csv.reader(io.StringIO(text)))
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise BundleError(f"{data}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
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


def load_bundle(
    path: str | Path,
    *,
    min_samples: int = 16,
    min_runs: int = 1,
    rate_tolerance: float = 0.01,
) -> Bundle:
    """Read and validate a measurement bundle.

    Args:
        path: NAME, NAME.csv, NAME.csv.gz or NAME.json.
        min_samples: fewest samples a run may have.
        min_runs: fewest runs the bundle may have.
        rate_tolerance: allowed relative deviation of each time step from 1/sample_rate_hz
            (the mean step must match within a tenth of it).
    Raises:
        BundleError: on anything FORMAT.md §1 does not allow.
    """
    data, sidecar = bundle_paths(path)
    if not data.is_file():
        raise BundleError(f"{data}: data file not found")
    meta = _read_sidecar(sidecar, data)
    kind = meta["kind"]
    fs = float(meta["sample_rate_hz"])
    sig_meta: dict[str, dict[str, Any]] = meta["signals"]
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

    cols = list(zip(*rows, strict=True))
    col = dict(zip(header, cols, strict=True))
    run_meta: dict[str, Any] = meta.get("runs") or {}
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

    names = [h for h in header if h != "run"]
    all_rows = list(range(len(rows)))
    arrays = {n: _to_float(data, n, col[n], all_rows) for n in names}
    for n, a in arrays.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise BundleError(
                f"{data}: column '{n}' has {bad.size} NaN/inf value(s), first at row {bad[0] + 2}"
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
        if not isinstance(m, dict):
            raise BundleError(f"{sidecar}: runs.{rid} must be an object")
        runs[rid] = Run(rid, t, {n: arrays[n][ix] for n in names if n != "t"}, dict(m))

    body = dict(meta.get("body") or {})
    _check_kind(kind, data, sidecar, body, runs)
    return Bundle(
        path=data,
        sidecar_path=sidecar,
        kind=kind,
        description=str(meta.get("description", "")),
        sample_rate_hz=fs,
        signals={k: dict(v) for k, v in sig_meta.items()},
        body=body,
        vehicle=dict(meta.get("vehicle") or {}),
        runs=runs,
        sidecar=meta,
    )


def _positive(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def _check_kind(
    kind: str, data: Path, sidecar: Path, body: Mapping[str, Any], runs: Mapping[str, Run]
) -> None:
    if kind == "forced_oscillation":
        for rid, r in runs.items():
            m = r.meta
            if m.get("motion") not in ("heave", "pitch"):
                raise BundleError(
                    f"{sidecar}: runs.{rid}.motion must be 'heave' or 'pitch', "
                    f"got {m.get('motion')!r}"
                )
            f = m.get("f_hz")
            if not (isinstance(f, (int, float)) and not isinstance(f, bool) and f >= 0):
                raise BundleError(f"{sidecar}: runs.{rid}.f_hz must be a number >= 0, got {f!r}")
            if not _positive(m.get("U_mps", body.get("U_mps"))):
                raise BundleError(f"{sidecar}: runs.{rid}.U_mps must be a positive number")
            if not isinstance(m.get("amplitude"), (int, float)):
                raise BundleError(f"{sidecar}: runs.{rid}.amplitude must be a number")
    elif kind == "load_time_series":
        for key in ("L_m", "A_m2"):
            if not _positive(body.get(key)):
                raise BundleError(f"{sidecar}: body.{key} must be a positive number")
        for rid, r in runs.items():
            if not _positive(r.meta.get("U_mps", body.get("U_mps"))):
                raise BundleError(f"{sidecar}: body.U_mps (or runs.{rid}.U_mps) must be positive")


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
    """Write a bundle: ``NAME.csv`` (or ``.csv.gz`` if ``path`` ends so) and ``NAME.json``.

    ``runs`` maps run id -> {signal: (n,) array}; a plain {signal: array} mapping writes a
    single run without a ``run`` column. ``t`` is made from the sample rate unless given.
    ``signals`` gives each signal's meta (default unit "1"). Returns the data file path.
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
        with gzip.open(data, "wt", encoding="utf-8", newline="") as fh:
            fh.write(text)
    else:
        data.write_text(text, encoding="utf-8")
    sig_meta = {"t": {"unit": "s"}}
    for k in names:
        sig_meta[k] = dict((signals or {}).get(k, {"unit": "1"}))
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
    sidecar.write_text(json.dumps(meta, indent=1), encoding="utf-8")
    return data
