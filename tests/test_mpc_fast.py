"""The MPC's fast path: the QP shortcut equals qpOASES where it is taken and leaves the
constrained QPs to the solver; the steady-state observer, the precomputed preview sampling
and the delay map equal what they replace; the human-like profile's chain is unchanged."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aerohandling.drivers.mpc import LaneKeepingMPC, MPCDriver, MPCOptions, _Solver
from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.vehicle import load_vehicle
from aerohandling.vehicle import plant as pl


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def drive(driver: MPCDriver, steps: int, scenario: str = "straight", seed: int = 0, **opts):
    """Drive the campaign's env (privileged, 120 km/h, road A); yields after every act."""
    env = LaneKeepEnv(
        privileged_info=True, speed_kmh=120.0, road_class="A", scenario=scenario, **opts
    )
    obs, info = env.reset(seed=seed)
    driver.reset(info, seed=seed)
    for _ in range(steps):
        a = driver.act(obs, info)
        yield a, info
        obs, _, term, _, info = env.step(a)
        assert not term


def _qp_reference(mpc: LaneKeepingMPC, sv: _Solver) -> np.ndarray:
    """The last QP solved from scratch by qpOASES (its own instance, cold start)."""
    qp, N = mpc._qp, mpc.horizon
    x0, W = mpc.last_qp_inputs
    sv.set_matrices(qp.H, qp.A)
    sv.g[:] = qp.Gx @ x0 + qp.Gw @ W + qp.g0
    sv.lba[:], sv.uba[:] = mpc.solver.lba, mpc.solver.uba
    sv.lbx[:N], sv.ubx[:N] = -mpc.max_rate, mpc.max_rate
    sv.lbx[N:], sv.ubx[N:] = 0.0, np.inf
    sv.x0[:] = 0.0
    ok, status = sv.solve()
    assert ok, status
    return sv.x.copy()


@pytest.mark.parametrize(
    ("scenario", "steps", "initial_offset_std"),
    # the lane change starts at 6 s
    [("straight", 300, 0.0), ("lane_change", 800, 0.0), ("straight", 150, 0.5)],
)
def test_shortcut_equals_qpoases_where_taken(vehicle, scenario, steps, initial_offset_std):
    drv = MPCDriver(params=vehicle)
    ref = None
    taken = solver = prev = 0
    worst = 0.0
    for _ in drive(drv, steps, scenario, initial_offset_std=initial_offset_std):
        mpc = drv.mpc
        if ref is None:
            ref = _Solver("qpoases", mpc.horizon + 2, mpc._qp.A.shape[0], {})
        now = mpc._stats["shortcuts"]
        if now > prev:
            taken += 1
            x = _qp_reference(mpc, ref)
            scale = max(np.abs(x[: mpc.horizon]).max(), 1e-6)
            worst = max(worst, np.abs(mpc.plan - x[: mpc.horizon]).max() / scale)
            assert np.abs(x[mpc.horizon :]).max() <= 1e-9  # the slacks are 0 there
        else:
            solver += 1
        prev = now
    assert taken > 0.3 * steps, (taken, solver)
    assert worst <= 1e-8
    if initial_offset_std:  # a 0.5 m std start saturates the rate: the solver answers
        assert solver > 0


def test_constrained_qps_go_to_the_solver(vehicle):
    """A 0.8 m offset saturates the steering rate at 1.5 rad/s (the env's action scale, as
    MPCDriver sets it): the solver is called (and its plan is what the MPC without the
    shortcut gives); near the centre the shortcut answers."""
    x = np.zeros(pl.N_X)
    x[pl.Y] = 0.8
    fast = LaneKeepingMPC(vehicle, options=MPCOptions(max_rate=1.5))
    slow = LaneKeepingMPC(vehicle, options=MPCOptions(max_rate=1.5, qp_shortcut=False))
    calls = []
    real = fast.solver.solve
    fast.solver.solve = lambda: calls.append(1) or real()
    for m in (fast, slow):
        m.reset(x)
    assert fast.solve(x) == pytest.approx(slow.solve(x), rel=1e-12)
    assert calls and fast.stats["shortcuts"] == 0
    np.testing.assert_allclose(fast.plan, slow.plan, rtol=1e-12, atol=1e-12)
    assert np.abs(fast.plan).max() == pytest.approx(fast.max_rate)
    x[pl.Y] = 0.002
    fast.reset(x)
    n = len(calls)
    fast.solve(x)
    assert fast.stats["shortcuts"] == 1 and len(calls) == n


def test_closed_loop_matches_the_solver_every_step(vehicle):
    """Recovering from a 0.5 m std offset (shortcut and solver steps mixed) the trajectory
    of the default MPC equals that of qpOASES-every-step with the time-varying observer."""
    ref_opts = MPCOptions(qp_shortcut=False, observer_gain="time_varying")
    fast, ref = MPCDriver(params=vehicle), MPCDriver(params=vehicle, options=ref_opts)
    a = np.array([float(u[0]) for u, _ in drive(fast, 300, initial_offset_std=0.5)])
    b = np.array([float(u[0]) for u, _ in drive(ref, 300, initial_offset_std=0.5)])
    assert 100 < fast.stats["shortcuts"] < 300
    assert ref.stats["shortcuts"] == 0
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
    assert fast.mpc.observer.gain == "steady" and ref.mpc.observer.gain == "time_varying"


def test_steady_observer_equals_the_time_varying_filter(vehicle):
    steady = LaneKeepingMPC(vehicle).observer
    tv = LaneKeepingMPC(vehicle, options=MPCOptions(observer_gain="time_varying")).observer
    assert (steady.gain, tv.gain) == ("steady", "time_varying")
    rng = np.random.default_rng(0)
    x = np.zeros(pl.N_X)
    for o in (steady, tv):
        o.reset(x)
    diff = []
    for k in range(600):
        z = rng.normal(size=len(steady.sensors)) * 0.01
        if k == 200:
            z[1] = np.nan  # a lost measurement: prediction only, in both
        u, kappa = 0.01 * np.sin(k / 10), 1e-4
        diff.append(np.abs(steady.update(z, u, kappa) - tv.update(z, u, kappa)).max())
    # the time-varying recursion stays at the steady covariance: the same filter...
    assert max(diff[:200]) <= 1e-9
    # ...until a lost measurement, after which its gain differs for a while and converges
    # back (the steady filter keeps its gain)
    assert max(diff[200:]) > 1e-6 and diff[-1] < 1e-3 * max(diff[200:])
    succ = LaneKeepingMPC(vehicle, options=MPCOptions(model="successive"))
    assert succ.observer.gain == "time_varying"  # 'auto': the model changes every step


def test_preview_sampling_is_np_interp_bitwise(vehicle):
    mpc = LaneKeepingMPC(vehicle, options=MPCOptions(delay=0.2, preview_distance=150.0))
    s_all = np.concatenate([[0.0], *mpc.preview_points()])
    s_all = np.minimum(s_all, 150.0)
    rng = np.random.default_rng(1)
    grids = [np.array([0.0, 10.0, 20.0, 40.0, 60.0]), np.linspace(0.0, 120.0, 13),
             np.array([5.0, 33.0, 100.0, 200.0])]  # fmt: skip
    for dist in grids:
        for _ in range(3):
            curv = rng.normal(size=dist.size) * 1e-3
            kd, km, k0 = mpc._sample_preview((dist, curv))
            want = np.interp(s_all, dist, curv)
            got = np.concatenate([[k0], kd, km])
            np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="preview distances must increase strictly"):
        mpc._sample_preview((np.array([0.0, 10.0, 10.0]), np.zeros(3)))


def test_delay_map_equals_stepping(vehicle):
    mpc = LaneKeepingMPC(vehicle, options=MPCOptions(delay=0.2, lag=0.05))
    rng = np.random.default_rng(2)
    n = mpc._dmc.Ad.shape[0]
    x, c = rng.normal(size=n) * 0.01, rng.normal(size=mpc.n_delay) * 0.1
    kd, d = rng.normal(size=mpc.n_delay) * 1e-3, np.array([300.0, -200.0])
    stepped = x.copy()
    for i in range(mpc.n_delay):
        stepped = mpc._dmc.step(stepped, c[i], np.array([d[0], d[1], kd[i]]))
    mapped = mpc._dl @ np.concatenate([x, c, kd, d, [1.0]])
    np.testing.assert_allclose(mapped, stepped, rtol=1e-10, atol=1e-13)


def test_human_like_profile_unchanged_by_the_fast_path(vehicle):
    """Delay, lag, dead bands and remnant: the fast path (shortcut, steady observer) gives
    the actions of qpOASES-every-step with the time-varying observer, seed for seed."""
    fast = MPCDriver.from_profile("human_like")
    ref = MPCDriver.from_profile("human_like", qp_shortcut=False, observer_gain="time_varying")
    a = np.array([float(u[0]) for u, _ in drive(fast, 400, seed=3)])
    b = np.array([float(u[0]) for u, _ in drive(ref, 400, seed=3)])
    assert fast.stats["shortcuts"] > 0
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
    again = np.array([float(u[0]) for u, _ in drive(fast, 400, seed=3)])
    np.testing.assert_array_equal(a, again)  # deterministic per seed


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"observer_gain": "fixed"}, r"observer_gain must be 'auto', 'steady' or 'time_varying'"),
        ({"qp_shortcut": 1}, r"qp_shortcut must be true or false, got 1"),
    ],
)
def test_bad_fast_path_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MPCOptions(**kwargs)
    with pytest.raises(ValueError, match=match):
        replace(MPCOptions(), **kwargs)
