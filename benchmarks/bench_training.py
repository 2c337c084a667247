"""PPO training throughput (env-steps/s): our batched env vs highway-env, same run.

Measured, each by timing ``model.learn`` alone (construction and the first JIT excluded), with
stable-baselines3 PPO, MlpPolicy 64x64 tanh, the project's PPO hyperparameters (n_steps 256,
batch 2048 capped at the rollout, 10 epochs), torch on 1 thread:

- ``ours N=4``: ``LaneKeepVectorEnv`` (4 cars, one plant batch) through ``SB3VecEnv``, reward
  shaping and the policy's observation scaler, i.e. ``aerohandling.drivers.training`` as ``train``
  uses it;
- ``ours N=32``: the same at the shipped policy's N (``docs/learned_driver.md``);
- ``highway-env N=4``: ``lane-keeping-v0`` (Dict observation flattened), 4 copies in SB3's
  ``DummyVecEnv`` (``make_vec_env``), if highway-env is installed. domain.md quotes 3.4k
  env-steps/s for highway-env + SB3 PPO with 4 envs.

An env-step is one car advanced one control period: 0.01 s for ours, 0.1 s for highway-env
(10 Hz), so simulated seconds per wall second are printed as well.

Run: python benchmarks/bench_training.py [--steps 200000] [--highway-steps 20000]
(on an otherwise idle machine; other processes on the 2 cores halve these figures)
"""

from __future__ import annotations

import argparse
import time
import warnings


def _ppo_kwargs(n_envs: int) -> dict:
    import torch as th

    from aerohandling.drivers.training import PPO_DEFAULTS

    hp = dict(PPO_DEFAULTS)
    hp["batch_size"] = min(hp["batch_size"], hp["n_steps"] * n_envs)
    return {**hp, "policy_kwargs": {"net_arch": [64, 64], "activation_fn": th.nn.Tanh}}


def _time_learn(model, steps: int) -> float:
    model.learn(model.n_steps * model.n_envs)  # warm-up: JIT, allocations
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return time.perf_counter() - t0


def ours(n_envs: int, steps: int) -> float:
    from stable_baselines3 import PPO

    from aerohandling.drivers.rl_components import make_vec_env
    from aerohandling.drivers.training import (
        DEFAULT_ENV_OPTIONS,
        RewardShaping,
        TrainConfig,
        _build_model,
    )

    cfg = TrainConfig(n_envs=n_envs)
    env = make_vec_env(n_envs, 0, DEFAULT_ENV_OPTIONS, RewardShaping())
    model = _build_model(cfg, env, dict(DEFAULT_ENV_OPTIONS), None)
    assert isinstance(model, PPO)
    wall = _time_learn(model, steps)
    return (model.num_timesteps - model.n_steps * n_envs) / wall


def highway(n_envs: int, steps: int) -> float | None:
    try:
        import highway_env  # noqa: F401
    except ImportError:
        return None
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    def make():
        return gym.wrappers.FlattenObservation(gym.make("lane-keeping-v0"))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = make_vec_env(make, n_envs=n_envs, seed=0)
        model = PPO("MlpPolicy", env, seed=0, device="cpu", **_ppo_kwargs(n_envs))
        wall = _time_learn(model, steps)
    return (model.num_timesteps - model.n_steps * n_envs) / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=200_000, help="env-steps timed, ours")
    ap.add_argument("--highway-steps", type=int, default=20_000, help="env-steps, highway-env")
    args = ap.parse_args()
    import torch as th

    th.set_num_threads(1)
    rows = [
        ("ours N=4", ours(4, args.steps // 4), 0.01),
        ("ours N=32", ours(32, args.steps), 0.01),
        ("highway-env N=4", highway(4, args.highway_steps), 0.1),
    ]
    print("PPO training throughput (SB3 2.x, torch 1 thread, MlpPolicy 64x64, n_steps 256)")
    print(f"{'env':<18} {'env-steps/s':>12} {'sim-s/s':>9}")
    for name, rate, dt in rows:
        if rate is None:
            print(f"{name:<18} {'(highway-env not installed)':>22}")
            continue
        print(f"{name:<18} {rate:12.0f} {rate * dt:9.1f}")
    hw = rows[2][1]
    if hw:
        for name, rate, _ in rows[:2]:
            print(
                f"ratio {name} / highway-env N=4: {rate / hw:.1f}x env-steps/s, "
                f"{rate * 0.01 / (hw * 0.1):.2f}x simulated time"
            )
        print("(domain.md: highway-env + SB3 PPO, 4 envs, 3.4k env-steps/s)")


if __name__ == "__main__":
    main()
