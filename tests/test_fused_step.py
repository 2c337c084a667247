"""The fused step (aerohandling.envs.fused) against the trajectories of the unfused one."""

from __future__ import annotations

import numpy as np
import pytest
from lane_keep_reference import REFERENCE, SETUPS, run_setup


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as d:
        return {k: d[k] for k in d.files}


@pytest.mark.parametrize("name", list(SETUPS))
def test_fused_step_is_bitwise_the_recorded_reference(name, reference):
    got = run_setup(name)
    keys = sorted(k.split("/", 1)[1] for k in reference if k.startswith(f"{name}/"))
    assert keys and sorted(got) == keys
    bad = {}
    for k in keys:
        want, have = reference[f"{name}/{k}"], got[k]
        assert have.shape == want.shape, (name, k)
        if not np.array_equal(have, want):
            bad[k] = float(np.max(np.abs(have.astype(float) - want.astype(float))))
    assert not bad, f"{name}: not bitwise equal (max deviation per field): {bad}"


CAMPAIGN = {"privileged_info": True, "road_class": "A", "turbulence_intensity": 0.05}


def _batch(n, steps, opts, seed, kernel=None, monkeypatch=None):
    from aerohandling.envs import lane_keep
    from aerohandling.envs.vector import LaneKeepVectorEnv

    if kernel is not None:
        monkeypatch.setattr(
            lane_keep, "_use_parallel", lambda _n, _light=False: kernel == "parallel"
        )
    venv = LaneKeepVectorEnv(n, **opts)
    obs, _ = venv.reset(seed=seed)
    acts = np.random.default_rng(seed).uniform(-0.3, 0.3, (steps, n, 1)).astype(np.float32)
    out = [(obs, np.zeros(n), venv.state)]
    for a in acts:
        obs, rew, term, trunc, _ = venv.step(a)
        out.append((obs, rew, venv.state))
    return [np.array(v) for v in zip(*out, strict=True)], acts


@pytest.mark.parametrize("tyres", ["magic_formula", "linear"])
def test_parallel_kernel_is_bitwise_the_serial_one(tyres, monkeypatch):
    opts = {**CAMPAIGN, "tyre_model": tyres, "max_episode_steps": 15}  # resets included
    serial, _ = _batch(9, 25, opts, 5, "serial", monkeypatch)
    parallel, _ = _batch(9, 25, opts, 5, "parallel", monkeypatch)
    for s, p in zip(serial, parallel, strict=True):
        assert np.array_equal(s, p)


def test_batched_car_equals_single_env_in_the_campaign_setup():
    from aerohandling.envs.lane_keep import LaneKeepEnv

    opts = {**CAMPAIGN, "configuration": "combi_lamp_vg", "aero_vertical": "B"}
    (obs, rew, state), acts = _batch(3, 80, opts, 40)
    for car in range(3):
        env = LaneKeepEnv(**opts)
        o, info = env.reset(seed=40 + car)
        single = [(o, 0.0, info["state"])]
        for a in acts[:, car]:
            o, r, *_, info = env.step(a)
            single.append((o, r, info["state"]))
        so, sr, ss = (np.array(v) for v in zip(*single, strict=True))
        assert np.array_equal(so, obs[:, car]) and np.array_equal(ss, state[:, car])
        assert np.array_equal(sr[1:], rew[1:, car])


def test_a_non_finite_state_raises_naming_the_input_and_leaves_the_counters():
    from aerohandling.envs.lane_keep import LaneKeepEnv

    env = LaneKeepEnv(privileged_info=True)
    env.reset(seed=1)
    env.step(np.zeros(1, np.float32))
    env.core.plant.x[0, 0] = np.nan  # lateral velocity: the aero loads become NaN
    with pytest.raises(ValueError, match="non-finite input: car 0, 'F_y'"):
        env.step(np.zeros(1, np.float32))
    assert env.core.steps[0] == 1


def test_blocks_and_kernel_share_one_copy_of_the_state():
    from aerohandling.envs.lane_keep import LaneKeepEnv

    env = LaneKeepEnv(road_class="A", turbulence_intensity=0.05)
    core = env.core
    for a in (core.plant.x, core.plant.y, core.aero.loads_cg, core.aero.wake.bank._x,
              core.aero.turbulence.bank._noise, core.road._z, core.t, core.s):  # fmt: skip
        assert a.base is core._F and a.flags.c_contiguous
    assert core.steps.base is core._I


def test_a_pickled_env_steps_on_bitwise_like_the_original():
    import pickle

    from aerohandling.envs.lane_keep import LaneKeepEnv

    env = LaneKeepEnv(**CAMPAIGN)
    env.reset(seed=3)
    for _ in range(21):  # mid noise block
        env.step(np.full(1, 0.1, np.float32))
    twin = pickle.loads(pickle.dumps(env))
    assert twin.core.plant.x.base is twin.core._F  # one shared buffer again
    for k in range(40):
        a = np.full(1, 0.1 * np.sin(k), np.float32)
        o1, r1, *_, i1 = env.step(a)
        o2, r2, *_, i2 = twin.step(a)
        assert np.array_equal(o1, o2) and r1 == r2 and np.array_equal(i1["state"], i2["state"])
