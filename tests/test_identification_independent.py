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
import zlib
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
    assert 0.035 <= abs(tilt) <= 0.1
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


def test_time_delay_truth_is_in_the_identifiers_convention():
    """The CAN angle is late by s; the identifier's tau_s delays the model input (dsw(t -
    tau)), so the truth is tau_s = -s: shifting the logged angle by the truth recovers the
    true angle, shifting it by -truth doubles the skew."""
    c = ind.vehicle_case("time_delay", 5, duration=10.0)
    tau = c.truth["tau_s"]
    assert -0.15 <= tau <= -0.05
    run = c.bundle.runs["0"]
    true = c.clean["delta_sw_true"]
    good = np.interp(run.t - tau, run.t, run.signals["delta_sw"])
    bad = np.interp(run.t + tau, run.t, run.signals["delta_sw"])
    sl = slice(30, -30)  # away from the ends
    e_good = np.std((good - true)[sl])
    e_bad = np.std((bad - true)[sl])
    assert e_good < 0.003 and e_bad > 3 * e_good


def test_nulls_are_null_for_the_base_model():
    """No relaxation (0.025 m), a steering system without compliance (road-wheel angle within
    0.3 % of wheel angle / ratio) and, where declared, the plant's ratio, in every null;
    the relaxation cases draw 0.6-1.5 m."""
    for seed in (0, 1, 2):
        c = ind.vehicle_case(None, seed, duration=10.0)
        assert c.base["sigma_m"] == ind.SIGMA_NULL
        d, dsw = c.clean["delta"], c.clean["delta_sw_true"] / c.base["steering_ratio"]
        k = float(np.dot(d, dsw) / np.dot(dsw, dsw))
        assert abs(k - 1.0) < 0.003, k
        if "steering_ratio" in c.bundle.vehicle:
            assert c.bundle.vehicle["steering_ratio"] == c.base["steering_ratio"]
    rl = ind.vehicle_case("tire_relaxation", 0, duration=5.0)
    assert 0.6 <= rl.truth["sigma_m"] <= 1.5 and rl.base["sigma_m"] == rl.truth["sigma_m"]


def test_null_relaxation_length_is_below_detectability(monkeypatch):
    """A null drive with 0.025 m and with 0.05 m of relaxation (a lag linear in sigma: about
    the change from 0 to 0.025 m): the true yaw rates differ by under 5 % of the yaw-rate
    noise (3 mrad/s white; measured 2-3 %)."""
    out = []
    for sigma in (ind.SIGMA_NULL, 2 * ind.SIGMA_NULL):
        monkeypatch.setattr(ind, "SIGMA_NULL", sigma)
        out.append(ind.vehicle_case(None, 0, duration=20.0).clean["r_true"])
    diff = np.std(out[0] - out[1])
    assert np.std(out[0]) > 0.02  # a real drive
    assert diff < 0.05 * ind.NOISE_VT["r"], diff


def test_signs_are_drawn_and_truths_follow_them(monkeypatch):
    """bias, tilt, bank, speed slope and coupling: both signs over seeds, the truth with the
    sign; the speed slope is the single track's cf_speed_slope (c_f (1 + s (v - 20))), the
    plant helper gets the loss rate -s."""
    seen = {}
    real = ind.simulate_plant

    def spy(params, v, dsw, x0=None, mz=None, fy=None, cf_slope_per_mps=0.0, log_every=5,
            **kw):  # fmt: skip
        seen["slope"] = cf_slope_per_mps
        return real(params, v[:501], dsw[:501], x0, mz[:501], fy[:501], cf_slope_per_mps,
                    log_every, **kw)  # fmt: skip

    monkeypatch.setattr(ind, "simulate_plant", spy)
    for eff in ind.SIGNED_VT:
        lo, hi, name, _ = ind.VT_EFFECTS[eff]
        signs = set()
        for seed in range(8):
            c = ind.vehicle_case(eff, seed, duration=1.0)
            tv = c.truth[name]
            assert lo <= abs(tv) <= hi
            signs.add(np.sign(tv))
            if eff == "speed_dependent_understeer":
                assert name == "cf_speed_slope" and seen["slope"] == -tv
        assert signs == {-1.0, 1.0}, eff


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


def test_errored_trials_are_not_scored_and_are_reported():
    """A crashed null is not a clean null: it leaves n, counts in errors, and the table says
    so (the reviewer's 300 crashed nulls scored 0 of 300)."""
    FO = "forced_oscillation"
    outs = [bi.Outcome(bi.Trial(FO, None, i), [], {}, False, 0.1, 0.1, {}, "RuntimeError: boom")
            for i in range(300)]  # fmt: skip
    outs += [_outcome(FO, None, [], seed=400)]
    outs += [bi.Outcome(bi.Trial(FO, "drift", 500), [], {"rate_per_s": 1.0}, False, 0.1, 0.1,
                        {}, "ValueError: x")]  # fmt: skip
    outs += [_outcome(FO, "drift", [], {"rate_per_s": 1.0}, 501)]
    s = bi.summarize(outs, FO)
    nl = s["nulls"]
    assert nl["n"] == 1 and nl["errors"] == 300 and nl["false_positives"] == 0
    assert nl["upper95"] == pytest.approx(0.95)
    d = s["effects"]["drift"]
    assert d["n"] == 1 and d["errors"] == 1 and d["attributed"]["n"] == 1
    assert s["trials"] == 303 and s["scored"] == 2 and s["errored"] == 301
    text = bi.format_kind(s)
    assert "| drift | 1 | 1 |" in text and "| nothing (false positives) | 1 | 300 |" in text
    # only crashed nulls: the null row still shows, with no bound
    s2 = bi.summarize(outs[:300], FO)
    assert s2["nulls"]["n"] == 0 and "| nothing (false positives) | 0 | 300 |" in bi.format_kind(s2)


def test_coverage_uses_the_step_that_reports_each_parameter():
    """Added mass: c_j on CMY is the first naming step, c_m on CZ the second; each truth is
    scored against the step that reports it."""
    st = [
        ("added_mass", "CMY", "theta", {"c_j": 0.6}, {"c_j": [0.5, 0.7]}, None, None),
        ("added_mass", "CZ", "z", {"c_m": 1.7}, {"c_m": [1.6, 1.8]}, None, None),
    ]
    o = _outcome("forced_oscillation", "added_mass", st, {"c_m": 1.7, "c_j": 0.6}, 1)
    cov = bi.summarize([o], "forced_oscillation")["effects"]["added_mass"]["coverage"]
    assert cov["c_j"]["k"] == 1 and cov["c_j"]["n"] == 1
    assert cov["c_m"]["k"] == 1 and cov["c_m"]["n"] == 1


def test_trial_seeds_do_not_depend_on_the_vocabulary(monkeypatch):
    """Seeds come from the names (CRC-32), so an effect added to (or removed from) a kind's
    vocabulary leaves every other effect's trials as they were; no collisions today."""
    before = bi.trials(per_effect=3, nulls=2)
    vt = dict(ind.EFFECTS_BY_KIND["vehicle_test"])
    vt["aaa_new_effect"] = (0.0, 1.0, "x", "r")
    monkeypatch.setitem(bi.EFFECTS_BY_KIND, "vehicle_test", vt)
    after = bi.trials(per_effect=3, nulls=2)
    assert set(before) <= set(after)
    assert len(after) == len(before) + 3
    assert bi.effect_seed0("vehicle_test", "sensor_bias") == 1_000_000 + 10_000 * (
        1 + zlib.crc32(b"vehicle_test/sensor_bias") % 99_991
    )
    for kind, effs in ind.EFFECTS_BY_KIND.items():
        s0 = sorted(bi.effect_seed0(kind, e) for e in effs)
        assert all(b - a >= 10_000 for a, b in zip(s0, s0[1:], strict=False)), kind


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
    """Vehicle tests and load series through the harness (~1 min). Asserted: a yaw-rate bias
    named within 10 % of its size, both vehicle nulls (body roll stiffened: null for the
    single track) clean, a load line named, the load nulls clean. Interval coverage is a rate
    over many trials (the benchmark measures it); this bias's interval misses the truth by
    1 % of it (0.00731-0.00772 against 0.00724: the generator's slow AR(1) sensor noise is
    under-counted by a noise model fitted after a per-run constant), reported, not asserted."""
    tl = bi.trials(["vehicle_test", "load_time_series"], per_effect=1, nulls=2,
                   effects={"vehicle_test": ["sensor_bias"],
                            "load_time_series": ["periodic_disturbance"]})  # fmt: skip
    out = bi.run(tl, workers=2)
    vt, lt = bi.summarize(out, "vehicle_test"), bi.summarize(out, "load_time_series")
    print(bi.format_kind(vt), bi.format_kind(lt), sep="\n\n")
    assert vt["effects"]["sensor_bias"]["named"]["k"] == 1
    step = next(o for o in out if o.trial.effect == "sensor_bias").reporting_step("bias")
    truth = next(o for o in out if o.trial.effect == "sensor_bias").truth["bias"]
    assert step["parameters"]["bias"] == pytest.approx(truth, rel=0.1)
    assert vt["nulls"]["false_positives"] == 0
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
    assert "| nothing (false positives) | 4 | 0 | 0 of 4, upper bound 52.7% |" in text
    assert "worse on the held-out free run n/a (0 held out)" in text  # no step held out
    assert "upper bound 52.7%" in text and "(reduced design)" in text
    assert "| `aerohandling identify x --model qum` | 12.3 s |" in text
    # a kind not recorded yet says so
    assert "table `ident_independent_vehicle_test`" in text
    check = subprocess.run([*args, "--check"], capture_output=True, text=True, check=False)
    assert check.returncode == 0


def test_renderer_bug_is_not_hidden_as_not_measured(monkeypatch):
    """Only a missing section reads "Not measured yet"; a renderer's own KeyError raises."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("rt", ROOT / "benchmarks" / "render_tables.py")
    rt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rt)
    sec = {"kinds": {}}
    out = rt.render_marker("ident_independent_vehicle_test", {}, None, True, {"independent": sec})
    assert "Not measured yet" in out
    broken = {"kinds": {"vehicle_test": {"nulls": {}}}}  # a summary without its keys
    with pytest.raises(KeyError):
        rt.render_marker("ident_independent_vehicle_test", {}, None, True,
                         {"independent": broken})  # fmt: skip


def _bench_module(monkeypatch, tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "bench_ident_cli", ROOT / "benchmarks" / "bench_identification.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "IDENTIFICATION", tmp_path / "ident.json")
    return mod


def _args(tmp_path, **kw):
    import argparse

    d = {"kinds": "fo", "per_effect": "0", "nulls": "0", "quick": False, "workers": 1,
         "trials_out": str(tmp_path / "trials.json"), "no_record": False}  # fmt: skip
    d.update(kw)
    return argparse.Namespace(**d)


def test_cli_with_no_trials_records_and_prints(monkeypatch, tmp_path, capsys):
    """0 nulls, 0 effect trials: no crash on the None figures; record and trial file
    written; the design says effect_trials (a total), per_effect_design (per effect)."""
    mod = _bench_module(monkeypatch, tmp_path)
    mod.independent(_args(tmp_path))
    rec = json.loads((tmp_path / "ident.json").read_text())["independent"]
    assert rec["design"]["effect_trials"] == {"forced_oscillation": 0}
    assert rec["design"]["per_effect_design"] == {"forced_oscillation": 0}
    assert "per_effect" not in rec["design"]
    assert json.loads((tmp_path / "trials.json").read_text()) == []
    out = capsys.readouterr().out
    assert "upper bound -" in out and "worse on validation n/a (0 held out)" in out


def test_cli_exits_loud_when_a_trial_errored(monkeypatch, tmp_path):
    mod = _bench_module(monkeypatch, tmp_path)
    boom = bi.Outcome(bi.Trial("forced_oscillation", None, 5), [], {}, False, 0.1, 0.1, {},
                      "RuntimeError: boom")  # fmt: skip
    monkeypatch.setattr(bi, "run", lambda tl, workers=None: [boom])
    with pytest.raises(SystemExit, match="ERROR: 1 of 1 independent trials raised"):
        mod.independent(_args(tmp_path, nulls="1"))
    # written before the exit
    assert json.loads((tmp_path / "trials.json").read_text())[0]["error"] == "RuntimeError: boom"
    rec = json.loads((tmp_path / "ident.json").read_text())["independent"]
    assert rec["kinds"]["forced_oscillation"]["nulls"] == {
        **rec["kinds"]["forced_oscillation"]["nulls"],
        "n": 0,
        "errors": 1,
    }


@pytest.mark.parametrize("text", ["-1", "fo=-3", "fo=x", "wind=3"])
def test_negative_or_bad_counts_are_refused(monkeypatch, tmp_path, text):
    mod = _bench_module(monkeypatch, tmp_path)
    with pytest.raises(ValueError, match="--nulls: .*allowed"):
        mod._parse_counts(text, "--nulls")
    assert mod._parse_counts("vt=2,fo=0", "--nulls") == {"vehicle_test": 2,
                                                         "forced_oscillation": 0}  # fmt: skip


def test_a_band_whose_filter_order_moves_is_fitted_not_crashed():
    """A noise-model term (the wake band of a load series) whose parameter changes the
    whitening filter's order between trial points: the fit compares equal-length whitened
    residuals (it raised a shape error in 3 of 8 benchmark cases) and names the band."""
    from aerohandling.identification import identify

    c = ind.case("load_time_series", "coloured_disturbance", 629190000)
    steps = identify(c.bundle, c.model).report["steps"]
    assert [s["effect"] for s in steps] == ["coloured_disturbance"]
    assert steps[0]["parameters"]["st"] == pytest.approx(c.truth["st"], rel=0.05)
