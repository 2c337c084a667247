"""Measurement bundle reader/validator (data/FORMAT.md §1)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from aerohandling.measurements.bundle import BundleError, bundle_paths, load_bundle, write_bundle

ROOT = Path(__file__).resolve().parent.parent


def _shared(rel: str) -> Path | None:
    for base in (ROOT / "data", Path("/work/shared/data")):
        if (base / rel).is_file():
            return base / rel
    return None


AHMED = _shared("examples/ahmed_forced_oscillation.csv.gz")
COMMA = _shared("real/comma2k19_rav4_segment.csv")


def loads_bundle(tmp_path: Path, name: str = "loads.csv", n: int = 200, runs: int = 2) -> Path:
    rng = np.random.default_rng(0)
    data = {
        f"r{i}": {c: rng.standard_normal(n) * 0.01 for c in ("CY", "CMZ", "CMX")}
        for i in range(runs)
    }
    return write_bundle(
        tmp_path / name,
        "load_time_series",
        500.0,
        data,
        body={"L_m": 1.183, "A_m2": 0.16668, "U_mps": 40.0},
        runs_meta={f"r{i}": {"config": "baseline"} for i in range(runs)},
        description="fixture",
    )


def edit_csv(path: Path, fn) -> None:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def edit_json(path: Path, fn) -> None:
    side = path.with_name(path.name.removesuffix(".csv").removesuffix(".csv.gz") + ".json")
    meta = json.loads(side.read_text())
    fn(meta)
    side.write_text(json.dumps(meta))


# ------------------------------------------------------------------------------ round trip


def test_round_trip_multi_run_csv_and_gz(tmp_path):
    for name in ("a.csv", "b.csv.gz"):
        p = loads_bundle(tmp_path, name, n=300, runs=3)
        b = load_bundle(p)
        assert b.kind == "load_time_series" and b.sample_rate_hz == 500.0
        assert b.run_ids == ["r0", "r1", "r2"]
        assert b.runs["r1"].meta == {"config": "baseline"}
        assert b.body["L_m"] == 1.183 and b.description == "fixture"
        r = b.runs["r2"]
        assert r.t.dtype == np.float64 and r.t.shape == (300,) and r.t[0] == 0.0
        assert r.t[-1] == pytest.approx(299 / 500.0)
        assert set(r.signals) == {"CY", "CMZ", "CMX"} and r.signals["CY"].dtype == np.float64
        assert b.signals["CY"] == {"unit": "1"} and b.signal_names == ["CY", "CMZ", "CMX"]
        assert b.concatenated("CMZ").shape == (900,)
    rng = np.random.default_rng(0)
    assert b.runs["r0"].signals["CY"] == pytest.approx(rng.standard_normal(300) * 0.01, rel=1e-9)


def test_single_run_and_stem_resolution(tmp_path):
    p = write_bundle(
        tmp_path / "veh",
        "vehicle_test",
        100.0,
        {k: np.linspace(0, 1, 50) for k in ("delta_sw", "v", "r", "ay")},
        signals={"v": {"unit": "m/s", "role": "input"}},
        vehicle={"wheelbase_m": 2.62},
    )
    assert p.name == "veh.csv"
    for q in (p, tmp_path / "veh", tmp_path / "veh.json"):
        b = load_bundle(q)
        assert b.run_ids == ["0"] and len(b.runs["0"]) == 50
        assert b.vehicle == {"wheelbase_m": 2.62} and b.signals["v"]["role"] == "input"
    gz = write_bundle(
        tmp_path / "g.csv.gz",
        "vehicle_test",
        100.0,
        {k: np.zeros(20) for k in ("delta_sw", "v", "r", "ay")},
    )
    assert bundle_paths(gz) == (gz, tmp_path / "g.json")
    assert load_bundle(tmp_path / "g").path == gz
    # a single run named in the sidecar keeps that name
    edit_json(p, lambda m: m.update(runs={"seg40": {"note": "x"}}))
    assert load_bundle(p).run_ids == ["seg40"]


# -------------------------------------------------------------------------------- refusals


def test_missing_sidecar_and_data(tmp_path):
    p = loads_bundle(tmp_path)
    (tmp_path / "loads.json").unlink()
    with pytest.raises(BundleError, match=r"loads\.csv: sidecar loads\.json not found"):
        load_bundle(p)
    with pytest.raises(BundleError, match="data file not found"):
        load_bundle(tmp_path / "nothing.csv")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda m: m.update(format="aerohandling-measurement/2"), "field 'format' must be"),
        (lambda m: m.pop("format"), "field 'format' must be"),
        (lambda m: m.update(kind="wind_tunnel"), "field 'kind' must be one of"),
        (lambda m: m.update(sample_rate_hz=-5), "sample_rate_hz"),
        (lambda m: m.update(sample_rate_hz="fast"), "sample_rate_hz"),
        (lambda m: m["signals"].pop("CMX"), r"column\(s\) \['CMX'\] not in the sidecar"),
        (lambda m: m["signals"].update(p_L1={"unit": "1"}), r"signal\(s\) \['p_L1'\] declared"),
        (lambda m: m["runs"].pop("r1"), r"run\(s\) \['r1'\] have no entry"),
        (lambda m: m["runs"].update(r9={}), r"run\(s\) \['r9'\] of the sidecar have no rows"),
        (lambda m: m["body"].pop("L_m"), "field 'body.L_m' must be a positive number"),
        (lambda m: m.pop("body"), "body.L_m"),
    ],
)
def test_bad_sidecar(tmp_path, edit, match):
    p = loads_bundle(tmp_path)
    edit_json(p, edit)
    with pytest.raises(BundleError, match=match) as err:
        load_bundle(p)
    assert "loads" in str(err.value)


def test_sidecar_not_json(tmp_path):
    p = loads_bundle(tmp_path)
    (tmp_path / "loads.json").write_text("{not json")
    with pytest.raises(BundleError, match=r"loads\.json: not valid JSON"):
        load_bundle(p)


def test_kind_needs_its_columns(tmp_path):
    p = write_bundle(
        tmp_path / "x.csv",
        "load_time_series",
        100.0,
        {"CY": np.zeros(50), "CMZ": np.zeros(50)},
        body={"L_m": 1, "A_m2": 1, "U_mps": 1},
    )
    with pytest.raises(BundleError, match=r"kind 'load_time_series' needs column\(s\) \['CMX'\]"):
        load_bundle(p)


def test_missing_t_column(tmp_path):
    p = loads_bundle(tmp_path)
    edit_csv(p, lambda ls: [",".join(x.split(",")[:1] + x.split(",")[2:]) for x in ls])
    with pytest.raises(BundleError, match="missing column 't'"):
        load_bundle(p)


def test_non_numeric_value_names_column_and_row(tmp_path):
    p = loads_bundle(tmp_path)

    def bad(ls):
        f = ls[5].split(",")
        f[3] = "oops"
        ls[5] = ",".join(f)
        return ls

    edit_csv(p, bad)
    with pytest.raises(BundleError, match=r"column 'CMZ' is not numeric: 'oops' at row 6"):
        load_bundle(p)


def test_nan_and_inf_refused(tmp_path):
    for token in ("nan", "inf"):
        p = loads_bundle(tmp_path, f"{token}.csv")

        def bad(ls, token=token):
            f = ls[9].split(",")
            f[4] = token
            ls[9] = ",".join(f)
            return ls

        edit_csv(p, bad)
        with pytest.raises(
            BundleError, match=r"column 'CMX' has 1 NaN/inf value\(s\), first at row 10"
        ):
            load_bundle(p)


def test_ragged_row(tmp_path):
    p = loads_bundle(tmp_path)
    edit_csv(p, lambda ls: ls[:7] + [ls[7] + ",1.0"] + ls[8:])
    with pytest.raises(BundleError, match="row 8 has 6 fields, the header has 5"):
        load_bundle(p)


def test_non_monotonic_t_names_run(tmp_path):
    p = loads_bundle(tmp_path)

    def swap(ls):
        i = 200 + 11  # inside run r1
        ls[i], ls[i + 1] = ls[i + 1], ls[i]
        return ls

    edit_csv(p, swap)
    with pytest.raises(BundleError, match=r"run 'r1': column 't' not increasing at row 213"):
        load_bundle(p)


def test_non_uniform_sampling(tmp_path):
    p = write_bundle(
        tmp_path / "u.csv",
        "vehicle_test",
        100.0,
        {
            "t": np.r_[np.arange(30) * 0.01, 0.3 + np.arange(30) * 0.012],
            **{k: np.zeros(60) for k in ("delta_sw", "v", "r", "ay")},
        },
    )
    with pytest.raises(
        BundleError, match=r"sampling not uniform at sample_rate_hz=100: step 0.012 s"
    ):
        load_bundle(p)
    # a slightly wrong declared rate is caught by the mean step even if each step passes
    q = write_bundle(
        tmp_path / "w.csv",
        "vehicle_test",
        100.0,
        {"t": np.arange(500) * 0.01004, **{k: np.zeros(500) for k in ("delta_sw", "v", "r", "ay")}},
    )
    with pytest.raises(BundleError, match="sampling not uniform"):
        load_bundle(q)
    # rounding of t in the file (5 decimals at 400 Hz) is accepted
    ok = write_bundle(
        tmp_path / "ok.csv",
        "vehicle_test",
        300.0,
        {k: np.zeros(100) for k in ("delta_sw", "v", "r", "ay")},
        fmt="%.5f",
    )
    assert len(load_bundle(ok).runs["0"]) == 100


def test_t_must_start_at_zero(tmp_path):
    p = write_bundle(
        tmp_path / "s.csv",
        "vehicle_test",
        10.0,
        {"t": 5 + np.arange(40) * 0.1, **{k: np.zeros(40) for k in ("delta_sw", "v", "r", "ay")}},
    )
    with pytest.raises(BundleError, match="must start at 0 s, starts at 5 s"):
        load_bundle(p)


def test_too_few_samples_or_runs(tmp_path):
    p = loads_bundle(tmp_path, n=10)
    with pytest.raises(BundleError, match=r"run 'r0': 10 samples, at least 16 needed"):
        load_bundle(p)
    assert len(load_bundle(p, min_samples=5).runs) == 2
    q = loads_bundle(tmp_path, "q.csv", runs=2)
    with pytest.raises(BundleError, match=r"2 run\(s\), at least 3 needed"):
        load_bundle(q, min_runs=3)


def test_empty_and_duplicate_header(tmp_path):
    p = loads_bundle(tmp_path)
    p.write_text("")
    with pytest.raises(BundleError, match="empty file"):
        load_bundle(p)
    p = loads_bundle(tmp_path)
    edit_csv(p, lambda ls: [ls[0].replace("CMX", "CMZ")] + ls[1:])
    with pytest.raises(BundleError, match="duplicate column"):
        load_bundle(p)
    p = loads_bundle(tmp_path)
    edit_csv(p, lambda ls: ls[:1])
    with pytest.raises(BundleError, match="no data rows"):
        load_bundle(p)


def test_forced_oscillation_run_metadata(tmp_path):
    sig = {k: np.zeros(400) for k in ("theta", "CX", "CZ", "CMY")}
    sig["z"] = 0.008 * np.sin(2 * np.pi * 2.0 * np.arange(400) / 400.0)
    meta = {"h0": {"motion": "heave", "f_hz": 2.0, "amplitude": 0.008, "U_mps": 40.0}}
    body = {"L_m": 1.044, "A_m2": 0.112}
    p = write_bundle(
        tmp_path / "fo.csv", "forced_oscillation", 400.0, {"h0": sig}, runs_meta=meta, body=body
    )
    assert load_bundle(p).runs["h0"].meta["f_hz"] == 2.0
    edit_json(p, lambda m: m["runs"]["h0"].update(motion="roll"))
    with pytest.raises(BundleError, match="'runs.h0.motion' must be 'heave' or 'pitch'; got"):
        load_bundle(p)


def test_gzip_bundle_written_by_hand(tmp_path):
    side = {
        "format": "aerohandling-measurement/1",
        "kind": "vehicle_test",
        "sample_rate_hz": 2.0,
        "signals": {
            "t": {"unit": "s"},
            **{
                k: {"unit": u}
                for k, u in zip(
                    ("delta_sw", "v", "r", "ay"), ("rad", "m/s", "rad/s", "m/s^2"), strict=True
                )
            },
        },
    }
    (tmp_path / "h.json").write_text(json.dumps(side))
    rows = "t,delta_sw,v,r,ay\n" + "".join(f"{i / 2},0,1,0,0\n" for i in range(20))
    with gzip.open(tmp_path / "h.csv.gz", "wt") as fh:
        fh.write(rows)
    assert load_bundle(tmp_path / "h.csv.gz").runs["0"].signals["v"].sum() == 20.0


# --------------------------------------------------------------------------- shared bundles


@pytest.mark.skipif(AHMED is None, reason="shared Ahmed bundle not present")
def test_shared_ahmed_bundle_reads():
    # its read time is a benchmark figure (benchmarks/), not a test: CI machines are loaded
    b = load_bundle(AHMED)
    assert b.kind == "forced_oscillation" and b.sample_rate_hz == 400.0
    assert len(b.runs) == 24 and sum(len(r) for r in b.runs.values()) == 65576
    h05 = b.runs["h05"]
    assert h05.meta["motion"] == "heave" and h05.meta["f_hz"] == 2.0
    assert np.allclose(np.diff(h05.t), 0.0025, atol=1e-6)
    assert set(h05.signals) == {"z", "theta", "CX", "CZ", "CMY"}
    assert b.body["L_m"] == 1.044


@pytest.mark.skipif(COMMA is None, reason="shared comma2k19 bundle not present")
def test_shared_comma2k19_bundle():
    b = load_bundle(COMMA)
    assert b.kind == "vehicle_test" and b.run_ids == ["0"]
    r = b.runs["0"]
    assert len(r) == 5999 and r.t[-1] == pytest.approx(59.98)
    assert 7.0 < r.signals["v"].mean() < 21.0
    assert b.vehicle["wheelbase_m"] == 2.65


# ------------------------------------------------------------------ vehicle-test signals (#13)


def vehicle_bundle(tmp_path: Path, extra: dict, units: dict | None = None, vehicle=None) -> Path:
    n, fs = 300, 50.0
    t = np.arange(n) / fs
    sig = {
        "delta_sw": 0.3 * np.sin(t),
        "v": np.full(n, 20.0),
        "r": 0.05 * np.sin(t),
        "ay": np.sin(t),
        **extra,
    }
    meta = {k: {"unit": u} for k, u in (units or {}).items()}
    for k in sig:
        meta.setdefault(k, {"unit": {"delta_sw": "rad", "v": "m/s", "r": "rad/s",
                                     "ay": "m/s^2"}.get(k, "1")})  # fmt: skip
    return write_bundle(tmp_path / "veh.csv", "vehicle_test", fs, sig, meta,
                        vehicle=vehicle or {"wheelbase_m": 2.7})  # fmt: skip


@pytest.mark.parametrize(
    "name, unit, scale, bound",
    [
        ("p", "deg/s", np.pi / 180, 10.0),
        ("q", "deg/s", np.pi / 180, 10.0),
        ("beta", "deg", np.pi / 180, 1.6),
        ("delta", "deg", np.pi / 180, 1.0),
    ],
)
def test_new_vehicle_signals_load_convert_and_are_range_checked(tmp_path, name, unit, scale, bound):
    x = 2.0 * np.sin(np.arange(300) / 7.0)  # in the declared unit
    path = vehicle_bundle(tmp_path, {name: x}, {name: unit})
    b = load_bundle(path)
    assert b.signals[name]["unit"] in ("rad", "rad/s")
    assert b.signals[name]["declared_unit"] == unit
    assert np.allclose(b.runs["0"].signals[name], x * scale, rtol=1e-9)
    conv = [c for c in b.conversions if c["declared_unit"] == unit]
    assert len(conv) == 1 and name in conv[0]["field"] and conv[0]["scale"] == pytest.approx(scale)
    # SI in the contract unit: no conversion
    si = "rad/s" if name in ("p", "q") else "rad"
    path = vehicle_bundle(tmp_path, {name: x * scale}, {name: si})
    b = load_bundle(path)
    assert np.allclose(b.runs["0"].signals[name], x * scale, rtol=1e-9) and not b.conversions
    # beyond the bound (a deg column declared rad): refused naming the column and the bound
    big = np.full(300, 1.2 * bound)
    path = vehicle_bundle(tmp_path, {name: big}, {name: si})
    with pytest.raises(BundleError, match=rf"'{name}'.*{bound:g}"):
        load_bundle(path)
    # another dimension: refused with the allowed units
    path = vehicle_bundle(tmp_path, {name: x}, {name: "m"})
    with pytest.raises(BundleError, match="allowed"):
        load_bundle(path)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("mass_kg", -5.0, "vehicle.mass_kg' must be a number > 0 and <= 1e5 .kg.; got -5.0"),
        ("mass_kg", "1400", "vehicle.mass_kg' must be a number > 0"),
        ("mass_kg", True, "vehicle.mass_kg"),
        ("yaw_inertia_kgm2", 5e8, "vehicle.yaw_inertia_kgm2' must be a number > 0 and <= 1e7"),
        ("steering_ratio", 0.5, "vehicle.steering_ratio' must be a number > 1 and <= 40"),
        ("wheelbase_m", 0.0, "vehicle.wheelbase_m"),
    ],
)
def test_bad_vehicle_sidecar_field_is_refused_naming_it(tmp_path, field, value, match):
    path = vehicle_bundle(tmp_path, {}, vehicle={"wheelbase_m": 2.7, field: value})
    with pytest.raises(BundleError, match=match):
        load_bundle(path)


def test_vehicle_sidecar_mass_and_inertia_are_kept(tmp_path):
    veh = {"wheelbase_m": 2.7, "a_m": 1.2, "mass_kg": 1650.0, "yaw_inertia_kgm2": 2700.0,
           "steering_ratio": 14.0, "yaw_radius_of_gyration_m": 1.28}  # fmt: skip
    b = load_bundle(vehicle_bundle(tmp_path, {}, vehicle=veh))
    assert b.vehicle == veh


def test_comma2k19_bundle_rebuilds_from_the_raw_streams_with_p_and_q():
    """data/real/make_comma2k19.py reproduces the shipped columns as written (6 decimals) and
    adds p, q with the ISO signs: a roll rate right side down + rises as a_y builds up (the
    body leans out of a left turn), a pitch rate nose down + as a_x falls (braking)."""
    import importlib.util

    from scipy import signal

    script = ROOT / "data" / "real" / "make_comma2k19.py"
    spec = importlib.util.spec_from_file_location("make_comma2k19", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    shipped = ROOT / "data" / "real" / "comma2k19_rav4_segment.csv"
    cols = mod.build()
    assert mod.csv_text(cols).splitlines() == shipped.read_text().splitlines()
    b = load_bundle(shipped)
    r = b.runs["0"].signals
    assert b.signals["p"]["unit"] == "rad/s" and b.signals["q"]["unit"] == "rad/s"
    assert np.max(np.abs(r["p"] - cols["p"])) <= 5e-7
    bb, aa = signal.butter(2, 2 / 50)  # 2 Hz at 100 Hz

    def smooth(x):
        return signal.filtfilt(bb, aa, x - x.mean())

    c_roll = np.corrcoef(smooth(r["p"]), np.gradient(smooth(r["ay"])))[0, 1]
    c_pitch = np.corrcoef(smooth(r["q"]), np.gradient(smooth(r["ax"])))[0, 1]
    assert c_roll > 0.6 and c_pitch < -0.6  # measured 0.78, -0.75
