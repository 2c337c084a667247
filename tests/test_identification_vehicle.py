"""Vehicle-test identification on logs it did not make (issue #13): the rate, joint
hypotheses, the held-out free-run acceptance, the fixed noise model, declared parameters,
the vocabulary for real vehicles and the stated priors.

The logs come from :func:`~aerohandling.identification.vehicle_synth.vehicle_log`: a smooth
steering input simulated at 1 kHz, then SAMPLED at 100 Hz with white sensor noise (not the
identifier's discretisation)."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.identification import identify
from aerohandling.identification.stats import nrmse
from aerohandling.identification.vehicle import VehicleSession
from aerohandling.identification.vehicle_synth import TRUE, vehicle_log, with_params

DECL = {"a_m": TRUE.a, "yaw_radius_of_gyration_m": TRUE.k2**0.5}


@pytest.fixture(autouse=True)
def _no_figures(monkeypatch):
    monkeypatch.setattr(VehicleSession, "figures", lambda self, result: [])


def _run(**kw):
    kw.setdefault("declared", DECL)
    seed = kw.pop("seed", 3)
    syn = vehicle_log(seed, **kw)
    return syn, identify(syn.bundle, "single_track")


def _steps(rep):
    return [(s["effect"], s["channel"], s["target"]) for s in rep["steps"]]


@pytest.mark.parametrize("seed", [1, 2])
def test_clean_log_fits_to_noise_level_and_adds_nothing(seed):
    """Item 1: with the true structure the residual is the sensor noise: the baseline NRMSE
    of each output is within 2 % of the noise-only NRMSE (the noise against the noise-free
    sampled signal), the 95 % intervals cover the true parameters, and no step is added."""
    syn, ident = _run(seed=seed)
    clean = vehicle_log(seed, declared=DECL, noise={"r": 0.0, "ay": 0.0}).bundle.runs["0"]
    rep = ident.report
    run = ident.session.data.runs[0]
    n = run.n_est
    for ch in ("r", "ay"):
        y = syn.bundle.runs["0"].signals[ch][:n]
        floor = nrmse([y], [clean.signals[ch][:n]])
        got = rep["baseline"]["nrmse"][ch]
        assert got == pytest.approx(floor, rel=0.02), (ch, got, floor)
    assert rep["steps"] == []
    ci = rep["final"]["ci95"]
    for key, true in (
        ("r.base/single_track.steering_ratio", 15.0),
        ("r.base/single_track.cf_per_mass", 60.0),
        ("r.base/single_track.cr_per_mass", 90.0),
    ):
        lo, hi = ci[key]
        assert lo <= true <= hi, (key, lo, hi)
    # declared geometry stays fixed: no free k^2 / (a b) nor a
    assert "r.base/single_track.k2_ratio" not in rep["final"]["parameters"]
    assert "r.base/single_track.a" not in rep["final"]["parameters"]


def test_undeclared_geometry_fitted_with_intervals():
    """Undeclared yaw inertia and CG: k^2 / (a b) and a are free base parameters within their
    stated priors. A car with k^2 = 0.8 a b (the old fixed default a b is 25 % high) fits
    with no added step (the fixed default bought a delay and a relaxation on the independent
    nulls) and the 95 % intervals cover the truth; the notes say the defaults were replaced."""
    k2 = 0.8 * TRUE.a * (TRUE.wheelbase - TRUE.a)
    syn = vehicle_log(1, params=with_params(k2=k2), declared={})
    rep = identify(syn.bundle, "single_track").report
    assert rep["steps"] == []
    val, ci = rep["final"]["parameters"], rep["final"]["ci95"]
    k = "r.base/single_track."
    lo, hi = ci[k + "k2_ratio"]
    assert lo <= 0.8 <= hi and hi - lo < 0.1, (lo, hi)
    assert val[k + "k2_m2"] == pytest.approx(k2, rel=0.05)
    lo, hi = ci[k + "a"]
    assert lo <= TRUE.a <= hi and hi - lo < 0.25, (lo, hi)
    assert any("k^2/(a b) fitted" in n for n in rep["notes"])


def test_gyro_bias_is_not_a_steering_offset():
    """Item 2: the joint fit tells a yaw-gyro bias (r only) from a steering offset (r and ay
    through the vehicle)."""
    _, ident = _run(sensor={"r_bias": 0.006})
    rep = ident.report
    assert _steps(rep)[0] == ("sensor_bias", "r", "r")
    assert rep["steps"][0]["parameters"]["bias"] == pytest.approx(0.006, abs=5e-4)
    _, ident = _run(sensor={"dsw_offset": 0.02})
    rep = ident.report
    assert _steps(rep)[0] == ("sensor_bias", "r", "delta_sw")
    assert rep["steps"][0]["parameters"]["bias_rad"] == pytest.approx(0.02, abs=2e-3)


def test_relaxation_is_not_a_delay():
    _, ident = _run(params=with_params(relaxation_length=1.2))
    rep = ident.report
    assert _steps(rep)[0] == ("tire_relaxation", "r", "")
    assert rep["steps"][0]["parameters"]["sigma_m"] == pytest.approx(1.2, rel=0.1)


def test_ay_lag_found_with_the_fixed_noise_model():
    """Item 4: a 122 ms first-order lag on ay, nothing else missing, is found (the noise
    model, fitted once to a model-free residual, cannot whiten it away)."""
    _, ident = _run(sensor={"ay_lag": 0.122})
    rep = ident.report
    assert _steps(rep)[0] == ("first_order_lag", "ay", "ay")
    assert rep["steps"][0]["parameters"]["tau_s"] == pytest.approx(0.122, abs=0.01)
    assert "model-free residual" in rep["baseline"]["noise"]["r+ay"]["type"]
    for s in rep["steps"]:  # no accepted step worsens the held-out error
        assert s["validation_nrmse_after"] <= s["validation_nrmse_before"]


def test_candidate_that_worsens_validation_is_rejected():
    """Items 1, 3: a yaw-rate bias present in the estimation part only lowers the BIC there
    by thousands, but it raises the held-out free-run error: rejected."""
    _, ident = _run(sensor={"r_bias_est_only": 0.004})
    rep = ident.report
    assert ("sensor_bias", "r", "r") not in _steps(rep)
    rej = [a for a in rep["candidates"] if a["effect"] == "sensor_bias" and a["target"] == "r"]
    assert rej and rej[0]["delta_bic"] < -1000
    assert "held-out free-run NRMSE worse" in rej[0]["reason"]
    assert rej[0]["validation_nrmse_after"] > rej[0]["validation_nrmse_before"]


def test_baseline_and_validation_errors_reported_per_output():
    _, ident = _run(sensor={"r_bias": 0.006})
    rep = ident.report
    val = rep["validation"]
    first, fin = val["stages"][0], val["final"]
    assert first["stage"] == "baseline" and set(fin["validation"]) == {"r", "ay", "r+ay"}
    assert set(fin["estimation"]) == {"r", "ay", "r+ay"}
    assert len(val["stages"]) == len(rep["steps"]) + 1
    # the baseline errors are the baseline model's on every output (not the final model's)
    assert first["estimation"] == rep["baseline"]["nrmse"]
    # the bias is on r only: r's held-out error falls, the baseline's stays reported
    assert fin["validation"]["r"] < 0.5 * first["validation"]["r"]
    s = rep["steps"][0]
    assert set(s["nrmse_before"]) >= {"r", "ay"}
    assert "held-out NRMSE: baseline" in ident.summary()


def test_declared_ratio_honoured():
    _, ident = _run(declared={**DECL, "steering_ratio": 15.0})
    rep = ident.report
    assert rep["final"]["parameters"]["r.base/single_track.steering_ratio"] == 15.0
    assert "r.base/single_track.steering_ratio" not in rep["final"]["ci95"]
    assert rep["contradictions"] == []


def test_declared_ratio_contradicted():
    """Item 5: data made with ratio 15, declared 19: the fit uses 19, the free diagnostic
    refit finds ~15 and the contradiction is reported (JSON and summary)."""
    _, ident = _run(declared={**DECL, "steering_ratio": 19.0})
    rep = ident.report
    assert rep["final"]["parameters"]["r.base/single_track.steering_ratio"] == 19.0
    c = {x["parameter"]: x for x in rep["contradictions"]}["steering_ratio"]
    assert c["declared"] == 19.0 and c["ci95"][0] < 15.0 < c["ci95"][1]
    assert "CONTRADICTION steering_ratio" in ident.summary()


def test_road_bank_found_in_degrees():
    _, ident = _run(bank=0.04)
    rep = ident.report
    assert _steps(rep)[0] == ("road_bank", "r", "")
    assert rep["steps"][0]["parameters"]["bank_deg"] == pytest.approx(np.degrees(0.04), rel=0.05)


def test_imu_misalignment_roll_rate_into_yaw():
    _, ident = _run(sensor={"e_p": 0.08})
    rep = ident.report
    assert ("imu_misalignment", "r", "p") in _steps(rep)
    s = next(s for s in rep["steps"] if s["effect"] == "imu_misalignment")
    assert s["parameters"]["e"] == pytest.approx(0.08, abs=0.015)


def test_prior_decides_and_is_reported():
    """Item 7: no hard caps, stated priors; narrowing one makes it decide, and it says so."""
    syn = vehicle_log(3, declared=DECL, params=with_params(relaxation_length=1.2))
    ident = identify(
        syn.bundle, "single_track", priors={"vehicle.tire_relaxation.sigma_m": (0.0, 0.5)}
    )
    rep = ident.report
    assert ("tire_relaxation", "r", "") not in _steps(rep)
    a = next(a for a in rep["candidates"] if a["effect"] == "tire_relaxation")
    assert "prior decided" in a["reason"] and "[0, 0.5]" in a["reason"]
    assert any("prior decided" in n for n in rep["notes"])
    assert rep["priors"]["tire_relaxation.sigma_m"]["range"] == [0.0, 0.5]
    with pytest.raises(ValueError, match="unknown prior"):
        identify(syn.bundle, "single_track", priors={"vehicle.nonsense.x": (0, 1)})


def test_identified_vehicle_yaml_written_loads_and_drives(tmp_path):
    """Items 6-7: run_identify writes identified_vehicle.yaml beside identification.json; it
    loads as a vehicle file with the identified ratio and stiffnesses and drives the env."""
    from aerohandling.identification import write_outputs
    from aerohandling.vehicle.params import load_vehicle
    from aerohandling.vehicle.single_track import SingleTrackParams

    syn = vehicle_log(3, declared={**DECL, "mass_kg": 1500.0})
    ident = identify(syn.bundle, "single_track")
    write_outputs(ident, tmp_path)
    path = tmp_path / "identified_vehicle.yaml"
    assert path.exists() and (tmp_path / "identification.json").exists()
    vp = load_vehicle(path)
    back = SingleTrackParams.from_vehicle(vp)
    fp = ident.report["final"]["parameters"]
    assert back.steering_ratio == pytest.approx(fp["r.base/single_track.steering_ratio"], rel=1e-6)
    assert back.cf == pytest.approx(fp["r.base/single_track.cf_per_mass"], rel=1e-6)
    assert back.cr == pytest.approx(fp["r.base/single_track.cr_per_mass"], rel=1e-6)
    assert vp.chassis.mass.value == 1500.0
    import gymnasium as gym

    import aerohandling.envs  # noqa: F401  (registers the envs)

    env = gym.make("aerohandling/LaneKeep-v0", vehicle=str(path), privileged_info=True)
    obs, _ = env.reset(seed=3)
    for k in range(100):
        obs, rew, term, _, _ = env.step(np.array([0.3 * np.sin(0.1 * k)], np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(rew) and not term
    env.close()


def test_steering_play_found():
    _, ident = _run(params=with_params(steering_play=0.03))
    rep = ident.report
    assert _steps(rep)[0] == ("steering_friction", "r", "")
    assert rep["steps"][0]["parameters"]["play_rad"] == pytest.approx(0.03, rel=0.1)


def test_speed_dependent_understeer_found():
    _, ident = _run(params=with_params(cf_speed_slope=0.02))
    rep = ident.report
    assert _steps(rep) == [("speed_dependent_understeer", "r", "")]
    assert rep["steps"][0]["parameters"]["cf_speed_slope"] == pytest.approx(0.02, abs=0.005)


def test_sideslip_fitted_and_reported_when_logged():
    """Item 7: a logged beta joins the joint fit; the report has its NRMSE (estimation and
    held-out) at the noise level of the clean log."""
    syn, ident = _run(outputs=("r", "ay", "beta"))
    rep = ident.report
    assert ident.session.problem.channel == "r+ay+beta" and rep["steps"] == []
    clean = vehicle_log(
        3, declared=DECL, outputs=("r", "ay", "beta"), noise={"r": 0.0, "ay": 0.0, "beta": 0.0}
    ).bundle.runs["0"]
    n = ident.session.data.runs[0].n_est
    y = syn.bundle.runs["0"].signals["beta"][:n]
    floor = nrmse([y], [clean.signals["beta"][:n]])
    assert rep["sideslip"]["nrmse_final"] == pytest.approx(floor, rel=0.03)
    assert "validation_nrmse_final" in rep["sideslip"]


def test_decimated_log_fits_to_noise_level():
    """Item 1, a 200 Hz log: decimated to 50 Hz (zero phase), the model simulated at 200 Hz
    and its outputs decimated the same way: nothing added, intervals cover the truth."""
    syn, ident = _run(fs=200.0, duration=40.0)
    rep = ident.report
    assert rep["baseline"]["static"]["identification_rate_hz"] == 50.0
    assert rep["steps"] == []
    for key, true in (
        ("r.base/single_track.steering_ratio", 15.0),
        ("r.base/single_track.cf_per_mass", 60.0),
    ):
        lo, hi = rep["final"]["ci95"][key]
        assert lo <= true <= hi, (key, lo, hi)


def test_tire_saturation_found_and_the_stand_in_removed():
    """Items 2, 6: a saturating car (mu 0.8, |ay| up to 8 m/s^2): the baseline residual
    grows with |ay| (rms per |ay| quartile rising); in round 1 a delay (standing in for the
    saturation the linear model lacks) and saturation both pass the rule; saturation is
    added with mu ~0.8 and nothing else stays in the final model."""
    _, ident = _run(
        params=with_params(mu_f=0.8, mu_r=0.8), steer_rms_deg=10.0, v_mean=18.0, v_amp=4.0
    )
    rep = ident.report
    assert _steps(rep) == [("tire_saturation", "r", "")]
    delay = [a for a in rep["candidates"] if a["effect"] == "time_delay" and a["round"] == 1]
    assert delay and delay[0]["accepted"] and delay[0]["outcome"] == "not added"
    # the saturation diagnostic: the baseline ay residual rms grows with |ay| (quartiles)
    bins = ident.result.base_diag["r+ay"].arrays["ay.ay_bins"]["residual_rms"]
    assert bins[-1] > 2 * bins[0] and bins == sorted(bins)
    assert rep["steps"][0]["parameters"]["mu"] == pytest.approx(0.8, rel=0.05)
    fp = rep["final"]["parameters"]
    assert fp["r.base/single_track.cf_per_mass"] == pytest.approx(60.0, rel=0.05)


def test_backward_check_removes_an_effect_the_final_model_does_not_need():
    """Item 2: the final hypothesis is checked as a whole: an effect that no longer lowers
    the BIC by 10 in the final model (here a yaw-rate bias on a clean log) is refitted out
    and reported in removed_by_backward_check."""
    from aerohandling.identification.core import LoopResult, Step, fit_channel

    syn = vehicle_log(3, declared=DECL)
    session = VehicleSession(syn.bundle, "single_track")
    pr = session.problem
    base = fit_channel(pr, pr.base_terms())
    bias = pr.make_terms("sensor_bias")[0]
    assert (bias.effect, bias.channel) == ("sensor_bias", "r")
    fin = fit_channel(pr, base.terms + (bias,), noise=base.noise)
    dg = pr.diagnose(base)
    step = Step(bias, base, fin, dg, fin.bic - base.bic, {}, {})
    res = LoopResult(
        {pr.channel: base},
        {pr.channel: dg},
        {pr.channel: fin},
        {pr.channel: pr.diagnose(fin)},
        [step],
        [],
    )
    out = session._prune(res, None)
    assert out.steps == [] and len(out.final[pr.channel].terms) == 1
    assert [r["effect"] for r in session.removed] == ["sensor_bias"]


def test_near_tie_reported_in_the_summary():
    from aerohandling.identification.report import summary_text

    doc = {
        "data": "x.csv",
        "kind": "vehicle_test",
        "base_model": "single_track",
        "baseline": {"nrmse": {"r": 0.5}},
        "steps": [
            {
                "effect": "time_delay",
                "channel": "r",
                "target": "delta_sw",
                "parameters": {"tau_s": 0.1},
                "ci95": {},
                "delta_bic": -50.0,
                "nrmse_before": {"r": 0.5},
                "nrmse_after": {"r": 0.4},
                "alternatives": [{"effect": "tire_relaxation", "target": "", "delta_bic": -45.0}],
            }
        ],
        "final": {
            "nrmse": {"r": 0.4},
            "model": "m",
            "residual_white": True,
            "unexplained": [],
            "not_identifiable": [],
        },
    }
    txt = summary_text(doc)
    assert "near tie: time_delay/delta_sw vs tire_relaxation/-" in txt


def test_coloured_yaw_disturbance_named_not_absorbed():
    """Item 6: a narrow band of yaw-moment gusts (1.5 Hz) is named coloured_disturbance (a
    noise-model factor estimated on the model-free residual), not absorbed by the noise
    model nor mistaken for a vehicle effect."""
    _, ident = _run(sensor={"yaw_gust": (1.5, 0.004)})
    rep = ident.report
    bands = [s for s in rep["steps"] if s["effect"] == "coloured_disturbance"]
    assert bands and {s["channel"] for s in bands} <= {"r", "ay"}
    assert all(s["parameters"]["fn_hz"] == pytest.approx(1.5, abs=0.1) for s in bands)
    assert {e for e, _, _ in _steps(rep)} == {"coloured_disturbance"}


def test_two_runs_bank_per_run():
    """Several runs: one problem with (run, output) segments, a hold-out tail per run, and
    a bank angle per run (0 in run a, 2.3 deg in run b)."""
    from dataclasses import replace as dc_replace

    from aerohandling.measurements.bundle import Run

    a = vehicle_log(4, declared=DECL, duration=40.0).bundle
    b = vehicle_log(5, declared=DECL, duration=40.0, bank=0.04).bundle
    runs = {
        "a": Run("a", a.runs["0"].t, a.runs["0"].signals),
        "b": Run("b", b.runs["0"].t, b.runs["0"].signals),
    }
    bundle = dc_replace(a, runs=runs)
    ident = identify(bundle, "single_track")
    rep = ident.report
    assert len(ident.session.problem.segs) == 4
    s = next(s for s in rep["steps"] if s["effect"] == "road_bank")
    assert s["parameters"]["bank_rad_b"] == pytest.approx(0.04, abs=0.004)
    assert abs(s["parameters"]["bank_rad_a"]) < 0.004


def test_vehicle_priors_in_the_table_before_the_vehicle_module_loads():
    """The shared prior table that identify() resolves must hold the vehicle keys in a fresh
    process, before the (lazily imported) vehicle module: api imports vehicle_priors."""
    import subprocess
    import sys

    code = (
        "import sys; import aerohandling.identification.api; "
        "from aerohandling.identification import priors as p; "
        "ok = 'vehicle.understeer_gradient' in p.active(); "
        "lazy = 'aerohandling.identification.vehicle' not in sys.modules; "
        "sys.exit(0 if ok and lazy else 1)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
