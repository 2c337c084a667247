"""Environment throughput with observations and rewards, peers measured in the same run.

Targets (issue "Gymnasium environments"): single env full step >= 20 k steps/s, with
highway-env's ``lane-keeping-v0`` measured beside it when installed (about 6 k steps/s here),
ratio printed; batched env at N = 1024 >= 2 M vehicle-steps/s.

Run: python benchmarks/bench_env.py [--repeats 5]   (on an otherwise idle machine)
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.envs.vector import LaneKeepVectorEnv


def _median(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def single_rate(steps: int, repeats: int, wrapped: bool, **opts) -> float:
    if wrapped:
        import gymnasium as gym

        import aerohandling.envs  # noqa: F401

        env = gym.make("aerohandling/LaneKeep-v0", max_episode_steps=10**9, **opts)
    else:
        env = LaneKeepEnv(**opts)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.02, 0.02, size=(steps, 1)).astype(np.float32)

    def run():
        env.reset(seed=0)
        for k in range(steps):
            env.step(acts[k])

    return steps / _median(run, repeats)


def vector_rate(n: int, steps: int, repeats: int, **opts) -> float:
    venv = LaneKeepVectorEnv(n, max_episode_steps=10**9, **opts)
    venv.reset(seed=0)
    a = np.zeros((n, 1))
    venv.step(a)

    def run():
        for _ in range(steps):
            venv.step(a)

    return n * steps / _median(run, repeats)


def highway_env_rate(steps: int, repeats: int) -> float | None:
    try:
        import gymnasium as gym
        import highway_env  # noqa: F401
    except ImportError:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make("lane-keeping-v0")
        env.reset(seed=0)

        def run():
            env.reset(seed=0)
            for _ in range(steps):
                _, _, term, trunc, _ = env.step(env.action_space.sample())
                if term or trunc:
                    env.reset()

        return steps / _median(run, repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    r = ap.parse_args().repeats
    rows = [
        ("single env (LaneKeepEnv), steps/s", single_rate(3000, r, False), ">= 20k"),
        ("single env via gymnasium.make (+checker/TimeLimit), steps/s",
         single_rate(3000, r, True), ""),
        ("single env, linear tyres (exact ZOH), steps/s",
         single_rate(3000, r, False, tyre_model="linear"), ""),
    ]  # fmt: skip
    hw = highway_env_rate(1000, r)
    if hw is not None:
        rows.append(("highway-env lane-keeping-v0 (random actions), steps/s", hw, "peer"))
    rows.append(("vector env N=1024, linear tyres (ZOH), M vehicle-steps/s",
                 vector_rate(1024, 100, r, tyre_model="linear") / 1e6, ">= 2"))  # fmt: skip
    rows.append(("vector env N=1024, MF tyres (RK4), M vehicle-steps/s",
                 vector_rate(1024, 30, r) / 1e6, ""))  # fmt: skip
    print(f"{'figure':<64} {'value':>12}  target")
    for name, val, tgt in rows:
        print(f"{name:<64} {val:12.3f}  {tgt}")
    if hw is not None:
        print(f"ratio single env / highway-env: {rows[0][1] / hw:.2f}")


if __name__ == "__main__":
    main()
