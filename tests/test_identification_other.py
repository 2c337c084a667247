"""Identification of vehicle tests (single track, real comma2k19 road data) and load time
series (spectral model), and the reduced detection benchmark."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aerohandling.cli import main
from aerohandling.identification import identify
from aerohandling.identification.bench import (
    Trial,
    run,
    summarize,
    trials,
)
from aerohandling.identification.synth import load_series, vehicle_test, write

ROOT = Path(__file__).resolve().parents[1]
COMMA = ROOT / "data" / "real" / "comma2k19_rav4_segment.csv"


# ----------------------------------------------------------------------------- vehicle


@pytest.fixture(scope="module")
def comma():
    if not COMMA.exists():
        pytest.skip("real data missing")
    return identify(COMMA, "single_track")


def test_comma2k19_joint_fit_reports_before_after(comma):
    """Issue #13 changed what this pins: the outputs are fitted jointly at 100 Hz and every
    step must not worsen the held-out free-run error (before: r then ay at 20 Hz, with a
    gyro bias and an ay bias as separate steps). The joint fit explains the yaw-rate bias,
    the ay bias and the steering offset at once as a road bank (highway crossfall)."""
    rep = comma.report
    steps = rep["steps"]
    assert steps
    for s in steps:
        assert s["validation_nrmse_after"] <= s["validation_nrmse_before"]
    for ch in ("r", "ay"):
        assert rep["final"]["nrmse"][ch] < rep["baseline"]["nrmse"][ch]
        val = rep["validation"]
        assert val["final"]["validation"][ch] < val["stages"][0]["validation"][ch]
    base = rep["baseline"]["parameters"]
    assert 10 < base["r.base/single_track.steering_ratio"] < 40
    prof = rep["profiles"]
    lo, hi = prof["steering_ratio"]["approx_95"]
    assert lo <= prof["steering_ratio"]["best"] <= hi


@pytest.mark.slow
def test_synthetic_vehicle_skew_recovered():
    syn = vehicle_test("time_delay", "large", seed=11)
    rep = identify(syn.bundle, "single_track").report
    s = rep["steps"][0]
    assert s["effect"] == "time_delay" and s["target"] == "delta_sw"
    assert s["parameters"]["tau_s"] == pytest.approx(0.15, abs=0.02)
    ratio = rep["final"]["parameters"]["r.base/single_track.steering_ratio"]
    assert ratio == pytest.approx(15.0, rel=0.05)


def test_vehicle_without_wheelbase_refused(tmp_path, capsys):
    syn = vehicle_test(None, seed=1, duration=20.0)
    csv = write(syn, tmp_path / "veh.csv")
    side = csv.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta["vehicle"].pop("wheelbase_m")
    side.write_text(json.dumps(meta))
    out = tmp_path / "o"
    assert main(["identify", str(csv), "--model", "single_track", "--out", str(out)]) == 2
    assert "wheelbase_m" in capsys.readouterr().err and not out.exists()


# ----------------------------------------------------------------------------- loads


@pytest.mark.slow
def test_load_series_line_found_end_to_end(tmp_path, capsys):
    syn = load_series("periodic_disturbance", "large", (40.0,), seed=2, duration=10.0)
    csv = write(syn, tmp_path / "loads.csv")
    out = tmp_path / "o"
    assert main(["identify", str(csv), "--model", "spectral", "--out", str(out)]) == 0
    doc = json.loads((out / "identification.json").read_text())
    s = doc["steps"][0]
    assert s["effect"] == "periodic_disturbance" and s["channel"] == "CY"
    assert s["parameters"]["f_hz"] == pytest.approx(9.3, abs=0.05)
    assert "data:image/png;base64," in (out / "report.html").read_text()


def test_load_series_resonance_fixed_in_hz():
    syn = load_series("sensor_resonance", "large", (40.0,), seed=4, duration=10.0)
    rep = identify(syn.bundle, "spectral").report
    fn = [s["parameters"]["fn_hz"] for s in rep["steps"] if s["effect"] == "sensor_resonance"]
    assert fn and all(abs(f - 11.7) < 0.3 for f in fn)


# ----------------------------------------------------------------------------- benchmark


@pytest.mark.parametrize(
    "effects,nulls",
    [
        pytest.param(
            ["added_mass", "drift", "sensor_resonance", "periodic_disturbance"], 6,
            marks=pytest.mark.slow,
        ),
        pytest.param(["added_mass"], 1, marks=pytest.mark.slow),
    ],
)  # fmt: skip
def test_reduced_detection_benchmark(effects, nulls):  # nulls: per noise colour
    """A reduced benchmark: large effects in coloured noise at one speed, and nulls. The full
    one (benchmarks/bench_identification.py) gives the rates of docs/identification.md."""
    tl = trials(
        effects, sizes=("large",), noises=("coloured",), levels=(1.0,), speeds=((40.0,),), seed0=7
    )
    tl += trials(
        [None],
        per_condition=nulls,
        noises=("white", "coloured"),
        levels=(1.0,),
        speeds=((40.0,),),
        seed0=700,
    )
    tl += [
        Trial("sensor_bias", "large", "white", 1.0, (), 71, "vehicle_test"),
        Trial(None, "-", "white", 1.0, (), 72, "vehicle_test"),
    ]
    out = run(tl, workers=1)
    rows = summarize(out)
    for eff in effects:
        assert rows[eff]["attributed"] == 1.0, (eff, rows[eff])
    assert rows["none"]["detected"] == 0.0  # false positives
    vrows = summarize(out, "vehicle_test")
    assert vrows["sensor_bias"]["attributed"] == 1.0 and vrows["none"]["detected"] == 0.0
    errs = [o.param_error() for o in out if o.trial.effect]
    assert all(e is not None and e < 0.1 for e in errs)


@pytest.mark.slow
def test_benchmark_false_positive_rate_slow():
    """48 null trials over every noise condition: no false positive (the full benchmark has
    96 + 20)."""
    tl = trials([None], per_condition=6, seed0=5000)
    out = run(tl)
    assert np.mean([o.detected for o in out]) <= 0.01
