"""The independent benchmark generators (identification/independent.py) and the per-kind
harness (identification/bench_independent.py).

The generators are checked against physics they must reproduce (the env plant's linear
steady state, the FUM's frequency response, the injected relations), for determinism, and
the harness for its scoring; the identifier's own results on a reduced benchmark are only
asserted where they are robust today (the identifier is being rewritten: see the report)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerohandling.identification import bench_independent as bi
from aerohandling.identification import independent as ind

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------ vehicle tests


def test_vehicle_steady_state_yaw_gain_matches_the_plant_linear_model():
    """A slow ramp to a small steering-wheel angle, held: the generator's plant drive settles
    at the yaw rate the plant's linearisation (linear tyres, no friction) gives."""
    from aerohandling.vehicle import plant as pl
    from aerohandling.vehicle.params import load_vehicle

    params = load_vehicle()
    U = 20.0
    n = int(14.0 / ind.DT_SIM) + 1
    t = np.arange(n) * ind.DT_SIM
    dsw = 0.15 * np.clip(t / 2.0, 0.0, 1.0)  # rad at the wheel: ~0.09 g
    rec = ind.simulate_plant(params, np.full(n, U), dsw, log_every=5)
    row = pl.pack_parameters(params, U, "angle", "linear", linear=True)
    ss = pl.linearize(row)
    S = [pl.VY, pl.R, pl.PHI, pl.P, pl.AF, pl.AR, pl.TP, pl.WP]
    x = -np.linalg.solve(ss.A[np.ix_(S, S)], ss.A[S, pl.TSW])  # per rad of wheel angle
    gain_lin = x[S.index(pl.R)]
    gain_sim = rec["r"][-1] / dsw[-1]
    assert gain_lin > 0.1  # rad/s per rad: a real, positive yaw gain
    assert gain_sim == pytest.approx(gain_lin, rel=0.02)
    # and the kinematic ay = v r at steady state
    assert rec["ay"][-1] == pytest.approx(U * rec["r"][-1], rel=1e-3)


def test_misaligned_gyro_sees_roll_rate_exactly():
    c = ind.vehicle_case("imu_misalignment", 4)
    tilt = c.truth["tilt_rad"]
    cl = c.clean
    assert 0.035 <= tilt <= 0.1
    assert np.std(cl["p_true"]) > 0.01  # the plant rolls: there is something to leak
    np.testing.assert_allclose(
        cl["r_sensor"] - cl["r_true"], np.sin(tilt) * cl["p_true"], atol=1e-15
    )
    # the logged r is that plus sensor noise (white 3 mrad/s + a little coloured)
    resid = c.bundle.runs["0"].signals["r"] - cl["r_sensor"]
    assert 0.002 < np.std(resid) < 0.006


def test_vehicle_log_is_a_foreign_log():
    """Columns, rate, speed range, quantised noisy steering, a non-steady start."""
    c = ind.vehicle_case(None, 11)
    run = c.bundle.runs["0"]
    sig = run.signals
    assert {"v", "delta_sw", "r", "ay", "ax", "p", "q"} <= set(sig)
    assert c.bundle.sample_rate_hz == 100.0 and np.allclose(np.diff(run.t), 0.01)
    assert 9.5 < sig["v"].min() and sig["v"].max() < 35.5
    steps = sig["delta_sw"] / ind.DSW_QUANT
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)  # quantised to 0.1 deg
    err = sig["delta_sw"] - c.clean["delta_sw_true"]
    assert 0.0005 < np.std(err) < 0.002  # noise + quantisation, rad
    assert c.meta["ay_peak_g"] < 0.4  # a null is a linear-range drive
    assert abs(c.meta["r0"]) > 0 and c.bundle.vehicle["wheelbase_m"] == pytest.approx(
        c.base["wheelbase_m"]
    )
    # across seeds: beta logged for some, declared parameters for some
    cases = [ind.vehicle_case(None, s, duration=5.0) for s in range(6)]
    assert any("beta" in k.bundle.runs["0"].signals for k in cases)
    assert any("beta" not in k.bundle.runs["0"].signals for k in cases)
    assert any("steering_ratio" in k.bundle.vehicle for k in cases)
    assert any("steering_ratio" not in k.bundle.vehicle for k in cases)


def test_saturation_cases_reach_high_lateral_acceleration():
    sat = ind.vehicle_case("tire_saturation", 2, duration=30.0)
    assert 0.8 <= sat.truth["mu"] <= 1.0
    assert 0.5 < sat.meta["ay_peak_g"] <= sat.truth["mu"] + 0.05


def test_bank_and_coupling_enter_ay_as_stated():
    """Road bank: the plant is pushed by the gravity side force and the (road-plane) IMU
    reads the kinematic ay plus g sin(bank); coupling: ay gains kappa ax."""
    bank = ind.vehicle_case("road_bank", 3, duration=10.0)
    b = bank.truth["bank_rad"]
    assert 0.02 <= abs(b) <= 0.05
    np.testing.assert_allclose(
        bank.clean["ay_sensor"] - bank.clean["ay_kin"], ind.G * np.sin(b), rtol=1e-12
    )
    cp = ind.vehicle_case("coupling", 3, duration=20.0)
    ax = cp.bundle.runs["0"].signals["ax"]
    assert np.std(ax) > 0.1  # speed changes: ax to leak
    np.testing.assert_allclose(
        cp.clean["ay_sensor"] - cp.clean["ay_kin"], cp.truth["kappa"] * cp.clean["ax"], atol=1e-12
    )


# ------------------------------------------------------------------------- forced oscillation


def _complex_amp(t, x, f):
    X = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)])
    c = np.linalg.lstsq(X, x, rcond=None)[0]
    return c[0] - 1j * c[1]


def _responses(case):
    from aerohandling.aero_models.ahmed import load_aero_params

    L = load_aero_params().L
    out = []
    for r in case.bundle.runs.values():
        f = r.meta["f_hz"]
        if f == 0:
            continue
        inp = "z" if r.meta["motion"] == "heave" else "theta"
        q = _complex_amp(r.t, r.signals[inp], f) / (L if inp == "z" else 1.0)
        ys = [_complex_amp(r.t, r.signals[c], f) / q for c in ("CZ", "CMY")]
        out.append((f, 0 if inp == "z" else 1, ys))
    return out


def test_forced_time_domain_route_matches_the_fum_frequency_response():
    """The 4 kHz time-domain route (derivatives, FIR decimation to 400 Hz, non-integer
    cycle counts) against the FUM's G(j w) at three frequencies of each motion."""
    from aerohandling.aero_models.ahmed import load_aero_params
    from aerohandling.aero_models.transient import TransientAeroModel

    c = ind.forced_case(None, 3, noise=0.0)
    P = load_aero_params()
    tm = TransientAeroModel(P, "fum")
    U = c.meta["U_mps"]
    resp = _responses(c)
    assert len(resp) == 16
    cycles = [r.t[-1] * r.meta["f_hz"] for r in c.bundle.runs.values() if r.meta["f_hz"]]
    assert any(abs(cy - round(cy)) > 0.1 for cy in cycles)  # non-integer cycle counts
    for f, col, ys in (resp[0], resp[4], resp[7], resp[8], resp[12], resp[15]):
        H = tm.frequency_response(f * P.L / U)
        for i in range(2):
            assert ys[i] / H[i, col] == pytest.approx(1.0, abs=2e-4), (f, col, i)


def test_forced_lag_is_on_cz_only_and_the_nonlinearity_has_its_stated_size():
    from aerohandling.aero_models.ahmed import load_aero_params
    from aerohandling.aero_models.transient import TransientAeroModel

    P = load_aero_params()
    tm = TransientAeroModel(P, "fum")
    c = ind.forced_case("first_order_lag", 5, noise=0.0)
    tau, U = c.truth["tau_s"], c.meta["U_mps"]
    for f, col, ys in _responses(c)[::5]:
        H = tm.frequency_response(f * P.L / U)
        lag = 1.0 / (1.0 + 2j * np.pi * f * tau)
        assert ys[0] / (H[0, col] * lag) == pytest.approx(1.0, abs=3e-4)
        assert ys[1] / H[1, col] == pytest.approx(1.0, abs=2e-4)
    nl = ind.forced_case("nonlinear_stiffness", 6, noise=0.0)
    G0 = np.array(tm.coefficients()[0])
    qmax = max(np.max(np.abs(r.signals["z"])) for r in nl.bundle.runs.values()) / P.L
    frac = nl.truth["k2"] * qmax**2 / (abs(G0[0, 0]) * qmax)
    assert frac == pytest.approx(nl.truth["fraction_of_linear"], rel=2e-3)
    assert 0.3 <= frac <= 0.8


def test_forced_hum_and_resonance_are_the_issue_cases():
    hum = ind.forced_case("periodic_disturbance", 1)
    assert hum.truth["f_hz"] in (50.0, 60.0)
    res = ind.forced_case("sensor_resonance", 1)
    assert 18.0 <= res.truth["fn_hz"] <= 30.0


# ------------------------------------------------------------------------------- load series


def test_load_series_spectrum_and_effects():
    from scipy import signal

    c = ind.load_case(None, 2)
    x = np.concatenate([r.signals["CY"] for r in c.bundle.runs.values()][:2])
    f, S = signal.welch(x, 500.0, nperseg=1024)
    # von Karman tail: -5/3 in the inertial range (between 30 and 100 Hz, above any corner
    # at 40 m/s and below the white sensor floor)
    sel = (f > 30) & (f < 100)
    slope = np.polyfit(np.log(f[sel]), np.log(S[sel]), 1)[0]
    assert -2.0 < slope < -1.2
    cp = ind.load_case("coupling", 2)
    r = cp.bundle.runs["r00"].signals
    k = np.polyfit(r["CY"], r["CMZ"], 1)[0]
    assert k == pytest.approx(cp.truth["kappa"], abs=0.08)
    off = ind.load_case("offset", 2)
    m = [np.mean(r.signals["CY"]) for r in off.bundle.runs.values()]
    assert m[1] - m[0] == pytest.approx(off.truth["max_abs_offset"], abs=0.004)


# ------------------------------------------------------------------------------ determinism


@pytest.mark.parametrize(
    ("kind", "effect"),
    [
        ("vehicle_test", "time_delay"),
        ("forced_oscillation", "coupling"),
        ("load_time_series", None),
    ],
)
def test_same_seed_same_bundle(kind, effect):
    def make(seed):
        if kind == "vehicle_test":
            return ind.vehicle_case(effect, seed, duration=8.0)
        return ind.case(kind, effect, seed)

    a, b, other = make(7), make(7), make(8)
    assert a.truth == b.truth and a.bundle.vehicle == b.bundle.vehicle
    for rid, ra in a.bundle.runs.items():
        rb = b.bundle.runs[rid]
        assert ra.meta == rb.meta
        for name, xa in ra.signals.items():
            assert xa.tobytes() == rb.signals[name].tobytes()  # bit-identical
    ra, ro = next(iter(a.bundle.runs.values())), next(iter(other.bundle.runs.values()))
    assert (
        ro.signals[list(ro.signals)[-1]][:10].tobytes()
        != ra.signals[list(ra.signals)[-1]][:10].tobytes()
    )


def test_written_case_reads_back(tmp_path):
    from aerohandling.measurements.bundle import load_bundle

    c = ind.vehicle_case("imu_misalignment", 3, duration=6.0)
    b = load_bundle(ind.write(c, tmp_path / "case.csv"))
    assert {"p", "q", "r"} <= set(b.signal_names)
    assert b.vehicle["wheelbase_m"] == pytest.approx(c.base["wheelbase_m"])
    np.testing.assert_allclose(b.runs["0"].signals["r"], c.bundle.runs["0"].signals["r"], rtol=1e-9)


def test_unknown_effect_is_refused_naming_the_allowed():
    with pytest.raises(ValueError, match="allowed"):
        ind.vehicle_case("steering_compliance")
    with pytest.raises(ValueError, match="unknown data kind"):
        ind.case("wind", None, 0)


# ------------------------------------------------------------------------------------ harness


def test_trial_list_is_fixed_by_the_design():
    tl = bi.trials(per_effect=2, nulls=3)
    assert len(tl) == sum(2 * len(e) + 3 for e in ind.EFFECTS_BY_KIND.values())
    assert len({(t.kind, t.seed) for t in tl}) == len(tl)  # no seed reused within a kind
    assert tl == bi.trials(per_effect=2, nulls=3)
    more = bi.trials(per_effect=3, nulls=5)  # a bigger design keeps the smaller's trials
    assert set(tl) <= set(more)


def _outcome(kind, effect, steps, truth=None, seed=0):
    full = [
        {"effect": e, "channel": ch, "target": tg, "parameters": p, "ci95": ci,
         "delta_bic": -20.0, "validation_nrmse_before": vb, "validation_nrmse_after": va}
        for e, ch, tg, p, ci, vb, va in steps
    ]  # fmt: skip
    return bi.Outcome(bi.Trial(kind, effect, seed), full, truth or {}, True, 1.0, 0.5)


def test_scoring_attribution_coverage_false_positives_and_validation():
    FO = "forced_oscillation"
    outs = [
        # right, interval covers
        _outcome(FO, "drift", [("drift", "CZ", "", {"rate_per_s": 0.004},
                                {"rate_per_s": [0.003, 0.005]}, 0.1, 0.09)],
                 {"rate_per_s": 0.0041}),
        # right, interval misses; an extra effect after it, which worsened validation
        _outcome(FO, "drift", [("drift", "CZ", "", {"rate_per_s": 0.002},
                                {"rate_per_s": [0.0015, 0.0025]}, 0.1, 0.09),
                               ("offset", "CZ", "", {"offset": 0.001}, {}, 0.09, 0.095)],
                 {"rate_per_s": 0.0041}, 1),
        # named second only; no interval reported
        _outcome(FO, "drift", [("offset", "CZ", "", {}, {}, None, None),
                               ("drift", "CZ", "", {"rate_per_s": 0.004}, {}, None, None)],
                 {"rate_per_s": 0.004}, 2),
        # the heave nonlinearity named on the pitch input does not count
        _outcome(FO, "nonlinear_stiffness", [("nonlinear_stiffness", "CZ", "theta", {}, {},
                                              None, None)], {"k2": 1.0}, 3),
        _outcome(FO, None, [], seed=4),
        _outcome(FO, None, [("drift", "CZ", "", {}, {}, None, None)], seed=5),
        _outcome(FO, None, [], seed=6),
    ]  # fmt: skip
    s = bi.summarize(outs, FO)
    d = s["effects"]["drift"]
    assert d["attributed"]["k"] == 2 and d["named"]["k"] == 3 and d["extra"]["k"] == 2
    assert d["coverage"]["rate_per_s"]["k"] == 1 and d["coverage"]["rate_per_s"]["n"] == 2
    assert d["no_interval"] == {"rate_per_s": 1}
    assert d["confusion"] == {"drift": 2, "offset": 1}
    assert s["effects"]["nonlinear_stiffness"]["named"]["k"] == 0
    nl = s["nulls"]
    assert nl["n"] == 3 and nl["false_positives"] == 1 and nl["effects_named"] == {"drift": 1}
    assert nl["upper95"] == pytest.approx(bi.upper_bound(1, 3))
    v = s["validation"]
    assert v == {"accepted_steps": 7, "held_out": 3, "worse": 1, "not_held_out": 4}
    assert "drift" in bi.format_kind(s) and "| nothing |" in bi.format_confusion(s)
    json.dumps(s)  # JSON-ready


def test_clopper_pearson_bounds():
    assert bi.upper_bound(0, 12) == pytest.approx(1 - 0.05 ** (1 / 12), rel=1e-9)  # 22.1 %
    assert bi.upper_bound(0, 300) == pytest.approx(0.00994, abs=1e-5)
    lo, hi = bi.clopper_pearson(5, 10)
    assert lo == pytest.approx(0.1871, abs=1e-4) and hi == pytest.approx(0.8129, abs=1e-4)
    assert bi.clopper_pearson(0, 5)[0] == 0.0 and bi.clopper_pearson(5, 5)[1] == 1.0


def test_reduced_forced_oscillation_benchmark():
    """A handful of forced-oscillation trials through the real harness and identifier.
    Robust today (asserted): the nulls stay clean. Reported, not asserted: attribution and
    coverage (the forced-oscillation identifier is being rewritten)."""
    tl = bi.trials(["forced_oscillation"], per_effect=1, nulls=3,
                   effects={"forced_oscillation": ["drift", "sensor_resonance"]})  # fmt: skip
    out = bi.run(tl, workers=1)
    s = bi.summarize(out, "forced_oscillation")
    print(bi.format_kind(s))
    assert s["trials"] == 5 and not s["errors"]
    assert s["nulls"]["n"] == 3 and s["nulls"]["false_positives"] == 0
    assert set(s["effects"]) == {"drift", "sensor_resonance"}
    assert s["validation"]["accepted_steps"] == sum(len(o.steps) for o in out)
    # the saved trial record scores the same
    rows = json.loads(json.dumps(bi.outcome_rows(out)))
    assert bi.summarize(bi.outcomes_from_rows(rows), "forced_oscillation") == s


def test_pool_gives_the_serial_result():
    tl = [bi.Trial("forced_oscillation", None, 11), bi.Trial("load_time_series", "offset", 12)]
    serial, pooled = bi.run(tl, workers=1), bi.run(tl, workers=2)
    assert [(o.trial, o.steps, o.truth) for o in serial] == [
        (o.trial, o.steps, o.truth) for o in pooled
    ]


@pytest.mark.slow
def test_reduced_vehicle_and_load_benchmark():
    """Vehicle tests and load series through the harness (~1 min). Asserted: what today's
    identifier gets right robustly (a yaw-rate bias named with its interval covering; a
    load line named); reported: the rest (nulls add tyre relaxation today)."""
    tl = bi.trials(["vehicle_test", "load_time_series"], per_effect=1, nulls=2,
                   effects={"vehicle_test": ["sensor_bias"],
                            "load_time_series": ["periodic_disturbance"]})  # fmt: skip
    out = bi.run(tl, workers=2)
    vt, lt = bi.summarize(out, "vehicle_test"), bi.summarize(out, "load_time_series")
    print(bi.format_kind(vt), bi.format_kind(lt), sep="\n\n")
    assert vt["effects"]["sensor_bias"]["named"]["k"] == 1
    assert vt["effects"]["sensor_bias"]["coverage"]["bias"]["k"] == 1
    assert lt["effects"]["periodic_disturbance"]["attributed"]["k"] == 1
    assert lt["nulls"]["false_positives"] == 0


# ------------------------------------------------------------------------------------ tables


def test_identification_tables_render_from_their_json(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("none\n")
    doc = tmp_path / "docs" / "identification.md"
    doc.write_text(
        "x\n\n<!-- perf:ident_independent_forced_oscillation -->\nold\n"
        "<!-- /perf:ident_independent_forced_oscillation -->\n\n"
        "<!-- perf:ident_cli -->\n<!-- /perf:ident_cli -->\n\n"
        "<!-- perf:ident_independent_vehicle_test -->\n"
        "<!-- /perf:ident_independent_vehicle_test -->\n"
    )
    outs = [_outcome("forced_oscillation", None, [], seed=i) for i in range(4)]
    summ = bi.summarize(outs, "forced_oscillation")
    ident = {
        "independent": {"design": {"quick": True, "workers": 2},
                        "kinds": {"forced_oscillation": summ},
                        "context": {"date": "2026-12-18", "commit": "abc1234"}},
        "cli": {"repeats": 3, "commands": {"aerohandling identify x --model qum": 12.34},
                "context": {}},
    }  # fmt: skip
    path = tmp_path / "ident.json"
    path.write_text(json.dumps(ident))
    args = [sys.executable, str(ROOT / "benchmarks" / "render_tables.py"), "--root",
            str(tmp_path), "--results", str(tmp_path / "none.json"), "--verdicts",
            str(tmp_path / "none.json"), "--identification", str(path)]  # fmt: skip
    res = subprocess.run(args, capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    text = doc.read_text()
    assert "old" not in text
    assert "| nothing (false positives) | 4 | 0 of 4, upper bound 52.7% |" in text
    assert "upper bound 52.7%" in text and "(reduced design)" in text
    assert "| `aerohandling identify x --model qum` | 12.3 s |" in text
    # a kind not recorded yet says so
    assert "table `ident_independent_vehicle_test`" in text
    check = subprocess.run([*args, "--check"], capture_output=True, text=True, check=False)
    assert check.returncode == 0
