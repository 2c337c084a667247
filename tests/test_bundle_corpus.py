"""A corpus of malformed measurement bundles (issue 17): each is the shipped valid example cut
short, with one mutation. Refused ones go through the real CLI (``aerohandling identify``) and
must exit 2 with one message naming the file and the field or signal, before any fit, leaving
a pre-existing ``--out`` byte-identical; accepted ones (units converted, BOM) must load to the
SI bundle's values. Loading only: no case reaches the fit."""

from __future__ import annotations

import gzip
import json
import math
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from aerohandling.cli import main
from aerohandling.measurements.bundle import (
    BundleError,
    check_identifiable,
    load_bundle,
    write_bundle,
)
from aerohandling.measurements.units import normalise

ROOT = Path(__file__).resolve().parent.parent
AHMED = ROOT / "data" / "examples" / "ahmed_forced_oscillation.csv.gz"
COMMA = ROOT / "data" / "real" / "comma2k19_rav4_segment.csv"
FO_RUNS = ("h00", "h03", "h05", "p12", "p15", "p17")  # static and 2 Hz runs, heave and pitch
N_FO = 400  # samples per run (1 s at 400 Hz: two cycles of the 2 Hz runs)
N_VEH = 2000  # 20 s of the road log at 100 Hz
MODEL = {"fo": "qum", "veh": "single_track", "loads": "spectral"}


# ----------------------------------------------------------------------------- bases


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[str, Path]:
    """Valid bundles cut from the shipped examples (forced oscillation, road test) and a
    synthetic load series, written with ``write_bundle``: kind -> CSV path."""
    if not AHMED.exists() or not COMMA.exists():
        pytest.skip("shipped example data missing")
    d = tmp_path_factory.mktemp("bases")
    fo = load_bundle(AHMED)
    runs = {r: {"t": fo.runs[r].t[:N_FO], **{k: v[:N_FO] for k, v in fo.runs[r].signals.items()}}
            for r in FO_RUNS}  # fmt: skip
    out = {
        "fo": write_bundle(
            d / "fo.csv",
            fo.kind,
            fo.sample_rate_hz,
            runs,
            {k: v for k, v in fo.signals.items() if k != "t"},
            body=fo.body,
            runs_meta={r: fo.runs[r].meta for r in FO_RUNS},
            description="cut from Ahmed",
            fmt="%.17g",
        )  # fmt: skip
    }
    veh = load_bundle(COMMA)
    r = veh.runs["0"]
    out["veh"] = write_bundle(
        d / "veh.csv", veh.kind, veh.sample_rate_hz,
        {"t": r.t[:N_VEH], **{k: v[:N_VEH] for k, v in r.signals.items()}},
        {k: v for k, v in veh.signals.items() if k != "t"}, vehicle=veh.vehicle, fmt="%.17g",
    )  # fmt: skip
    rng = np.random.default_rng(0)
    out["loads"] = write_bundle(
        d / "loads.csv", "load_time_series", 500.0,
        {f"r{i}": {c: rng.standard_normal(600) * 0.01 for c in ("CY", "CMZ", "CMX", "p_L1")}
         for i in range(2)},
        {"p_L1": {"unit": "Pa"}}, body={"L_m": 1.183, "A_m2": 0.16668, "U_mps": 40.0},
        runs_meta={"r0": {}, "r1": {}}, fmt="%.17g",
    )  # fmt: skip
    return out


def _copy(bases: dict[str, Path], kind: str, dst: Path, gz: bool = False) -> tuple[Path, Path]:
    src = bases[kind]
    csv = dst / (f"{kind}.csv.gz" if gz else f"{kind}.csv")
    if gz:
        csv.write_bytes(gzip.compress(src.read_bytes(), mtime=0))
    else:
        shutil.copyfile(src, csv)
    side = dst / f"{kind}.json"
    shutil.copyfile(src.with_suffix(".json"), side)
    return csv, side


# ----------------------------------------------------------------------------- mutations


def js(fn: Callable[[dict], object]) -> Callable[[Path, Path], None]:
    """Edit the sidecar (NaN and Infinity are written as JSON's non-standard literals)."""

    def edit(csv: Path, side: Path) -> None:
        meta = json.loads(side.read_text())
        fn(meta)
        side.write_text(json.dumps(meta))

    return edit


def lines(fn: Callable[[list[str]], list[str]]) -> Callable[[Path, Path], None]:
    def edit(csv: Path, side: Path) -> None:
        csv.write_text("\n".join(fn(csv.read_text().splitlines())) + "\n")

    return edit


def raw(data: bytes | None = None, side: bytes | None = None):
    def edit(csv: Path, sidecar: Path) -> None:
        if data is not None:
            csv.write_bytes(data)
        if side is not None:
            sidecar.write_bytes(side)

    return edit


def cell(col: str, row: int, value: str):
    def fn(ls: list[str]) -> list[str]:
        head = ls[0].split(",")
        cells = ls[row].split(",")
        cells[head.index(col)] = value
        ls[row] = ",".join(cells)
        return ls

    return lines(fn)


def column(col: str, f: Callable[[str, str], str]):
    """Rewrite every value of ``col``: ``f(value, run id)``."""

    def fn(ls: list[str]) -> list[str]:
        head = ls[0].split(",")
        i, ri = head.index(col), head.index("run") if "run" in head else None
        out = [ls[0]]
        for ln in ls[1:]:
            c = ln.split(",")
            c[i] = f(c[i], c[ri] if ri is not None else "0")
            out.append(",".join(c))
        return out

    return lines(fn)


def scaled(col: str, k: float):
    return column(col, lambda v, r: repr(float(v) * k))


def drop_col(col: str):
    def fn(ls):
        i = ls[0].split(",").index(col)
        return [",".join(c for j, c in enumerate(ln.split(",")) if j != i) for ln in ls]

    return lines(fn)


def keep_rows(rid: str, keep: int):
    def fn(ls):
        out, cnt = [ls[0]], 0
        for ln in ls[1:]:
            if ln.startswith(rid + ","):
                cnt += 1
                if cnt > keep:
                    continue
            out.append(ln)
        return out

    return lines(fn)


def run_field(rid: str, **kv):
    return js(lambda m: m["runs"][rid].update(kv))


def gz_bytes(fn: Callable[[bytes], bytes]):
    def edit(csv: Path, side: Path) -> None:
        csv.write_bytes(fn(csv.read_bytes()))

    return edit


def flip(pos: float | int):
    def fn(b: bytes) -> bytes:
        i = pos if isinstance(pos, int) else int(len(b) * pos)
        i = i % len(b)
        return b[:i] + bytes([b[i] ^ 0xFF]) + b[i + 1 :]

    return gz_bytes(fn)


NAN, INF = math.nan, math.inf

#: name -> (base, gzip the data?, mutation, words the message must hold besides the file name)
REFUSED: dict[str, tuple[str, bool, Callable[[Path, Path], None], list[str]]] = {
    # units: unknown, wrong dimension, not a string, wrong scale
    "unit unknown": (
        "fo",
        False,
        js(lambda m: m["signals"]["z"].update(unit="furlong")),
        ["signals.z.unit", "'furlong'", "allowed", "mm"],
    ),
    "unit of another dimension": (
        "fo",
        False,
        js(lambda m: m["signals"]["theta"].update(unit="m")),
        ["signals.theta.unit", "'m'", "rad", "deg"],
    ),
    "coefficient in N": (
        "fo",
        False,
        js(lambda m: m["signals"]["CZ"].update(unit="N")),
        ["signals.CZ.unit", "'N'", "dimensionless"],
    ),
    "t in Hz": (
        "fo",
        False,
        js(lambda m: m["signals"]["t"].update(unit="Hz")),
        ["signals.t.unit", "'Hz'", "ms"],
    ),
    "unit not a string": (
        "fo",
        False,
        js(lambda m: m["signals"]["z"].update(unit=5)),
        ["signals.z.unit", "unit string", "5"],
    ),
    "yaw rate in km/h": (
        "veh",
        False,
        js(lambda m: m["signals"]["r"].update(unit="km/h")),
        ["signals.r.unit", "'km/h'", "rad/s", "deg/s"],
    ),
    "pressure in N": (
        "loads",
        False,
        js(lambda m: m["signals"]["p_L1"].update(unit="N")),
        ["signals.p_L1.unit", "Pa", "kPa"],
    ),
    "z in mm declared m": ("fo", False, scaled("z", 1e3), ["'z'", "plausible", "signals.z.unit"]),
    "z declared mm, logged in m": (
        "fo",
        False,
        js(lambda m: m["signals"]["z"].update(unit="mm")),
        ["amplitude", "'z'", "signals.z.unit"],
    ),
    "theta in deg declared rad": (
        "fo",
        False,
        scaled("theta", 180 / math.pi),
        ["amplitude", "'theta'", "signals.theta.unit"],
    ),
    "amplitude unit unknown": (
        "fo",
        False,
        run_field("h05", amplitude_unit="parsec"),
        ["runs.h05.amplitude_unit", "'parsec'", "mm"],
    ),
    "amplitude unit of another dimension": (
        "fo",
        False,
        run_field("p17", amplitude_unit="m"),
        ["runs.p17.amplitude_unit", "'m'", "deg"],
    ),
    "amplitude unit mm, value in m": (
        "fo",
        False,
        run_field("h05", amplitude_unit="mm"),
        ["runs.h05.amplitude", "'z'"],
    ),
    "amplitude beyond plausible": (
        "fo",
        False,
        run_field("h05", amplitude=8.0),
        ["runs.h05.amplitude", "plausible"],
    ),
    "static run declared dynamic": (
        "fo",
        False,
        run_field("h03", f_hz=4.0),
        ["runs.h03.f_hz", "'z'", "static run"],
    ),
    "dynamic run of amplitude 0": (
        "fo",
        False,
        run_field("h05", amplitude=0),
        ["runs.h05.amplitude", "'z'", "half range"],
    ),
    "static position of the wrong sign": (
        "fo",
        False,
        run_field("p12", amplitude=0.015323990832510213),
        ["runs.p12.amplitude", "'theta'", "sign"],
    ),
    # numeric sidecar fields: NaN, inf, bool, string, sign, range
    "sample rate NaN": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=NAN)),
        ["sample_rate_hz", "nan", "> 0"],
    ),
    "sample rate inf": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=INF)),
        ["sample_rate_hz", "inf"],
    ),
    "sample rate bool": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=True)),
        ["sample_rate_hz", "True"],
    ),
    "sample rate string": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz="400")),
        ["sample_rate_hz", "'400'"],
    ),
    "sample rate 0": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=0)),
        ["sample_rate_hz", "> 0"],
    ),
    "sample rate negative": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=-400.0)),
        ["sample_rate_hz", "-400"],
    ),
    "sample rate wrong": (
        "fo",
        False,
        js(lambda m: m.update(sample_rate_hz=200.0)),
        ["sample_rate_hz=200", "not uniform"],
    ),
    "L_m NaN": ("fo", False, js(lambda m: m["body"].update(L_m=NAN)), ["body.L_m", "nan"]),
    "L_m bool": ("fo", False, js(lambda m: m["body"].update(L_m=True)), ["body.L_m", "True"]),
    "L_m inf": ("fo", False, js(lambda m: m["body"].update(L_m=INF)), ["body.L_m", "inf"]),
    "L_m negative": ("fo", False, js(lambda m: m["body"].update(L_m=-1.0)), ["body.L_m", "> 0"]),
    "L_m string": ("fo", False, js(lambda m: m["body"].update(L_m="1.044")), ["body.L_m"]),
    "L_m missing": ("fo", False, js(lambda m: m["body"].pop("L_m")), ["body.L_m", "missing"]),
    "V_m3 negative": (
        "fo",
        False,
        js(lambda m: m["body"].update(V_m3=-0.112)),
        ["body.V_m3", "> 0"],
    ),
    "A_m2 zero": ("loads", False, js(lambda m: m["body"].update(A_m2=0)), ["body.A_m2"]),
    "rho NaN": ("fo", False, js(lambda m: m["body"].update(rho_kgm3=NAN)), ["body.rho_kgm3"]),
    "body U_mps absurd": (
        "loads",
        False,
        js(lambda m: m["body"].update(U_mps=1e300)),
        ["body.U_mps", "<= 150"],
    ),
    "amplitude NaN": ("fo", False, run_field("h05", amplitude=NAN), ["runs.h05.amplitude"]),
    "amplitude bool": (
        "fo",
        False,
        run_field("h05", amplitude=True),
        ["runs.h05.amplitude", "True"],
    ),
    "amplitude string": (
        "fo",
        False,
        run_field("h05", amplitude="8 mm"),
        ["runs.h05.amplitude", "'8 mm'"],
    ),
    "amplitude missing": (
        "fo",
        False,
        js(lambda m: m["runs"]["h05"].pop("amplitude")),
        ["runs.h05.amplitude", "missing"],
    ),
    "f_hz negative": ("fo", False, run_field("h05", f_hz=-2.0), ["runs.h05.f_hz", ">= 0"]),
    "f_hz NaN": ("fo", False, run_field("h05", f_hz=NAN), ["runs.h05.f_hz"]),
    "run U_mps zero": ("fo", False, run_field("p17", U_mps=0), ["runs.p17.U_mps", "> 0"]),
    "motion unknown": (
        "fo",
        False,
        run_field("h05", motion="roll"),
        ["runs.h05.motion", "'heave' or 'pitch'"],
    ),
    "free field NaN": (
        "fo",
        False,
        run_field("h05", balance_offset=NAN),
        ["runs.h05.balance_offset", "finite"],
    ),
    "steering ratio 0": (
        "veh",
        False,
        js(lambda m: m["vehicle"].update(steering_ratio=0)),
        ["vehicle.steering_ratio", "> 1"],
    ),
    "radius of gyration negative": (
        "veh",
        False,
        js(lambda m: m["vehicle"].update(yaw_radius_of_gyration_m=-1.2)),
        ["vehicle.yaw_radius_of_gyration_m", "> 0"],
    ),
    "wheelbase bool": (
        "veh",
        False,
        js(lambda m: m["vehicle"].update(wheelbase_m=True)),
        ["vehicle.wheelbase_m"],
    ),
    "a_m beyond wheelbase": (
        "veh",
        False,
        js(lambda m: m["vehicle"].update(a_m=3.0)),
        ["vehicle.a_m", "wheelbase"],
    ),
    "wheelbase missing": (
        "veh",
        False,
        js(lambda m: m["vehicle"].pop("wheelbase_m")),
        ["vehicle.wheelbase_m"],
    ),
    # sidecar structure
    "sidecar missing": ("fo", False, lambda c, s: s.unlink(), ["sidecar", "fo.json"]),
    "sidecar not JSON": ("fo", False, raw(side=b"{not json"), ["not valid JSON"]),
    "sidecar empty": ("fo", False, raw(side=b""), ["not valid JSON"]),
    "sidecar a list": ("fo", False, raw(side=b"[1, 2]"), ["JSON object", "list"]),
    "sidecar not UTF-8": (
        "fo",
        False,
        lambda c, s: s.write_bytes(s.read_bytes().replace(b"cut from Ahmed", b"cut from Ahm\xe9d")),
        ["sidecar", "not UTF-8", "0xe9"],
    ),
    "sidecar duplicate key": (
        "fo",
        False,
        lambda c, s: s.write_text(
            s.read_text().replace('"kind"', '"kind": "vehicle_test", "kind"', 1)
        ),
        ["duplicate key", "kind"],
    ),
    "format wrong": (
        "fo",
        False,
        js(lambda m: m.update(format="aerohandling-measurement/2")),
        ["'format'", "aerohandling-measurement/1"],
    ),
    "kind unknown": (
        "fo",
        False,
        js(lambda m: m.update(kind="wind_tunnel")),
        ["'kind'", "forced_oscillation"],
    ),
    "kind wrong for the data": (
        "fo",
        False,
        js(lambda m: m.update(kind="vehicle_test")),
        ["vehicle_test", "delta_sw"],
    ),
    "signals empty": ("fo", False, js(lambda m: m.update(signals={})), ["signals", "non-empty"]),
    "signal meta not an object": (
        "fo",
        False,
        js(lambda m: m["signals"].update(z="m")),
        ["signals.z", "object"],
    ),
    "body not an object": ("fo", False, js(lambda m: m.update(body=[1.044])), ["'body'"]),
    "run meta not an object": ("fo", False, js(lambda m: m["runs"].update(h05=[1])), ["runs.h05"]),
    "run without meta": ("fo", False, js(lambda m: m["runs"].pop("h05")), ["h05", "runs"]),
    "meta for a run without rows": (
        "fo",
        False,
        js(lambda m: m["runs"].update(h99={})),
        ["h99", "no rows"],
    ),
    # columns and rows
    "column missing": ("fo", False, drop_col("CMY"), ["CMY"]),
    "column not in sidecar": (
        "fo",
        False,
        js(lambda m: m["signals"].pop("CX")),
        ["CX", "not in the sidecar"],
    ),
    "signal without column": (
        "fo",
        False,
        js(lambda m: m["signals"].update(p_x={"unit": "Pa"})),
        ["p_x", "no column"],
    ),
    "column duplicated": (
        "fo",
        False,
        lines(lambda ls: [ls[0].replace("CX", "CZ")] + ls[1:]),
        ["duplicate column", "CZ"],
    ),
    "t missing": ("fo", False, drop_col("t"), ["'t'"]),
    "t not increasing": ("fo", False, cell("t", 6, "0.0"), ["'t'", "increasing", "h00"]),
    "t not from 0": (
        "veh",
        False,
        column("t", lambda v, r: repr(float(v) + 5.0)),
        ["'t'", "start at 0"],
    ),
    "NaN in data": ("fo", False, cell("CZ", 9, "nan"), ["'CZ'", "NaN", "row 10"]),
    "inf in data": ("veh", False, cell("ay", 9, "inf"), ["'ay'", "NaN/inf"]),
    "1e300 in data": ("fo", False, cell("CZ", 9, "1e300"), ["'CZ'", "1e+300", "plausible"]),
    "1e300 everywhere": ("loads", False, scaled("CY", 1e302), ["'CY'", "plausible"]),
    "speed absurd": ("veh", False, cell("v", 12, "1000"), ["'v'", "150 m/s"]),
    "steering angle absurd": ("veh", False, cell("delta_sw", 12, "100"), ["'delta_sw'", "20 rad"]),
    "non-numeric cell": ("fo", False, cell("CMY", 5, "abc"), ["'CMY'", "not numeric", "'abc'"]),
    "empty cell": ("fo", False, cell("z", 5, ""), ["'z'", "not numeric"]),
    "ragged row": (
        "fo",
        False,
        lines(lambda ls: ls[:7] + [ls[7] + ",1.0"] + ls[8:]),
        ["row 8", "fields"],
    ),
    "empty file": ("fo", False, raw(data=b""), ["empty file"]),
    "header only": ("fo", False, lines(lambda ls: ls[:1]), ["no data rows"]),
    "too few samples": ("fo", False, keep_rows("h03", 5), ["h03", "samples"]),
    "run id unknown": (
        "fo",
        False,
        lines(lambda ls: ls[:1] + [ls[1].replace("h00", "hXX", 1)] + ls[2:]),
        ["hXX", "no entry"],
    ),
    "NUL byte": (
        "fo",
        False,
        lambda c, s: c.write_bytes(c.read_bytes().replace(b"0.", b"\0.", 1)),
        ["'z'", "not numeric"],
    ),
    "non-UTF-8 data": (
        "fo",
        False,
        lambda c, s: c.write_bytes(c.read_bytes() + b"h00,\xff\n"),
        ["not UTF-8", "0xff"],
    ),
    "gzip named .csv": (
        "fo",
        False,
        lambda c, s: c.write_bytes(gzip.compress(c.read_bytes())),
        ["not UTF-8", "gzip"],
    ),
    # compressed files
    "gzip truncated": ("fo", True, gz_bytes(lambda b: b[: len(b) // 2]), ["gzip", "truncated"]),
    "gzip flipped byte, stream": ("fo", True, flip(0.5), ["gzip", "corrupt"]),
    "gzip flipped byte, header": ("fo", True, flip(3), ["gzip", "corrupt"]),
    "gzip flipped byte, CRC": ("fo", True, flip(-6), ["gzip", "corrupt"]),
    "gzip magic broken": ("fo", True, flip(0), ["gzip", "corrupt"]),
    "gzip of plain text": ("fo", True, lambda c, s: c.write_bytes(b"t,z\n0,1\n"), ["gzip"]),
    "gzip trailing garbage": ("fo", True, gz_bytes(lambda b: b + b"garbage!"), ["gzip"]),
    # degenerate data (refused before the fit)
    "constant steering input": (
        "veh",
        False,
        column("delta_sw", lambda v, r: "0.01"),
        ["'delta_sw'", "constant"],
    ),
    "constant output": ("fo", False, column("CZ", lambda v, r: "0.12"), ["'CZ'", "constant"]),
    "dead load channel": ("loads", False, column("CMX", lambda v, r: "0"), ["'CMX'", "constant"]),
    "motionless shaker": ("fo", False, column("z", lambda v, r: "0"), ["'z'"]),
    # review: exports from other tools
    "tab-separated": (
        "veh",
        False,
        lines(lambda ls: [x.replace(",", "\t") for x in ls]),
        ["one column separated by tab", "comma-separated"],
    ),
    "semicolon-separated": (
        "veh",
        False,
        lines(lambda ls: [x.replace(",", ";") for x in ls]),
        ["separated by ';'", "comma-separated"],
    ),
    "semicolon and decimal comma": (
        "veh",
        False,
        lines(
            lambda ls: (
                [ls[0].replace(",", ";")] + [x.replace(",", ";").replace(".", ",") for x in ls[1:]]
            )
        ),
        ["separated by ';'", "decimal point"],
    ),  # fmt: skip
    "comment line first": (
        "veh",
        False,
        lines(lambda ls: ["# logged 2024-05-01"] + ls),
        ["line 1 is a comment", "header", "description"],
    ),
}


def _sentinel(out: Path) -> dict[str, bytes]:
    out.mkdir()
    (out / "keep.txt").write_bytes(b"earlier results \x00\xff\n")
    return {p.name: p.read_bytes() for p in out.iterdir()}


@pytest.mark.parametrize("case", list(REFUSED))
def test_malformed_bundle_refused_by_the_cli(case, bases, tmp_path, capsys):
    kind, gz, mutate, words = REFUSED[case]
    csv, side = _copy(bases, kind, tmp_path, gz)
    mutate(csv, side)
    out = tmp_path / "out"
    before = _sentinel(out)
    rc = main(["identify", str(csv), "--model", MODEL[kind], "--out", str(out), "--no-progress"])
    cap = capsys.readouterr()
    assert rc == 2, (case, cap.err)
    err = cap.err.strip()
    assert err.startswith("aerohandling identify: error: ") and "\n" not in err, err
    assert f"{kind}.csv" in err or f"{kind}.json" in err, err  # the file is named
    for w in words:
        assert w in err, (case, w, err)
    assert "Traceback" not in cap.err and cap.out == ""  # refused before any fit
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_ambiguous_or_missing_data_file_refused(bases, tmp_path, capsys):
    csv, side = _copy(bases, "fo", tmp_path)
    (tmp_path / "fo.csv.gz").write_bytes(gzip.compress(csv.read_bytes()))
    out = tmp_path / "out"
    before = _sentinel(out)
    for arg, words in ((tmp_path / "fo", ["fo.csv", "fo.csv.gz", "name one"]),
                       (tmp_path / "gone.json", ["gone.csv", "data file not found"]),
                       (tmp_path, [str(tmp_path), "is a folder", "NAME.csv"])):  # fmt: skip
        rc = main(["identify", str(arg), "--model", "qum", "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 2 and all(w in err for w in words), err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_corpus_size():
    assert len(REFUSED) >= 50 and len(ACCEPTED) >= 10


# ----------------------------------------------------------------------------- accepted


def _same(a, b) -> None:
    assert a.run_ids == b.run_ids
    for rid in a.run_ids:
        ra, rb = a.runs[rid], b.runs[rid]
        np.testing.assert_allclose(ra.t, rb.t, rtol=0, atol=1e-12)
        assert set(ra.signals) == set(rb.signals)
        for k in ra.signals:
            np.testing.assert_allclose(ra.signals[k], rb.signals[k], rtol=1e-12, atol=1e-12)


def _declare(side: Path, **units: str) -> None:
    meta = json.loads(side.read_text())
    for k, u in units.items():
        meta["signals"][k]["unit"] = u
    side.write_text(json.dumps(meta))


ACCEPTED: dict[str, tuple[str, dict[str, tuple[float, str]]]] = {
    # name -> (base, {signal: (factor the file's values carry, declared unit)})
    "z in mm": ("fo", {"z": (1e3, "mm")}),
    "theta in deg": ("fo", {"theta": (180 / math.pi, "deg")}),
    "z in cm, theta in mrad": ("fo", {"z": (100.0, "cm"), "theta": (1e3, "mrad")}),
    "t in ms": ("fo", {"t": (1e3, "ms")}),
    "speed in km/h": ("veh", {"v": (3.6, "km/h")}),
    "speed in mph": ("veh", {"v": (1 / 0.44704, "mph")}),
    "steering in deg, yaw rate in deg/s": (
        "veh",
        {"delta_sw": (180 / math.pi, "°"), "r": (180 / math.pi, "deg/s")},
    ),
    "accelerations in g": ("veh", {"ay": (1 / 9.80665, "g"), "ax": (1 / 9.80665, "g")}),
    "coefficients in percent": ("loads", {"CY": (100.0, "%")}),
    "pressure in kPa": ("loads", {"p_L1": (1e-3, "kPa")}),
    "spelling variants": ("veh", {"ay": (1.0, "m/s2"), "r": (1.0, "rad s^-1")}),
    "angle declared 1 (rad in SI)": ("fo", {"theta": (1.0, "1")}),
    "yaw rate declared 1/s (rad/s in SI)": ("veh", {"r": (1.0, "1/s")}),
    "yaw rate declared s^-1": ("veh", {"r": (1.0, "s^-1")}),
}


@pytest.mark.parametrize("case", list(ACCEPTED))
def test_declared_units_are_converted_to_si(case, bases, tmp_path):
    kind, conv = ACCEPTED[case]
    csv, side = _copy(bases, kind, tmp_path)
    for sig, (k, _) in conv.items():
        scaled(sig, k)(csv, side)
    _declare(side, **{sig: u for sig, (_, u) in conv.items()})
    b, ref = load_bundle(csv), load_bundle(bases[kind])
    _same(b, ref)
    converted = {s for s, (_, u) in conv.items() if normalise(u) != ref.signals[s]["unit"]}
    for sig, (_, u) in conv.items():
        assert b.signals[sig]["unit"] == ref.signals[sig]["unit"]
        assert b.signals[sig].get("declared_unit") == (u if sig in converted else None)
    assert {c["field"] for c in b.conversions} == {f"signals.{s}" for s in converted}
    assert (case == "spelling variants") == (not converted)


def test_amplitude_unit_is_converted(bases, tmp_path):
    csv, side = _copy(bases, "fo", tmp_path)
    ref = load_bundle(bases["fo"])
    a = ref.runs["p17"].meta["amplitude"]
    js(lambda m: m["runs"]["p17"].update(amplitude=math.degrees(a), amplitude_unit="deg"))(
        csv, side
    )
    js(lambda m: m["runs"]["h05"].update(amplitude=8.0, amplitude_unit="mm"))(csv, side)
    b = load_bundle(csv)
    assert b.runs["p17"].meta["amplitude"] == pytest.approx(a, abs=1e-15)
    assert b.runs["p17"].meta["amplitude_unit"] == "rad"
    assert b.runs["h05"].meta["amplitude"] == pytest.approx(0.008, abs=1e-15)
    fields = {c["field"]: c for c in b.conversions}
    assert fields["runs.p17.amplitude"]["declared_unit"] == "deg"
    assert fields["runs.h05.amplitude"]["scale"] == 1e-3


@pytest.mark.parametrize("where", ["data", "sidecar", "both, gzip"])
def test_utf8_bom_is_accepted(where, bases, tmp_path):
    csv, side = _copy(bases, "fo", tmp_path, gz=where.endswith("gzip"))
    bom = b"\xef\xbb\xbf"
    if where != "sidecar":
        text = bom + (gzip.decompress(csv.read_bytes()) if where.endswith("gzip") else
                      csv.read_bytes())  # fmt: skip
        csv.write_bytes(gzip.compress(text) if where.endswith("gzip") else text)
    if where != "data":
        side.write_bytes(bom + side.read_bytes())
    b = load_bundle(csv)
    _same(b, load_bundle(bases["fo"]))


def test_crlf_and_padded_header_are_accepted(bases, tmp_path):
    csv, side = _copy(bases, "veh", tmp_path)
    ls = csv.read_text().splitlines()
    ls[0] = ", ".join(ls[0].split(","))
    csv.write_bytes(("\r\n".join(ls) + "\r\n").encode())
    _same(load_bundle(csv), load_bundle(bases["veh"]))


def test_valid_bases_pass_every_check(bases):
    for kind, p in bases.items():
        b = load_bundle(p)
        check_identifiable(b)
        assert b.conversions == [], kind


def test_missing_unit_is_the_contract_unit(bases, tmp_path):
    csv, side = _copy(bases, "veh", tmp_path)
    js(lambda m: m["signals"]["delta_sw"].pop("unit"))(csv, side)
    b = load_bundle(csv)
    assert b.signals["delta_sw"]["unit"] == "rad" and b.conversions == []


# ----------------------------------------------------------------------------- --out


def test_out_that_is_a_file_is_refused_before_reading(bases, tmp_path, capsys):
    out = tmp_path / "out"
    out.write_bytes(b"not a folder")
    rc = main(["identify", str(bases["fo"]), "--model", "qum", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err and str(out) in err and "not a folder" in err
    assert out.read_bytes() == b"not a folder"
    rc = main(["identify", str(bases["fo"]), "--model", "qum", "--out", str(out / "sub")])
    assert rc == 2 and "not a folder" in capsys.readouterr().err


def test_negative_max_steps_is_refused_before_reading(bases, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["identify", str(bases["fo"]), "--model", "qum", "--out", str(out),
               "--max-steps", "-1"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "--max-steps" in err and "-1" in err and not out.exists()


def test_read_only_out_is_refused_before_the_fit(bases, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                       capture_output=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here: {r.stderr.decode().strip()}")
    try:
        for out in (ro, ro / "new"):
            rc = main(["identify", str(bases["fo"]), "--model", "qum", "--out", str(out),
                       "--no-progress"])  # fmt: skip
            cap = capsys.readouterr()
            assert rc == 2 and "--out" in cap.err and "Read-only file system" in cap.err
            assert cap.out == ""  # no fit ran: its summary would be on stdout
        assert list(ro.iterdir()) == []
    finally:
        subprocess.run(["umount", str(ro)], check=False)


# ----------------------------------------------------------------------------- plausibility


def test_steering_angle_in_degrees_is_flagged(bases, tmp_path, capsys, monkeypatch):
    """A steering angle logged in deg but declared rad loads (it is within 20 rad) and fits,
    but its steering ratio (x57) is flagged in identification.json, report.html and stdout."""
    from aerohandling.identification.vehicle import VehicleSession

    monkeypatch.setattr(VehicleSession, "figures", lambda self, result: [])  # seconds saved
    csv, side = _copy(bases, "veh", tmp_path)
    scaled("delta_sw", 180 / math.pi)(csv, side)
    out = tmp_path / "out"
    rc = main(["identify", str(csv), "--model", "single_track", "--out", str(out),
               "--no-progress", "--max-steps", "0"])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    doc = json.loads((out / "identification.json").read_text())
    flags = {p["parameter"]: p for p in doc["plausibility"]}
    p = flags["r.base/single_track.steering_ratio"]
    assert p["value"] > 200 and p["allowed"] == "[5, 40]"
    assert "deg" in p["likely_cause"] and "signals.delta_sw.unit" in p["likely_cause"]
    assert "IMPLAUSIBLE r.base/single_track.steering_ratio" in cap.out
    html = (out / "report.html").read_text()
    assert "Plausibility of the identified parameters" in html and "looks logged in deg" in html


def test_plausibility_rules():
    from aerohandling.identification.plausibility import check

    doc = {
        "kind": "vehicle_test",
        "final": {
            "parameters": {
                "r.base/single_track.steering_ratio": 15.0,
                "r.base/single_track.cf_per_mass": -20.0,
                "r.base/single_track.cr_per_mass": 90.0,
                "r.time_delay/delta_sw.tau_s": -0.1,  # a skew: either sign
                "r.first_order_lag/r.tau_s": -0.05,
                "CZ.added_mass/z.c_m": 0.0,
                "CY.sensor_resonance.fn_hz": None,
            }
        },
    }
    got = {p["parameter"]: p for p in check(doc)}
    assert set(got) == {
        "r.base/single_track.cf_per_mass",
        "r.first_order_lag/r.tau_s",
        "CZ.added_mass/z.c_m",
        "CY.sensor_resonance.fn_hz",
    }
    assert got["r.base/single_track.cf_per_mass"]["allowed"] == "(0, 10000] m/s^2/rad"
    assert got["CY.sensor_resonance.fn_hz"]["value"] is None
    doc["final"]["parameters"] = {"r.base/single_track.steering_ratio": 0.26}
    assert "logged in rad" in check(doc)[0]["likely_cause"]


def test_vehicle_parameter_file_radius_of_gyration(tmp_path):
    import yaml

    from aerohandling.core.config import ConfigError
    from aerohandling.vehicle.params import load_vehicle

    src = ROOT / "configs" / "vehicles" / "hatchback_c_segment.yaml"
    data = yaml.safe_load(src.read_text())
    data["chassis"]["yaw_inertia"]["value"] *= 1e3  # g m^2 instead of kg m^2
    bad = tmp_path / "v.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="radius of gyration"):
        load_vehicle(bad)
    data["chassis"]["yaw_inertia"]["value"] /= 1e3
    data["steering"]["ratio"]["value"] = 0.0
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"steering.ratio.*> 1"):
        load_vehicle(bad)


def test_load_bundle_raises_bundle_error_only(bases, tmp_path):
    """Every refused case is a BundleError from the library too (not zlib.error, csv.Error,
    OSError or an IndexError): the CLI's exit 2 comes from that."""
    for case in ("gzip flipped byte, stream", "NUL byte", "sidecar not UTF-8", "1e300 in data"):
        kind, gz, mutate, _ = REFUSED[case]
        d = tmp_path / case.replace(" ", "_").replace(",", "")
        d.mkdir()
        csv, side = _copy(bases, kind, d, gz)
        mutate(csv, side)
        with pytest.raises(BundleError):
            load_bundle(csv)


# ----------------------------------------------------------------------------- fuzz


def _sidecar_paths(o: object, p: tuple = ()):
    if isinstance(o, dict):
        for k, v in o.items():
            yield p + (k,)
            yield from _sidecar_paths(v, p + (k,))


def _byte_edit(seed: float, csv: Path, side: Path) -> None:
    import random

    r = random.Random(seed)
    target = side if r.random() < 0.5 else csv
    b = bytearray(target.read_bytes())
    for _ in range(r.choice((1, 2, 5))):
        i = r.randrange(len(b))
        b[i : i + r.choice((0, 1))] = bytes([r.choice(b'0.,-e\n"{}:nN \xff')])
    target.write_bytes(bytes(b))


def _put(path: tuple, value: object, meta: dict) -> None:
    o = meta
    for k in path[:-1]:
        o = o[k]
    o[path[-1]] = value


def test_random_corruptions_give_a_bundle_error_or_a_valid_bundle(bases, tmp_path):
    """Seeded fuzzing: random byte edits of either file, and every sidecar field replaced by a
    value of another type; each load gives a BundleError or a bundle, never another exception
    or a numpy warning (what the CLI would print as a traceback)."""
    import random
    import warnings
    from functools import partial

    rng = random.Random(17)
    other = [True, None, "x", math.nan, -math.inf, -1, 1e300, [1], {"a": 1}]
    cases = [(rng.choice(("fo", "veh", "loads")), rng.random() < 0.3,
              partial(_byte_edit, rng.random())) for _ in range(90)]  # fmt: skip
    for kind in ("fo", "veh"):
        meta = json.loads(bases[kind].with_suffix(".json").read_text())
        cases += [(kind, False, js(partial(_put, p, rng.choice(other))))
                  for p in _sidecar_paths(meta)]  # fmt: skip
    refused = 0
    for i, (kind, gz, edit) in enumerate(cases):
        d = tmp_path / str(i)
        d.mkdir()
        csv, side = _copy(bases, kind, d, gz)
        edit(csv, side)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                check_identifiable(load_bundle(csv))
            except BundleError:
                refused += 1
    assert refused > len(cases) // 2


@pytest.mark.parametrize("fail_at", [1, 2])
def test_full_disk_while_writing_outputs_changes_nothing(tmp_path, monkeypatch, fail_at):
    """ENOSPC on the JSON or on the report: the old pair stays byte-identical, no staged file
    is left, and the error (an OutputDirError, exit 2 at the CLI) names --out and the cause."""
    import errno
    import types

    from aerohandling.core.files import OutputDirError, atomic_write_text
    from identification import api

    out = tmp_path / "out"
    _sentinel(out)
    (out / "identification.json").write_text('{"old": true}')
    (out / "report.html").write_text("<p>old</p>")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = []

    def write(path, text):
        calls.append(path)
        if len(calls) == fail_at:
            raise OSError(errno.ENOSPC, "No space left on device")
        return atomic_write_text(path, text)

    monkeypatch.setattr(api, "atomic_write_text", write)
    monkeypatch.setattr(api, "render_html", lambda *a: "<p>new</p>")
    ident = types.SimpleNamespace(json_text='{"new": true}', session=None, result=None,
                                  report=None)  # fmt: skip
    with pytest.raises(OutputDirError, match=r"--out .*No space left on device.*nothing in it"):
        api.write_outputs(ident, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    fresh = tmp_path / "fresh"
    calls.clear()
    with pytest.raises(OutputDirError):
        api.write_outputs(ident, fresh)
    assert not fresh.exists()
    monkeypatch.setattr(api, "atomic_write_text", atomic_write_text)
    api.write_outputs(ident, out)
    assert (out / "report.html").read_text() == "<p>new</p>"
    assert sorted(p.name for p in out.iterdir()) == [
        "identification.json",
        "keep.txt",
        "report.html",
    ]
