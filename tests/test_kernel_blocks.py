"""The large-N kernels: blocked exact ZOH (cars innermost, exact-zero terms skipped) and the
contiguous-run parallel variants, bitwise against the per-car kernels."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.vehicle import plant as pl

N = 150  # two full ZOH blocks and a remainder; parallel: 3 runs of 50 cars


def _bits(a):
    return np.ascontiguousarray(a).view(np.int64)


def _zoh_matrices(seed=0, y0_negative_zero=False):
    rng = np.random.default_rng(seed)
    m = [rng.normal(size=s) * (rng.random(s) < 0.3) for s in
         ((pl.N_X, pl.N_X), (pl.N_X, pl.N_U), (pl.N_Y, pl.N_X), (pl.N_Y, pl.N_U))]  # fmt: skip
    y0 = rng.normal(size=pl.N_Y) * (rng.random(pl.N_Y) < 0.5)
    if y0_negative_zero:  # rows whose constant is -0.0 and whose terms are all exact zeros
        m[2][:2] = 0.0
        m[3][:2] = 0.0
        y0[:2] = -0.0
    return m, y0


def _states(seed=1):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(N, pl.N_X))
    u = rng.normal(size=(N, pl.N_U))
    x[::3, 4] = -0.0  # signed zeros in the state and the input
    u[::4, 2] = -0.0
    x[1::5, :] = 0.0
    return x, u


def _per_car(x, u, ad, bd, cc, dd, y0, steps):
    x, y, xn = x.copy(), np.zeros((N, pl.N_Y)), np.empty(pl.N_X)
    for _ in range(steps):
        for c in range(N):
            pl._zoh_one(x[c], u[c], ad, bd, cc, dd, y0, xn, y[c])
    return x, y


@pytest.mark.parametrize("negative_zero", [False, True])
@pytest.mark.parametrize("kernel", ["_step_zoh_serial", "_step_zoh_parallel"])
def test_blocked_zoh_is_bitwise_the_per_car_sum(kernel, negative_zero):
    (ad, bd, cc, dd), y0 = _zoh_matrices(y0_negative_zero=negative_zero)
    x0, u = _states()
    want_x, want_y = _per_car(x0, u, ad, bd, cc, dd, y0, 3)
    x, y = x0.copy(), np.zeros((N, pl.N_Y))
    for _ in range(3):
        getattr(pl, kernel)(x, u, ad, bd, cc, dd, y0, y)
    assert np.array_equal(_bits(x), _bits(want_x)) and np.array_equal(_bits(y), _bits(want_y))
    if negative_zero:  # the dense rows give +0.0 (-0.0 + +0.0); skipping would leave -0.0
        assert not np.signbit(y[:, :2]).any() and np.signbit(y0[:2]).all()


@pytest.mark.parametrize("n", [1, 9, 16, 65])
def test_zoh_kernels_at_block_edges_are_bitwise_the_per_car_sum(n):
    (ad, bd, cc, dd), y0 = _zoh_matrices(seed=4)
    x0, u = (a[:n].copy() for a in _states(seed=5))
    want_x, want_y = x0.copy(), np.zeros((n, pl.N_Y))
    xn = np.empty(pl.N_X)
    for c in range(n):
        pl._zoh_one(want_x[c], u[c], ad, bd, cc, dd, y0, xn, want_y[c])
    for kernel in (pl._step_zoh_serial, pl._step_zoh_parallel):
        x, y = x0.copy(), np.zeros((n, pl.N_Y))
        kernel(x, u, ad, bd, cc, dd, y0, y)
        assert np.array_equal(_bits(x), _bits(want_x)) and np.array_equal(_bits(y), _bits(want_y))


def test_zoh_pattern_skips_only_exact_zeros_in_order():
    (ad, bd, cc, dd), y0 = _zoh_matrices(y0_negative_zero=True)
    ptr, col, val = pl.zoh_pattern(ad, bd, cc, dd, y0)
    row0 = np.concatenate([ad[0], bd[0]])
    nz = np.flatnonzero(row0)
    assert np.array_equal(col[ptr[0] : ptr[1]], nz) and np.array_equal(
        val[ptr[0] : ptr[1]], row0[nz]
    )
    first_out = slice(ptr[pl.N_X], ptr[pl.N_X + 1])  # y0 = -0.0: every term kept
    assert ptr[pl.N_X + 1] - ptr[pl.N_X] == pl.N_X + pl.N_U
    assert np.array_equal(val[first_out], np.concatenate([cc[0], dd[0]]))


def test_rk4_parallel_runs_are_bitwise_the_serial_kernel():
    from aerohandling.vehicle.params import load_vehicle

    row = pl.pack_parameters(load_vehicle(), tyre_model="magic_formula")
    P = np.tile(row, (N, 1))
    rng = np.random.default_rng(2)
    x0 = rng.normal(scale=1e-2, size=(N, pl.N_X))
    u = rng.normal(scale=[0.1, 50, 50, 50, 50, 50, 1e-3, 1e-3, 1e-3], size=(N, pl.N_U))
    out = []
    for kernel in (pl._step_rk4_serial, pl._step_rk4_parallel):
        x, y = x0.copy(), np.zeros((N, pl.N_Y))
        for _ in range(3):
            kernel(x, u, P, 0.01, 2, y)
        out.append((x, y))
    assert np.array_equal(_bits(out[0][0]), _bits(out[1][0]))
    assert np.array_equal(_bits(out[0][1]), _bits(out[1][1]))


CAMPAIGN = {"privileged_info": True, "road_class": "A", "turbulence_intensity": 0.05}


def _run(n, seeds, acts, kernel, monkeypatch):
    from aerohandling.envs import lane_keep
    from aerohandling.envs.vector import LaneKeepVectorEnv

    monkeypatch.setattr(lane_keep, "_use_parallel", lambda _n, _light=False: kernel == "parallel")
    venv = LaneKeepVectorEnv(n, tyre_model="linear", max_episode_steps=10**6, **CAMPAIGN)
    obs, _ = venv.reset(seed=list(seeds))
    out = [(obs, np.zeros(n), venv.state)]
    for a in acts:
        obs, rew, term, trunc, _ = venv.step(a)
        assert not (term.any() or trunc.any())
        out.append((obs, rew, venv.state))
    return [np.array(v) for v in zip(*out, strict=True)]


@pytest.mark.parametrize("kernel", ["serial", "parallel"])
def test_blocked_vector_env_cars_are_bitwise_the_per_car_kernel(kernel, monkeypatch):
    """N = 70 takes the blocked ZOH (a full block and a remainder); N = 7 the per-car one."""
    acts = np.random.default_rng(3).uniform(-0.05, 0.05, (40, 70, 1)).astype(np.float32)
    big = _run(70, range(70), acts, kernel, monkeypatch)
    for cars in (slice(0, 7), slice(63, 70)):
        small = _run(7, range(70)[cars], acts[:, cars], "serial", monkeypatch)
        for b, s in zip(big, small, strict=True):
            assert np.array_equal(b[:, cars], s)
