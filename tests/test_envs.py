"""Gymnasium lane-keeping environments: API, seeding, batching, physics, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import aerohandling.envs  # noqa: F401  (registers aerohandling/LaneKeep-v0)
from aerohandling.aero_models.coefficients import coefficients_to_loads, loads_about_cg
from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.envs.sb3 import SB3VecEnv
from aerohandling.envs.scenarios import SCENARIOS
from aerohandling.envs.vector import LaneKeepVectorEnv
from aerohandling.vehicle import plant as pl


def _rollout(env, seed, steps, policy=None):
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for k in range(steps):
        a = np.zeros(1, np.float32) if policy is None else policy(obs, k)
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


def _wiggle(obs, k):
    return np.array([0.3 * np.sin(0.05 * k) - 0.5 * obs[0]], np.float32)


@pytest.mark.parametrize("privileged", [False, True])
def test_gymnasium_env_checker_passes(privileged):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("aerohandling/LaneKeep-v0", privileged_info=privileged)
    check_env(env.unwrapped, skip_render_check=True)


def test_sb3_env_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    check_env(LaneKeepEnv(), warn=True)


def test_make_forms_and_registration():
    env = gym.make("aerohandling.envs:aerohandling/LaneKeep-v0", configuration="combi_lamp_vg")
    assert env.spec.max_episode_steps == 6000
    assert env.unwrapped.config.configuration == "combi_lamp_vg"
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)


def test_seeding_reproduces_episodes_exactly():
    a, ra = _rollout(LaneKeepEnv(road_class="B", turbulence_intensity=0.05), 7, 400, _wiggle)
    b, rb = _rollout(LaneKeepEnv(road_class="B", turbulence_intensity=0.05), 7, 400, _wiggle)
    c, _ = _rollout(LaneKeepEnv(road_class="B", turbulence_intensity=0.05), 8, 400, _wiggle)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_a_reused_env_resets_to_exactly_what_a_fresh_one_starts_with():
    """Nothing of a run survives a reset: the outputs at reset (lateral acceleration,
    steering-wheel torque) once took the last run's aero loads and road heights."""
    opts = {"privileged_info": True, "road_class": "A", "turbulence_intensity": 0.05}
    used = LaneKeepEnv(**opts)
    _rollout(used, 3, 200, _wiggle)
    obs, info = used.reset(seed=7)
    fresh_obs, fresh = LaneKeepEnv(**opts).reset(seed=7)
    assert np.array_equal(obs, fresh_obs)
    for key in ("state", "outputs", "aero_loads"):
        assert np.array_equal(info[key], fresh[key]), key
    a, ra = _rollout(used, 7, 100, _wiggle)
    b, rb = _rollout(LaneKeepEnv(**opts), 7, 100, _wiggle)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)


@pytest.mark.parametrize("opts", [{}, {"tyre_model": "linear", "road_class": "A"}])
def test_batched_equals_single_bitwise(opts):
    n, steps, seed = 5, 300, 100
    venv = LaneKeepVectorEnv(n, **opts)
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(steps, n, 1))
    traj = [obs]
    for k in range(steps):
        obs, *_ = venv.step(actions[k])
        traj.append(obs)
    traj = np.array(traj)
    for car in (0, 3):
        env = LaneKeepEnv(**opts)
        o, _ = env.reset(seed=seed + car)
        single = [o]
        for k in range(steps):
            o, *_ = env.step(actions[k, car])
            single.append(o)
        assert np.array_equal(np.array(single), traj[:, car])


def test_vector_env_autoreset_same_step():
    venv = LaneKeepVectorEnv(3, max_episode_steps=50)
    venv.reset(seed=1)
    for _k in range(50):
        obs, rew, term, trunc, infos = venv.step(np.zeros((3, 1)))
    assert trunc.all() and "final_obs" in infos and infos["_final_obs"].all()
    assert np.all(obs[:, 0] == 0.0)  # first observation of the new episode (at the centre)


def test_drift_with_zero_steering_baseline_vs_vg():
    """Hands on the wheel, no correction: the wake pushes the car off the centre line, and the
    combi-lamp VG configuration (lower fluctuations) measurably less, with the same seeds."""
    drift = {}
    for cfg in ("baseline", "combi_lamp_vg"):
        d = []
        for seed in range(6):
            env = LaneKeepEnv(configuration=cfg, lateral_aero=False)
            obs, _ = env.reset(seed=seed)
            ys = []
            for _ in range(1000):  # 10 s, zero steering-wheel rate
                obs, _, term, _, _ = env.step(np.zeros(1, np.float32))
                ys.append(obs[0])
            d.append(np.sqrt(np.mean(np.square(ys))))
        drift[cfg] = np.array(d)
    assert drift["baseline"].mean() > 0.005  # measurable drift (m rms over 10 s)
    assert np.all(drift["combi_lamp_vg"] < drift["baseline"])
    assert drift["combi_lamp_vg"].mean() < 0.8 * drift["baseline"].mean()


def test_no_fluctuations_no_drift():
    env = LaneKeepEnv(wake_fluctuations=False)
    obs, _ = env.reset(seed=0)
    for _ in range(500):
        obs, *_ = env.step(np.zeros(1, np.float32))
    assert abs(obs[0]) < 1e-9


def test_bad_actions():
    env = LaneKeepEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan], np.float32))
    # out-of-bounds actions are clipped to [-1, 1] (documented)
    e1, e2 = LaneKeepEnv(), LaneKeepEnv()
    e1.reset(seed=3)
    e2.reset(seed=3)
    o1, *_ = e1.step(np.array([5.0], np.float32))
    o2, *_ = e2.step(np.array([1.0], np.float32))
    assert np.array_equal(o1, o2)


def test_bad_options():
    with pytest.raises(ValueError, match=r"configuration.*allowed.*combi_lamp_vg"):
        LaneKeepEnv(configuration="big_wing")
    with pytest.raises(ValueError, match=r"scenario.*allowed"):
        LaneKeepEnv(scenario="nurburgring")
    with pytest.raises(ValueError, match=r"speed_kmh"):
        LaneKeepEnv(speed_kmh=-5)
    with pytest.raises(ValueError, match=r"option 'colour': unknown option"):
        LaneKeepEnv(colour="red")
    with pytest.raises(ValueError, match="reset takes no options"):
        LaneKeepEnv().reset(seed=0, options={"x": 1})


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_scenarios_run(scenario):
    env = LaneKeepEnv(scenario=scenario, privileged_info=True)
    obs, info = env.reset(seed=0)
    assert "vehicle_params" in info
    for _k in range(300):
        # a crude preview-following steer so curves and lane changes are followed
        target = 15.0 * 2 * (obs[8] / 20.0**2)  # steering-wheel angle for the 20 m preview
        a = np.clip((target - obs[4]) * 4.0 / 1.5, -1, 1)
        obs, r, term, trunc, info = env.step(np.array([a], np.float32))
        assert np.isfinite(obs).all()
        if term:
            break
    assert info["state"].shape == (pl.N_X,) and info["aero_loads"].shape == (5,)


def test_aero_loads_are_the_coefficient_loads_moved_to_the_cg():
    env = LaneKeepEnv(turbulence_intensity=0.05, privileged_info=True)
    _, info = env.reset(seed=2)
    a = info["vehicle_params"].aero
    for _ in range(20):
        *_, info = env.step(np.array([0.1], np.float32))
    loads = coefficients_to_loads(
        info["aero_coefficients"], env.config.speed, a.air_density.value,
        a.frontal_area.value, a.length.value,
    )  # fmt: skip
    expect = loads_about_cg(loads, a.ref_point_x.value, a.ref_point_z.value)
    assert np.any(expect != 0.0) and np.array_equal(info["aero_loads"][:3], expect)


def test_weave_scenario_steers_itself():
    env = LaneKeepEnv(scenario="weave", privileged_info=True, max_episode_steps=None)
    env.reset(seed=0)
    ay, swa = [], []
    for _ in range(1000):
        obs, *_ = env.step(np.array([1.0], np.float32))  # ignored
        ay.append(obs[3])
        swa.append(obs[4])
    assert max(ay[500:]) == pytest.approx(2.0, rel=0.15)  # ISO 13674-1: ~2 m/s^2 peak
    assert max(swa) > 0 and min(swa) < 0


def test_crosswind_gust_pushes_right():
    env = LaneKeepEnv(scenario="crosswind_gust", wake_fluctuations=False, privileged_info=True)
    env.reset(seed=0)
    fy, y = [], []
    for _ in range(500):  # gust zone: 100-140 m, i.e. 3.0-4.2 s at 120 km/h
        obs, _, term, _, info = env.step(np.zeros(1, np.float32))
        fy.append(info["aero_loads"][0])
        y.append(obs[0])
    assert abs(fy[250]) < 1.0  # before the zone: no side force without fluctuations
    assert min(fy) < -1000.0  # a 20 m/s wind from the left pushes to the right
    assert min(y) < -0.1


def test_render_rgb_array_and_none():
    env = LaneKeepEnv(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.zeros(1, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 0
    assert LaneKeepEnv().render() is None


def test_sb3_adapter_steps_and_resets():
    venv = SB3VecEnv(LaneKeepVectorEnv(4, max_episode_steps=20))
    venv.seed(5)
    obs = venv.reset()
    assert obs.shape == (4, 12)
    for _ in range(20):
        venv.step_async(np.zeros((4, 1)))
        obs, rew, done, infos = venv.step_wait()
    assert done.all() and all("terminal_observation" in i for i in infos)
    assert all(i["TimeLimit.truncated"] for i in infos)
