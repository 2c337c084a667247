"""The learned driver's compiled inference: parity with SB3's ``predict``, batch rows bitwise
equal to single calls, the per-process policy cache and the backend choice."""

from __future__ import annotations

import copy
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch as th

from aerohandling.drivers import base
from aerohandling.drivers import learned as lm
from aerohandling.drivers.learned import DEFAULT_POLICY, LearnedDriver
from aerohandling.envs.vector import LaneKeepVectorEnv


def _observations(driver: LearnedDriver, scenario: str, n_cars: int, steps: int) -> np.ndarray:
    """Real observations: ``n_cars`` cars recovering from random offsets (0.3 m, 10 mrad)
    in ``scenario``, driven by the policy."""
    env = LaneKeepVectorEnv(
        num_envs=n_cars, scenario=scenario, initial_offset_std=0.3, initial_heading_std=0.01
    )
    obs, _ = env.reset(seed=list(range(n_cars)))
    rec = []
    for _ in range(steps):
        rec.append(obs.copy())
        obs, *_ = env.step(driver.act_batch(obs))
    return np.concatenate(rec).astype(np.float32)


@pytest.fixture(scope="module")
def ppo() -> LearnedDriver:
    return LearnedDriver()


@pytest.fixture(scope="module")
def observations(ppo: LearnedDriver) -> np.ndarray:
    obs = np.concatenate(
        [_observations(ppo, "straight", 16, 150), _observations(ppo, "lane_change", 8, 250)]
    )
    assert obs.shape == (4400, 12) and np.isfinite(obs).all()
    return obs


def _sb3_predict(driver: LearnedDriver, obs: np.ndarray) -> np.ndarray:
    a, _ = driver.policy.predict(obs, deterministic=True)
    return np.clip(a, -1.0, 1.0)


def test_shipped_ppo_matches_sb3_predict(ppo: LearnedDriver, observations) -> None:
    assert ppo.backend == "numba"
    ours = ppo.act_batch(observations)
    assert ours.shape == (len(observations), 1) and ours.dtype == np.float32
    ref = _sb3_predict(ppo, observations)
    assert np.ptp(ref) > 0.2  # the set exercises the policy, not one action
    # SB3 does not agree with itself below ~1e-6: one observation per call (as act uses it)
    # and the batch round differently in torch's float32 kernels (measured up to 1.3e-6)
    sub = observations[::10]
    single = np.concatenate([_sb3_predict(ppo, o[None]) for o in sub])
    own = np.abs(single - ref[::10]).max()
    assert 1e-7 < own < 2e-6
    err, err_single = np.abs(ours - ref), np.abs(ours[::10] - single)
    assert np.percentile(err, 99.9) <= 1e-6 and np.percentile(err_single, 99.9) <= 1e-6
    assert err.max() <= 2e-6 and err_single.max() <= 2e-6  # (measured 1.5e-6 at worst)
    # the kernel is no farther from the exact (float64) network than torch's float32 is
    p64 = copy.deepcopy(ppo.policy).double()
    with th.no_grad():
        exact = p64._predict(th.as_tensor(observations.astype(np.float64)), True).numpy()
    exact = np.clip(exact, -1, 1)
    assert np.abs(ours - exact).max() <= np.abs(ref - exact).max()
    # the torch backend is SB3's predict
    torch_drv = LearnedDriver(backend="torch")
    assert torch_drv.backend == "torch"
    # the torch backend batches row by row: each row bitwise its single act (torch's batched
    # kernels round differently, up to ~1e-6), and within 2e-6 of SB3's batched predict
    rows = torch_drv.act_batch(observations[:200])
    np.testing.assert_array_equal(rows, np.stack([torch_drv.act(o) for o in observations[:200]]))
    assert np.abs(rows - ref[:200]).max() <= 2e-6


def test_batch_rows_equal_single_acts_bitwise(ppo: LearnedDriver, observations) -> None:
    sub = observations[::7]
    single = np.stack([ppo.act(o, {}) for o in sub])
    assert single.shape == (len(sub), 1)
    np.testing.assert_array_equal(ppo.act_batch(sub), single)
    # any batch size and order: a row never depends on the others
    perm = np.random.default_rng(0).permutation(len(sub))[:33]
    np.testing.assert_array_equal(ppo.act_batch(sub[perm]), single[perm])
    # deterministic
    np.testing.assert_array_equal(ppo.act_batch(sub), ppo.act_batch(sub.copy()))


def test_sac_and_relu_policies_match_sb3(tmp_path: Path, ppo: LearnedDriver, observations):
    from stable_baselines3 import PPO, SAC

    from aerohandling.drivers.rl_common import observation_scaling
    from aerohandling.drivers.rl_components import ObservationScaler
    from aerohandling.envs.config import make_config
    from aerohandling.envs.lane_keep import LaneKeepEnv

    env, cfg = LaneKeepEnv(), make_config()
    off, scale = observation_scaling(cfg.preview_distances, cfg.speed)
    kw = {
        "features_extractor_class": ObservationScaler,
        "features_extractor_kwargs": {"offset": off, "scale": scale},
        "net_arch": [32, 24],
    }  # untrained weights suffice for parity
    # (copies: SB3 adds its own keys to policy_kwargs)
    SAC("MlpPolicy", env, policy_kwargs=dict(kw), seed=0, device="cpu", buffer_size=10).save(
        tmp_path / "sac.zip"
    )
    relu = {**kw, "activation_fn": th.nn.ReLU}
    PPO("MlpPolicy", env, policy_kwargs=relu, seed=1, device="cpu", n_steps=64).save(
        tmp_path / "ppo_relu.zip"
    )
    obs = observations[::4]
    for name, algo in (("sac.zip", "sac"), ("ppo_relu.zip", "ppo")):
        drv = LearnedDriver(tmp_path / name)
        assert (drv.algo, drv.backend) == (algo, "numba")
        ours, ref = drv.act_batch(obs), _sb3_predict(drv, obs)
        assert np.ptp(ref) > 0.01, name  # not a constant
        # (untrained nets are smoother than the shipped one: measured <= 1.7e-7)
        assert np.abs(ours - ref).max() <= 1e-6, name
        np.testing.assert_array_equal(np.stack([drv.act(o) for o in obs[:200]]), ours[:200])


def test_unsupported_actor_falls_back_to_torch(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from aerohandling.envs.lane_keep import LaneKeepEnv

    PPO("MlpPolicy", LaneKeepEnv(), use_sde=True, seed=0, device="cpu", n_steps=64).save(
        tmp_path / "sde.zip"
    )
    drv = LearnedDriver(tmp_path / "sde.zip")
    assert drv.backend == "torch"
    with pytest.raises(ValueError, match=r"backend 'numba' does not replicate .*Noise"):
        LearnedDriver(tmp_path / "sde.zip", backend="numba")
    with pytest.raises(ValueError, match=r"backend must be one of \['auto', 'numba', 'torch'\]"):
        LearnedDriver(backend="onnx")


def test_policy_file_loaded_once_per_process(tmp_path: Path) -> None:
    a, b = LearnedDriver(), LearnedDriver(name="other")
    assert a.policy is b.policy and a.net is b.net and b.name == "other"
    a.meta["x"] = 1  # per-driver copy of the metadata
    assert "x" not in b.meta
    p = tmp_path / "copy.zip"
    shutil.copyfile(DEFAULT_POLICY, p)
    c = LearnedDriver(p)
    assert LearnedDriver(p).policy is c.policy
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # a rewritten file is re-read
    d = LearnedDriver(p)
    assert d.policy is not c.policy
    np.testing.assert_array_equal(d.net.p64, c.net.p64)
    n = len(lm._CACHE)
    with pytest.raises(FileNotFoundError):
        LearnedDriver(tmp_path / "missing.zip")
    assert len(lm._CACHE) == n  # failures are not cached


def test_batch_protocol_and_errors(ppo: LearnedDriver, observations) -> None:
    proto = getattr(base, "BatchDriver", None)  # defined by the batch campaign runner
    if proto is not None:
        assert isinstance(ppo, proto)
    env = LaneKeepVectorEnv(num_envs=2)
    env.reset(seed=[0, 1])
    infos = [env.core.info(i, False, at_reset=True) for i in range(2)]
    ppo.reset_batch(infos, [0, 1])
    with pytest.raises(ValueError, match="2 infos but 3 seeds"):
        ppo.reset_batch(infos, [0, 1, 2])
    bad = observations[:5].copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite observation of car 3: \[.*nan"):
        ppo.act_batch(bad)
    with pytest.raises(ValueError, match="non-finite observation"):
        ppo.act(bad[3])
    with pytest.raises(ValueError, match=r"observation of shape \(5, 11\), the policy expects"):
        ppo.act_batch(observations[:5, :11])
