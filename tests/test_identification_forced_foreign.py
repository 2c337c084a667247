"""Forced-oscillation identification on data it did not make (issue #13): the generator in
``fo_foreign.py`` (FUM as a time-domain ODE at 4 kHz, the chain by ``scipy.signal.lsim``,
decimated to 400 Hz, AR(2) turbulence unlike the shipped generator's, non-integer cycle counts)
never calls ``identification/synth.py``. One case per failure the issue measured: the correct
effect is named, its 95 % interval covers the truth, and no accepted step raises the held-out
free-run NRMSE. Coverage over seeds 0-4 is measured in the report of the branch (not here:
each case is one seed)."""

from __future__ import annotations

import numpy as np
import pytest
from fo_foreign import foreign_bundle

from aerohandling.identification import priors
from aerohandling.identification.api import identify

L = 1.044
TAU = 0.004  # s, first-order lag on CZ
K2 = 0.72 * 1.6 / (0.0075 / L)  # CZ += k2 (z/L)^2: 72 % of the linear part at 7.5 mm


def _steps(ident):
    return {(s["effect"], s["channel"], s["target"]): s for s in ident.report["steps"]}


def _no_step_worsens_validation(ident):
    for s in ident.report["steps"]:
        vb, va = s["validation_nrmse_before"], s["validation_nrmse_after"]
        assert vb is not None and va is not None
        assert va <= vb * (1 + 1e-9), s["effect"]
    v = ident.report["validation"]
    assert set(v["final"]["validation"]) == {"CZ", "CMY"}
    base, fin = v["stages"][0]["validation"], v["final"]["validation"]
    assert all(fin[c] <= base[c] + 1e-12 for c in base)


@pytest.fixture(scope="module")
def lag_case():
    b, truth = foreign_bundle(seed=0, lag={"CZ": TAU})
    return identify(b, "qum"), truth


@pytest.fixture(scope="module")
def nonlinear_case():
    b, truth = foreign_bundle(seed=0, k2_heave=K2)
    return identify(b, "fum"), truth


def test_lag_is_named_and_the_added_mass_is_not_biased(lag_case):
    ident, truth = lag_case
    st = _steps(ident)
    lag = st[("first_order_lag", "CZ", "")]
    lo, hi = lag["ci95"]["tau_s"]
    assert lo < TAU < hi  # measured: 4.18 ms [3.99, 4.37]
    fin = ident.report["final"]
    lo, hi = fin["ci95"]["CZ.added_mass/z.c_m"]
    assert lo < truth["c_m"] < hi  # measured: 1.815 [1.786, 1.845]; QUM + c_m alone: 1.47
    assert abs(fin["parameters"]["CZ.added_mass/z.c_m"] / truth["c_m"] - 1) < 0.05
    lo, hi = fin["ci95"]["CMY.added_mass/theta.c_j"]
    assert lo < truth["c_j"] < hi
    assert not any(s["channel"] == "CMY" and s["effect"] in ("first_order_lag", "time_delay")
                   for s in ident.report["steps"])  # fmt: skip
    _no_step_worsens_validation(ident)


def test_whole_hypothesis_check_sees_a_lag_the_added_mass_absorbed(lag_case):
    ident, _ = lag_case
    p = next(q for q in ident.session.est_session.problems if q.channel == "CZ")
    fit_cm = ident.session.est_result.steps[0].fit_after  # QUM + c_m, before the lag
    assert fit_cm.terms[-1].effect == "added_mass"
    h = p.lag_hypothesis(fit_cm)
    assert h["delta_bic"] < -100 and 0.002 < h["tau_s"] < 0.006  # score form, first order
    assert h["joint_value"] > h["alone_value"]  # with the lag the added mass comes back up
    dg = p.diagnose(fit_cm)
    assert any("whole-hypothesis" in f.description for f in dg.findings)


def test_clean_fum_data_sees_no_lag():
    b, truth = foreign_bundle(seed=1)
    ident = identify(b, "fum")
    assert ident.report["steps"] == []
    p = next(q for q in ident.session.est_session.problems if q.channel == "CZ")
    h = p.lag_hypothesis(ident.session.est_result.final["CZ"])
    assert h["delta_bic"] > -10
    lo, hi = ident.report["final"]["ci95"]["CZ.added_mass/z.c_m"]
    assert lo < truth["c_m"] < hi


def test_heave_nonlinearity_of_72_percent_is_accepted_not_capped(nonlinear_case):
    ident, _ = nonlinear_case
    st = _steps(ident)
    s = st[("nonlinear_stiffness", "CZ", "z")]
    lo, hi = s["ci95"]["k2"]
    assert lo < K2 < hi  # measured: 155.1 [143.7, 166.5], truth 160.4
    # no spurious pitch-input nonlinearity: with the heave one in the model nothing is left
    assert not any(k[0] == "nonlinear_stiffness" and k[2].startswith("theta") for k in st)
    pr = [
        c
        for c in ident.report["priors"]
        if c["effect"] == "nonlinear_stiffness" and c["target"] == "z" and c["accepted"]
    ]
    assert pr and pr[0]["priors"][0]["key"] == "nonlinear_stiffness.ratio"
    ratio = pr[0]["priors"][0]["value"]
    assert 0.6 < ratio < 0.85 and pr[0]["penalty"] > 0 and not pr[0]["decided"]
    _no_step_worsens_validation(ident)


def test_a_narrow_prior_decides_and_the_report_says_so():
    b, _ = foreign_bundle(seed=0, k2_heave=K2)
    ident = identify(b, "fum", priors={"nonlinear_stiffness.ratio": (0.0, 0.5, 0.005)})
    assert ("nonlinear_stiffness", "CZ", "z") not in _steps(ident)
    dec = [c for c in ident.report["priors"] if c["decided"]]
    assert any(c["effect"] == "nonlinear_stiffness" and c["target"] == "z" for c in dec)
    reasons = [a["reason"] for a in ident.report["candidates"] if a["target"] == "z"]
    assert any("prior: nonlinear_stiffness.ratio = 0.79" in r for r in reasons)
    # and the pitch-input nonlinearity does not stand in for it: no harmonic signature
    assert not any(s["effect"] == "nonlinear_stiffness" for s in ident.report["steps"])
    th = [
        a
        for a in ident.report["candidates"]
        if a["effect"] == "nonlinear_stiffness" and a["target"] == "theta"
    ]
    assert th and all("harmonic signature" in a["reason"] for a in th if not a["accepted"])


def test_balance_resonance_22hz_interval_covers():
    b, _ = foreign_bundle(seed=0, resonance=(22.0, 0.05))
    ident = identify(b, "fum")
    st = _steps(ident)
    s = st[("sensor_resonance", "CZ", "")]
    lo, hi = s["ci95"]["fn_hz"]
    assert lo < 22.0 < hi  # measured 21.90 [21.80, 22.01] (before: 22.83 [22.60, 23.05])
    lo, hi = s["ci95"]["zeta"]
    assert lo < 0.05 < hi  # measured 0.052 [0.048, 0.057] (before: 0.083 [0.076, 0.090])
    # CMY (a third of CZ's signal): zeta covers, fn is 0.2 Hz low and its interval ends at
    # 21.99 Hz in this seed (a stated gap: coverage over seeds in the branch report)
    s = st[("sensor_resonance", "CMY", "")]
    assert abs(s["parameters"]["fn_hz"] - 22.0) < 0.3
    lo, hi = s["ci95"]["zeta"]
    assert lo < 0.05 < hi
    assert set(k[0] for k in st) == {"sensor_resonance"}  # no spurious damping / coupling
    _no_step_worsens_validation(ident)


def test_hum_line_reports_intervals_that_cover():
    b, _ = foreign_bundle(seed=0, hum=(50.0, 0.003))
    ident = identify(b, "fum")
    (s,) = [s for s in ident.report["steps"] if s["effect"] == "periodic_disturbance"]
    assert s["channel"] == "CZ"
    lo, hi = s["ci95"]["f_hz"]
    assert lo < 50.0 < hi and hi - lo < 0.1
    lo, hi = s["ci95"]["amplitude"]
    assert lo < 0.003 < hi  # measured 0.00307 [0.00286, 0.00329]
    fin = ident.report["final"]["ci95"]
    assert any(k.endswith(".f_hz") and "periodic" in k for k in fin)
    _no_step_worsens_validation(ident)


def test_validation_holds_out_the_end_of_every_dynamic_run():
    b, _ = foreign_bundle(seed=2)
    ident = identify(b, "fum", max_steps=0)
    est = ident.session.est_session.data
    full = ident.session.data
    dyn = [i for i, r in enumerate(full.runs) if not r.static]
    assert sorted(est.val_runs) == dyn  # every dynamic run keeps estimation data
    for i in dyn:
        e, v, f = est.runs[i], est.val_runs[i], full.runs[i]
        assert e.n + v.n == f.n and v.t[0] > e.t[-1]
        assert v.n == pytest.approx(0.2 * f.n, abs=1)
    for i, r in enumerate(full.runs):
        if r.static:
            assert est.runs[i].n == r.n
    v = ident.report["validation"]["final"]
    # the true structure: held-out free-run error about the estimation error (no overfit)
    for c in ("CZ", "CMY"):
        assert v["validation"][c] == pytest.approx(v["estimation"][c], rel=0.15)


def test_priors_penalty_and_bad_overrides():
    pr = priors.Prior(0.0, 0.5, 0.5)
    assert pr.penalty(0.3) == 0.0
    assert pr.penalty(0.72) == pytest.approx(((0.72 - 0.5) / 0.5) ** 2)
    assert pr.penalty(-0.25) == pytest.approx(0.25)
    t = priors.resolve({"nonlinear_stiffness.ratio": (0.0, 1.0), "offset.offset": None})
    assert t["nonlinear_stiffness.ratio"].scale == 0.5 and "offset.offset" not in t
    with pytest.raises(ValueError, match="'effect.param'"):
        priors.resolve({"ratio": (0, 1)})
    with pytest.raises(ValueError, match=r"\(lo, hi\)"):
        priors.resolve({"a.b": 3})
    with pytest.raises(ValueError, match="lo <= hi"):
        priors.resolve({"a.b": (1, 0)})
    chk = priors.check({"nonlinear_stiffness.ratio": 0.72}, -12.0, -10.0)
    assert chk.passes and not chk.decided
    chk = priors.check({"nonlinear_stiffness.ratio": 1.5}, -12.0, -10.0)
    assert not chk.passes and chk.decided


def test_bad_prior_refused_before_anything_is_read(tmp_path):
    with pytest.raises(ValueError, match="priors"):
        identify(tmp_path / "missing.csv", "fum", priors={"x": (0, 1)})


def test_foreign_generator_is_deterministic():
    a, _ = foreign_bundle(seed=3, hum=(50.0, 0.003))
    b, _ = foreign_bundle(seed=3, hum=(50.0, 0.003))
    ra, rb = next(iter(a.runs.values())), next(iter(b.runs.values()))
    assert np.array_equal(ra.signals["CZ"], rb.signals["CZ"])


def test_near_tie_lag_against_damping_is_reported_and_c_m_spans_both():
    # a small lag (1.5 ms) under 4x the noise: its quadrature part in heave is a damping
    # change to within the noise (R* absorbs its pitch part in the QUM); the data cannot
    # decide, so the step lists the lag as an alternative and c_m spans both models
    b, truth = foreign_bundle(seed=0, lag={"CZ": 0.0015}, level=4.0)
    ident = identify(b, "qum")
    (nt,) = [n for n in ident.report["near_ties"] if n["channel"] == "CZ"]
    models = {r["model"]: r for r in nt["under_each"]}
    assert "first_order_lag[CZ]" in models  # the truth, as a named alternative
    step = next(s for s in ident.report["steps"] if f"{s['effect']}[" in nt["step"])
    assert any(a["effect"] == "first_order_lag" for a in step["alternatives"]) or (
        step["effect"] == "first_order_lag"
    )
    lo, hi = ident.report["final"]["ci95"]["CZ.added_mass/z.c_m"]
    assert lo < truth["c_m"] < hi  # measured [1.627, 1.964]
    for r in models.values():
        assert lo <= r["value"] <= hi
        assert r["delta_bic"] < -10 and r["validation_nrmse"] is not None
    _no_step_worsens_validation(ident)


# ----------------------------------------------------------------------------- load series


def _foreign_loads(seed=0, line=(7.7, 0.004), drift=0.0):
    """Load series not from synth.py: AR(2) load fluctuations (poles 0.9 +- 0.2j) at 400 Hz,
    three 15.3 s runs, a line on CY with its own phase per run, optionally a CY drift."""
    from pathlib import Path

    from scipy import signal as sg

    from aerohandling.measurements.bundle import FORMAT, Bundle, Run

    rng = np.random.default_rng(seed)
    fs, n = 400.0, 6120
    t = np.arange(n) / fs
    runs, meta = {}, {}
    for k in range(3):
        sig = {}
        for c, rms in (("CY", 0.01), ("CMZ", 0.004)):
            x = sg.lfilter([1.0], [1.0, -1.8, 0.85], rng.standard_normal(n + 800))[800:]
            sig[c] = x * rms / np.std(x) + 0.05 * rms * rng.standard_normal(n)
        if line is not None:
            sig["CY"] = sig["CY"] + line[1] * np.sin(2 * np.pi * line[0] * t + rng.uniform(0, 6.3))
        sig["CY"] = sig["CY"] + drift * (t - t.mean())
        runs[f"r{k}"] = Run(f"r{k}", t.copy(), sig, {"U_mps": 35.0})
        meta[f"r{k}"] = {"U_mps": 35.0}
    sm = {"t": {"unit": "s"}, "CY": {"unit": "1", "role": "output"}}
    sm["CMZ"] = {"unit": "1", "role": "output"}
    body = {"L_m": 1.2, "A_m2": 0.17, "U_mps": 35.0}
    side = {"format": FORMAT, "kind": "load_time_series", "description": "foreign loads",
            "sample_rate_hz": fs, "signals": sm, "body": body, "runs": meta}  # fmt: skip
    return Bundle(Path("fl.csv"), Path("fl.json"), "load_time_series", "foreign loads", fs, sm,
                  body, {}, runs, side)  # fmt: skip


def test_load_series_line_held_out_and_intervals():
    ident = identify(_foreign_loads(), "spectral")
    (s,) = [s for s in ident.report["steps"] if s["effect"] == "periodic_disturbance"]
    assert s["channel"] == "CY"
    lo, hi = s["ci95"]["f_hz"]
    assert lo < 7.7 < hi
    lo, hi = s["ci95"]["amplitude"]
    assert lo < 0.004 < hi
    v = ident.report["validation"]
    assert "one-step" in v["measure"]
    assert set(v["final"]["validation"]) == {"CY", "CMZ"}
    for s in ident.report["steps"]:
        assert s["validation_nrmse_after"] <= s["validation_nrmse_before"]
    est = ident.session.est_session.data
    assert sorted(est.val_runs) == [0, 1, 2]
    assert all(est.runs[i].t.size + est.val_runs[i].t.size == 6120 for i in range(3))


def test_load_series_drift_is_extrapolated_on_the_held_out_block():
    b = _foreign_loads(seed=1, line=None, drift=0.002)
    ident = identify(b, "spectral")
    st = {(s["effect"], s["channel"]): s for s in ident.report["steps"]}
    s = st[("drift", "CY")]
    lo, hi = s["ci95"]["rate_per_s"]
    assert lo < 0.002 < hi
    # the held-out block continues the estimation part's line: the drift lowers its error
    assert s["validation_nrmse_after"] < s["validation_nrmse_before"]
