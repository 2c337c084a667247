"""The project's single-track model (vehicle/single_track.py) against closed forms, the exact
ZOH discretisation and the env plant."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.linear import zoh
from aerohandling.vehicle.single_track import (
    SPEED_REF,
    SingleTrackParams,
    linear_state_space,
    simulate,
    steady_state,
)

G = 9.80665


@pytest.fixture(scope="module")
def vp():
    return load_vehicle()


@pytest.fixture(scope="module")
def lin(vp):
    """Hatchback, linear tyres, no relaxation."""
    return SingleTrackParams.from_vehicle(vp, saturation=False, relaxation=False)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_from_vehicle_is_the_per_unit_mass_hatchback(vp, lin):
    assert lin.cf == pytest.approx(85000 / 1400, rel=1e-15)
    assert lin.cr == pytest.approx(125000 / 1400, rel=1e-15)
    assert lin.k2 == pytest.approx(2500 / 1400, rel=1e-15)
    assert (lin.wheelbase, lin.a, lin.b) == pytest.approx((2.62, 1.05, 1.57), rel=1e-15)
    assert lin.steering_ratio == 15.0 and math.isinf(lin.mu_f) and lin.relaxation_length == 0
    full = SingleTrackParams.from_vehicle(vp)
    assert (full.mu_f, full.mu_r, full.relaxation_length) == (1.0, 1.0, 0.45)
    assert (full.mf_c, full.mf_e) == (1.3, -0.5)


def test_understeer_gradient_formula(lin):
    # K_us = m / L (b / C_f - a / C_r) in rad/(m/s^2), here per unit mass
    k = 1400 / 2.62 * (1.57 / 85e3 - 1.05 / 125e3)
    assert lin.understeer_gradient() == pytest.approx(k, rel=1e-12)
    assert math.degrees(lin.understeer_gradient()) * G == pytest.approx(3.024, abs=2e-3)
    sp = replace(lin, cf_speed_slope=-0.01)
    v = 30.0
    cf_v = lin.cf * (1 - 0.01 * (v - SPEED_REF))
    assert sp.understeer_gradient(v) == pytest.approx((1.57 / cf_v - 1.05 / lin.cr) / 2.62)
    assert sp.understeer_gradient(SPEED_REF) == pytest.approx(k, rel=1e-12)


@pytest.mark.parametrize("hold", ["zoh", "linear"])
@pytest.mark.parametrize("v", [10.0, 25.0, 40.0])
def test_steady_yaw_gain_and_ay_equal_closed_form(lin, hold, v):
    dsw = 0.3
    res = simulate(lin, np.full(200, dsw), v, 50.0, hold=hold)
    delta = dsw / 15.0
    gain = v / (2.62 + lin.understeer_gradient() * v * v)
    assert np.allclose(res.r / delta, gain, rtol=1e-12)  # starts and stays in steady state
    assert np.allclose(res.ay, v * res.r, rtol=1e-12)
    assert np.allclose(res.delta, delta, rtol=1e-15)
    # from rest: a step settles on the same gain
    step = np.r_[np.zeros(10), np.full(490, dsw)]
    res = simulate(lin, step, v, 50.0, hold=hold)
    assert res.r[-1] / delta == pytest.approx(gain, rel=1e-9)
    assert res.ay[-1] == pytest.approx(v * res.r[-1], rel=1e-9)


def _expm_reference(p, dsw, v, fs):
    ss = linear_state_space(p, v)
    Ad, Bd = zoh(ss.A, ss.B[:, :1], 1.0 / fs)
    x = ss.steady_state(np.array([dsw[0], 0.0]))
    y = np.empty((len(dsw), 3))
    for i, u in enumerate(dsw):
        y[i] = ss.C @ x + ss.D[:, 0] * u
        x = Ad @ x + Bd[:, 0] * u
    return y


@pytest.mark.parametrize("relax", [False, True])
def test_zoh_hold_equals_the_exact_matrix_exponential(vp, relax):
    p = SingleTrackParams.from_vehicle(vp, saturation=False, relaxation=relax)
    fs, v, n = 50.0, 20.0, 1500
    t = np.arange(n) / fs
    # handling-band steering: 0.1-2 Hz multisine, 0.4 rad peak at the wheel
    rng = np.random.default_rng(1)
    dsw = sum(
        0.08 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        for f in (0.1, 0.3, 0.7, 1.2, 2.0)
    )
    ref = _expm_reference(p, dsw, v, fs)
    for substeps, tol in ((None, 1e-4), (8, 1e-6)):
        res = simulate(p, dsw, v, fs, substeps=substeps)
        err = max(
            np.max(np.abs(res.r - ref[:, 0])) / rms(ref[:, 0]),
            np.max(np.abs(res.ay - ref[:, 1])) / rms(ref[:, 1]),
            np.max(np.abs(res.beta - ref[:, 2])) / rms(ref[:, 2]),
        )
        # default sub-steps (h x fastest rate <= 0.5): max error <= 5.4e-5 of the rms (beta)
        assert err < tol, (err, res.n_sub)
    # a rough input (random walk, every sample a step): default < 1e-4, 8 sub-steps < 1e-6
    walk = np.cumsum(rng.normal(0, 0.02, n))
    ref = _expm_reference(p, walk, v, fs)
    assert np.max(np.abs(simulate(p, walk, v, fs).r - ref[:, 0])) / rms(ref[:, 0]) < 1e-4
    fine = simulate(p, walk, v, fs, substeps=8)
    assert np.max(np.abs(fine.r - ref[:, 0])) / rms(ref[:, 0]) < 1e-6
    # the input held linearly between samples is a different (wrong) model of a logged
    # signal: at 20 Hz it misses the held-input response by percent of the yaw rms
    fs20 = 20.0
    walk20 = walk[::3]
    ref20 = _expm_reference(p, walk20, v, fs20)
    lin_hold = simulate(p, walk20, v, fs20, hold="linear")
    miss = rms(lin_hold.r - ref20[:, 0]) / rms(ref20[:, 0])
    assert 0.005 < miss < 0.2, miss  # ~1 % (a 2.5 % misfit at 20 Hz in the issue)


def test_infinite_friction_is_the_linear_model_exactly(lin):
    rng = np.random.default_rng(2)
    dsw = np.cumsum(rng.normal(0, 0.05, 800))
    v = 15 + 5 * np.sin(np.arange(800) / 100)
    a = simulate(lin, dsw, v, 50.0)
    b = simulate(replace(lin, mu_f=math.inf, mu_r=math.inf, mf_c=1.6, mf_e=0.3), dsw, v, 50.0)
    assert np.array_equal(a.r, b.r) and np.array_equal(a.ay, b.ay)
    # a very high friction approaches it continuously (no switch in behaviour)
    c = simulate(replace(lin, mu_f=1e4, mu_r=1e4), dsw, v, 50.0)
    assert np.max(np.abs(c.r - a.r)) / rms(a.r) < 1e-6


def test_saturation_caps_ay_and_drops_the_yaw_gain(lin):
    p = replace(lin, mu_f=0.9, mu_r=0.9)
    v = 25.0
    # small steer: the linear gain (slope at zero slip exactly c)
    small = simulate(p, np.full(50, 0.01), v, 50.0)
    gain_lin = lin.steady_yaw_gain(v) / 15.0
    assert small.r[-1] / 0.01 == pytest.approx(gain_lin, rel=2e-3)
    # ramp steer, slow (quasi-steady): ay saturates at <= mu g, each axle at <= mu g share
    n = 3000
    ramp = np.linspace(0.0, 3.0, n)
    res = simulate(p, ramp, v, 50.0)
    assert res.ay.max() <= 0.9 * G * (1 + 1e-9)
    assert np.all(res.fyf <= 0.9 * G * 1.57 / 2.62 * (1 + 1e-12))
    assert np.all(res.fyr <= 0.9 * G * 1.05 / 2.62 * (1 + 1e-12))
    assert res.ay.max() > 0.85 * G  # it does get close to the limit
    # steady yaw gain at ay = 0.5 and 0.8 mu g against the linear gain (C 1.3, E -0.5: a
    # gentle peak): 0.955 and 0.853 of it
    grid = np.linspace(0.01, 1.5, 300)
    ays, gains = [], []
    for d in grid:
        _, r, ok = steady_state(p, d, v)
        assert ok
        ays.append(v * r)
        gains.append(r / d / gain_lin)
    assert np.all(np.diff(ays) > 0) and np.all(np.diff(gains) < 0)
    assert np.interp(0.5 * 0.9 * G, ays, gains) == pytest.approx(0.955, abs=0.003)
    assert np.interp(0.8 * 0.9 * G, ays, gains) == pytest.approx(0.853, abs=0.003)


def test_steady_start_with_saturation_and_bank_is_steady(lin):
    p = replace(lin, mu_f=0.8, mu_r=0.8, relaxation_length=0.4)
    res = simulate(p, np.full(300, 1.2), 20.0, 50.0, bank=0.05)
    assert res.steady_start
    assert np.ptp(res.r) < 1e-12 * abs(res.r[0]) + 1e-15
    assert np.ptp(res.ay) < 1e-11


def test_relaxation_reduces_to_the_linear_model_as_sigma_goes_to_zero(lin):
    rng = np.random.default_rng(3)
    dsw = np.cumsum(rng.normal(0, 0.03, 1000))
    base = simulate(lin, dsw, 20.0, 50.0)
    errs = []
    for sigma in (0.4, 0.04, 0.004):
        r = simulate(replace(lin, relaxation_length=sigma), dsw, 20.0, 50.0).r
        errs.append(rms(r - base.r) / rms(base.r))
    assert errs[0] > 5 * errs[1] > 25 * errs[2]  # ~ linear in sigma
    assert errs[2] < 2e-3


def test_relaxation_matches_the_four_state_frequency_response_at_1hz(vp):
    p = SingleTrackParams.from_vehicle(vp, saturation=False)  # sigma = 0.45 m
    v, fs, f = 20.0, 100.0, 1.0
    n = int(30 * fs)
    t = np.arange(n) / fs
    amp = 0.05
    res = simulate(p, amp * np.sin(2 * np.pi * f * t), v, fs)
    keep = t > 10  # transient gone
    basis = np.c_[np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)][keep]
    coef = np.linalg.lstsq(basis, res.r[keep], rcond=None)[0]
    sim = complex(coef[0], coef[1]) / amp  # r = Re(H) sin + Im(H) cos for u = sin
    h4 = linear_state_space(p, v).frequency_response(f, "delta_sw", "r")
    # the ZOH input of a sine at 100 Hz lags it by dt/2: compare with that half-sample delay
    h4 = h4 * np.exp(-1j * 2 * np.pi * f * 0.5 / fs) * np.sinc(f / fs)
    assert abs(sim - h4) / abs(h4) < 1e-4
    h2 = linear_state_space(replace(p, relaxation_length=0.0), v).frequency_response(f, 0, 0)
    assert abs(h2 - h4) / abs(h4) > 5e-3  # the lag is visible at 1 Hz


def test_bank_straight_driving_needs_steer_and_reads_g_sin_bank(lin):
    bank = 0.04  # road rises to the left: gravity pulls right
    v = 20.0
    # closed form, r = 0: F_f + F_r = g sin(bank), a F_f = b F_r
    #   F_f = g sin(bank) b / L, alpha_r = F_r / c_r = -beta, alpha_f = delta - beta
    g_s = G * math.sin(bank)
    ff, fr = g_s * 1.57 / 2.62, g_s * 1.05 / 2.62
    beta = -fr / lin.cr
    delta = ff / lin.cf + beta
    res = simulate(lin, np.full(100, 15.0 * delta), v, 50.0, bank=bank)
    assert np.allclose(res.r, 0.0, atol=1e-14)
    assert np.allclose(res.ay, g_s, rtol=1e-12)  # the accelerometer reads +g sin(bank)
    assert np.allclose(res.beta, beta, rtol=1e-10)
    assert delta > 0  # a steady left steer holds the car against the slope
    # with no steer the car yaws right (down the slope)
    free = simulate(lin, np.zeros(500), v, 50.0, bank=bank, x0=(0.0, 0.0))
    assert free.r[-1] < 0 and free.ay[-1] > 0
    # steady state solver with the same numbers
    b2, r2, ok = steady_state(lin, 15.0 * delta, v, bank)
    assert ok and b2 == pytest.approx(beta, rel=1e-10) and abs(r2) < 1e-14


def test_play_band_gives_no_response_and_a_hysteresis_loop(lin):
    w = 0.04  # rad at the steering wheel, full width
    p = replace(lin, steering_play=w)
    fs = 50.0
    t = np.arange(int(20 * fs)) / fs
    inside = 0.49 * w * np.sin(2 * np.pi * 0.5 * t)
    res = simulate(p, inside, 20.0, fs)
    assert np.all(res.r == 0.0) and np.all(res.delta == 0.0)
    # slow sine of 0.2 rad: delta_sw - i_s delta traces a loop of full width w
    t = np.arange(int(50 * fs)) / fs
    big = 0.2 * np.sin(2 * np.pi * 0.05 * t)
    res = simulate(p, big, 20.0, fs)
    gap = big - 15.0 * res.delta
    assert gap.max() == pytest.approx(w / 2, rel=1e-12)
    assert gap.min() == pytest.approx(-w / 2, rel=1e-12)
    rising = np.gradient(big) > 0
    # crossing delta_sw = 0 going up (after the first cycle) the wheels still point right,
    # w / 2 behind; going down they point left
    up = np.flatnonzero(rising[1:] & (np.diff(np.sign(big)) > 0))
    assert up.size >= 2
    assert 15.0 * res.delta[up[1] + 1] == pytest.approx(big[up[1] + 1] - w / 2, rel=1e-9)
    down = np.flatnonzero(~rising[1:] & (np.diff(np.sign(big)) < 0))
    assert 15.0 * res.delta[down[0] + 1] == pytest.approx(big[down[0] + 1] + w / 2, rel=1e-9)
    # x0 sets the play state: the band centred elsewhere
    res = simulate(p, np.zeros(10), 20.0, fs, x0=(0.0, 0.0, 0.0, 0.0, 0.015))
    assert np.allclose(res.delta, 0.015 / 15.0)


def test_speed_changes_keep_lateral_velocity_continuous(lin):
    # a held steer while the speed steps: v_y is the state, so beta jumps with 1/v
    v = np.r_[np.full(100, 20.0), np.full(100, 10.0)]
    res = simulate(lin, np.full(200, 0.2), v, 50.0)
    assert res.beta[100] * 10.0 == pytest.approx(res.beta[99] * 20.0, rel=0.05)
    # and it settles on the steady state of the new speed
    b_ss, r_ss, _ = steady_state(lin, 0.2, 10.0)
    assert res.r[-1] == pytest.approx(r_ss, rel=1e-6)


def test_x_end_continues_a_simulation_bitwise(vp):
    p = replace(SingleTrackParams.from_vehicle(vp), steering_play=0.01)
    rng = np.random.default_rng(4)
    dsw = np.cumsum(rng.normal(0, 0.05, 400))
    whole = simulate(p, dsw, 22.0, 50.0)
    first = simulate(p, dsw[:201], 22.0, 50.0)
    second = simulate(p, dsw[200:], 22.0, 50.0, x0=first.x_end)
    assert np.allclose(second.r, whole.r[200:], rtol=0, atol=1e-15)


def test_bad_parameters_and_inputs_are_refused_naming_them(lin):
    with pytest.raises(ValueError, match="SingleTrackParams.a must be between"):
        replace(lin, a=3.0)
    with pytest.raises(ValueError, match="cf must be finite and > 0"):
        replace(lin, cf=-1.0)
    with pytest.raises(ValueError, match="mu_f"):
        replace(lin, mu_f=0.0)
    with pytest.raises(ValueError, match="hold must be"):
        simulate(lin, np.zeros(5), 20.0, 50.0, hold="cubic")
    with pytest.raises(ValueError, match="v must be a scalar or have the shape"):
        simulate(lin, np.zeros(5), np.zeros(4), 50.0)
    with pytest.raises(ValueError, match="v must be finite: sample 2 is nan"):
        simulate(lin, np.zeros(5), np.array([20, 20, np.nan, 20, 20.0]), 50.0)
    with pytest.raises(ValueError, match="x0 must be"):
        simulate(lin, np.zeros(5), 20.0, 50.0, x0=(0.0, 0.0, 0.0))


def test_env_plant_yaw_gain_matches_the_single_track(vp, lin):
    """The plant (linear tyres, exact ZOH, angle mode: input the steering-wheel rate) driven to
    a held steering-wheel angle at its speed. r / delta (road wheel) equals the single track's
    gain (the plant's roll does not change steady forces without roll steer; its relaxation
    has settled): < 0.2 %. r / delta_sw is lower by the plant's steering compliance: the
    aligning moment (pneumatic + caster trail) x front force twists the torsion bar against
    the assist, theta_sw - theta_p = trail F_yf / i_s / (k_tb (1 + A(U))); the single track
    (no compliance) over-predicts r / delta_sw by that, quantified here: 7.5 % at 120 km/h."""
    plant = VehiclePlant(vp, 1, PlantOptions(tyre_model="linear"))
    u = plant.zero_input()
    dsw = 0.03
    u[0, pl.U_STEER] = dsw / 0.1  # rad/s for 0.1 s
    for _ in range(10):
        plant.step(u)
    u[:] = 0.0
    for _ in range(2000):
        y = plant.step(u)
    v = plant.speed
    r_plant, delta_plant = plant.x[0, pl.R], y[0, pl.O_DELTA]
    st = simulate(lin, np.full(20, dsw), v, 100.0)
    assert r_plant / delta_plant == pytest.approx(st.r[-1] / st.delta[-1], rel=2e-3)
    # steering compliance, closed form
    assist = pl.assist_gain(vp, v)
    trail = vp.tyres.pneumatic_trail.value + vp.tyres.caster_trail.value
    fyf = y[0, pl.O_FYF]
    twist = trail * fyf / 15.0 / (vp.steering.torsion_bar_stiffness.value * (1 + assist))
    assert (dsw - 15.0 * delta_plant) == pytest.approx(twist, rel=2e-3)
    shortfall = 1 - r_plant / st.r[-1]
    assert shortfall == pytest.approx(twist / dsw, rel=5e-3)
    assert shortfall == pytest.approx(0.0746, abs=1e-3)


def test_a_first_sample_beyond_the_friction_limit_starts_unsteady_and_says_so(lin):
    # rear-limited car (mu_r 0.3, mu_f 1): a 1 rad wheel angle at 30 m/s asks the rear for
    # more than it has: no steady state on the branch from straight ahead (it spins)
    p = replace(lin, mu_f=1.0, mu_r=0.3)
    res = simulate(p, np.full(200, 1.0), 30.0, 50.0)
    assert not res.steady_start
    cap = G * (1.0 * 1.57 + 0.3 * 1.05) / 2.62
    assert np.all(np.isfinite(res.r)) and np.all(np.abs(res.ay) <= cap * (1 + 1e-9))
    assert res.r[-1] > 10 * res.r[0] > 0  # the start was the last steady state reached
    b, r, ok = steady_state(p, 1.0, 30.0)
    assert not ok and r == pytest.approx(res.r[0])
    # the same car at a small angle: steady
    assert simulate(p, np.full(20, 0.2), 30.0, 50.0).steady_start
    # front-limited (both 0.3): past the front peak a steady plough state exists
    both = replace(lin, mu_f=0.3, mu_r=0.3)
    res = simulate(both, np.full(50, 3.0), 30.0, 50.0)
    assert res.steady_start and np.ptp(res.r) < 1e-12
    assert res.alpha_f[0] > 0.15  # front far beyond its peak slip


def test_linear_hold_with_play_bank_and_varying_speed_runs_and_differs_from_zoh(lin):
    p = replace(lin, steering_play=0.02, mu_f=1.0, mu_r=1.0, relaxation_length=0.3)
    n = 500
    t = np.arange(n) / 50.0
    dsw = 0.3 * np.sin(2 * np.pi * 0.4 * t)
    v = 15 + 5 * t / t[-1]
    bank = 0.03 * np.sin(2 * np.pi * 0.1 * t)
    a = simulate(p, dsw, v, 50.0, bank=bank, hold="linear")
    b = simulate(p, dsw, v, 50.0, bank=bank)
    assert np.all(np.isfinite(a.r)) and a.steady_start
    rel = rms(a.r - b.r) / rms(b.r)
    assert 1e-3 < rel < 0.1  # the linear hold leads the held input by about half a sample


@pytest.mark.parametrize("sigma", [0.0, 0.45])
def test_linear_hold_reproduces_the_former_identification_model(lin, sigma):
    """hold="linear" is the former identification model (identification.vehicle.simulate,
    inputs linear between samples) at constant speed, to RK4 accuracy; with a varying speed
    they differ by the -beta v'/v term that model drops (v_y is the state here)."""
    from aerohandling.identification import vehicle as old

    p = replace(lin, relaxation_length=sigma)
    rng = np.random.default_rng(5)
    fs, n = 20.0, 1200
    dsw = np.cumsum(rng.normal(0, 0.03, n))
    v = np.full(n, 18.0)
    r_old, ay_old = old.simulate(dsw / 15.0, v, fs, p.cf, p.cr, p.a, p.b, p.k2, sigma, n_sub=16)
    new = simulate(p, dsw, v, fs, hold="linear", substeps=16)
    assert np.max(np.abs(new.r - r_old)) / rms(r_old) < 1e-9
    assert np.max(np.abs(new.ay - ay_old)) / rms(ay_old) < 1e-9
    vv = 18.0 + 6.0 * np.sin(np.arange(n) / 60.0)
    r_old, _ = old.simulate(dsw / 15.0, vv, fs, p.cf, p.cr, p.a, p.b, p.k2, sigma, n_sub=16)
    new = simulate(p, dsw, vv, fs, hold="linear", substeps=16)
    gap = rms(new.r - r_old) / rms(r_old)
    assert 1e-6 < gap < 1e-2, gap
