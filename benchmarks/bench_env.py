"""Environment throughput, like for like against highway-env's ``lane-keeping-v0``.

Both environments are built with ``gymnasium.make`` (the same wrapper stack: TimeLimit,
OrderEnforcing, PassiveEnvChecker), stepped the same number of times with the same action
source (the same precomputed uniform actions, and ``action_space.sample()``), reset whenever
an episode ends, in interleaved repeats (one run of each peer per repeat) so machine load hits
both alike; medians. Figures: us per step, steps/s, the ratio to highway-env, and per simulated
second (our step is 0.01 s, theirs 1/simulation_frequency = 0.1 s: simulated seconds per wall
second and that ratio). Rows: the bare default env, the campaign's setup (privileged info,
ISO 8608 road class A, wake fluctuations on: what ``aerohandling evaluate`` runs), and the
vector env at N = 1024 with linear (exact ZOH) and Magic Formula (RK4) tyres, with the serial
and the parallel kernel each and the one ``use_parallel`` picks.

Targets (issue 16): campaign setup <= 30 us/step, >= 10x highway-env like for like;
N = 1024 >= 5 M vehicle-steps/s linear, >= 1 M MF.

Run: python benchmarks/bench_env.py [--repeats 7] [--no-record] [--vector-only]   (alone on
the machine); records section ``env`` of benchmarks/results/performance.json (not with
``--vector-only``, which prints the vector rows only, with the car resets per step they
include: a reset runs in Python, ~0.25 ms per car).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import record  # noqa: E402

import aerohandling.envs  # noqa: E402,F401  (registers aerohandling/LaneKeep-v0)
from aerohandling.envs import lane_keep  # noqa: E402
from aerohandling.envs.vector import LaneKeepVectorEnv  # noqa: E402

OUR_DT = 0.01  # s per step
CAMPAIGN = {"privileged_info": True, "road_class": "A", "configuration": "baseline"}
ACTION_AMPLITUDE = 0.05  # the precomputed uniform actions: small, so neither car leaves its lane


def _make(peer: str, **opts):
    if peer == "highway-env":
        import highway_env  # noqa: F401

        return gym.make("lane-keeping-v0")
    return gym.make("aerohandling/LaneKeep-v0", **opts)


def _runner(env, steps: int, source: str):
    """A closure stepping ``env`` ``steps`` times (resetting at episode ends); returns the
    number of resets it made."""
    rng = np.random.default_rng(0)
    acts = rng.uniform(-ACTION_AMPLITUDE, ACTION_AMPLITUDE, (steps, 1)).astype(np.float32)
    env.reset(seed=0)
    env.action_space.seed(0)

    def run() -> int:
        env.reset(seed=0)
        resets = 0
        sample = env.action_space.sample
        step = env.step
        for k in range(steps):
            a = acts[k] if source == "precomputed" else sample()
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                env.reset()
                resets += 1
        return resets

    return run


def single_rows(steps: int, hw_steps: int, repeats: int) -> dict[str, dict]:
    """us/step of each peer and action source, interleaved repeats, medians."""
    peers = {"bare": {}, "campaign": CAMPAIGN}
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            hw = _make("highway-env")
            hw_dt = 1.0 / hw.unwrapped.config["simulation_frequency"]
        except ImportError:
            hw, hw_dt = None, None
        for source in ("precomputed", "sample"):
            runs = {name: (_runner(_make("ours", **o), steps, source), steps)
                    for name, o in peers.items()}  # fmt: skip
            if hw is not None:
                runs["highway-env"] = (_runner(hw, hw_steps, source), hw_steps)
            times: dict[str, list[float]] = {k: [] for k in runs}
            resets: dict[str, int] = {}
            for _ in range(repeats):
                for name, (run, n) in runs.items():
                    t0 = time.perf_counter()
                    resets[name] = run()
                    times[name].append((time.perf_counter() - t0) / n)
            for name, ts in times.items():
                us = float(np.median(ts)) * 1e6
                dt = hw_dt if name == "highway-env" else OUR_DT
                out[f"{name}/{source}"] = {
                    "us_per_step": us, "steps_per_s": 1e6 / us,
                    "sim_s_per_wall_s": dt * 1e6 / us, "dt_s": dt,
                    "resets_per_run": resets[name],
                    "steps_per_run": runs[name][1],
                }  # fmt: skip
    return out


def lane_hold(obs: np.ndarray) -> np.ndarray:
    """Steering-wheel rate actions (N, 1) that keep every car in its lane: a proportional
    wheel-angle target from the offset and heading (obs columns 0, 1, 4), in numpy; costs
    about 10 us per step for 1024 cars, inside the timed loop."""
    target = -0.3 * obs[:, 0] - 6.0 * obs[:, 1]
    return np.clip(2.0 * (target - obs[:, 4]), -1.0, 1.0)[:, None].astype(np.float32)


def vector_rate(
    n: int,
    steps: int,
    repeats: int,
    kernel: str | None,
    resets: list | None = None,
    hold: bool = False,
    **opts,
) -> float:
    """Vehicle-steps/s of the vector env; ``kernel``: force 'serial' or 'parallel' (None: as
    ``use_parallel`` picks); ``resets`` (a list) gets the car resets per step of the runs;
    ``hold``: actions from :func:`lane_hold` (cars stay in the lane, no resets) instead of
    constant uniform ones (cars leave the lane and reset, ~0.3-0.5 ms each in Python)."""
    saved = lane_keep._use_parallel
    if kernel is not None:
        lane_keep._use_parallel = lambda _n, _light=False: kernel == "parallel"
    try:
        venv = LaneKeepVectorEnv(n, max_episode_steps=10**9, **opts)
        obs, _ = venv.reset(seed=0)
        a = np.random.default_rng(0).uniform(-0.02, 0.02, (n, 1)).astype(np.float32)
        obs = venv.step(lane_hold(obs) if hold else a)[0]
        ts, done = [], 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                obs, _, term, trunc, _ = venv.step(lane_hold(obs) if hold else a)
                done += int(np.count_nonzero(term | trunc))
            ts.append(time.perf_counter() - t0)
        if resets is not None:
            resets.append(done / (steps * repeats))
    finally:
        lane_keep._use_parallel = saved
    return n * steps / float(np.median(ts))


def vector_rows(repeats: int) -> dict[str, float]:
    """The N = 1024 rows (M vehicle-steps/s), printed."""
    vec, resets = {}, {}
    for tyres, steps in (("linear", 100), ("magic_formula", 30)):
        for kernel in ("serial", "parallel", None):
            for hold in (False, True):
                per_step: list[float] = []
                rate = vector_rate(1024, steps, repeats, kernel, per_step, hold, tyre_model=tyres)
                key = f"{tyres}/{kernel or 'default'}" + ("/held" if hold else "")
                vec[key] = rate / 1e6
                resets[key] = per_step[0]
    print("vector env N = 1024, M vehicle-steps/s (targets: linear >= 5, MF >= 1)")
    for key, val in vec.items():
        print(f"  {key:<28} {val:8.2f}   ({resets[key]:.2f} car resets per step)")
    return {"rates": vec, "resets_per_step": resets}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=3000, help="steps per run of our env")
    ap.add_argument("--hw-steps", type=int, default=300, help="steps per run of highway-env")
    ap.add_argument("--no-record", action="store_true", help="print only")
    ap.add_argument("--vector-only", action="store_true", help="only the vector rows (print)")
    args = ap.parse_args()
    load_start = os.getloadavg()
    r = args.repeats
    if args.vector_only:
        vector_rows(r)
        print(f"load average at start / end: {load_start[0]:.2f} / {os.getloadavg()[0]:.2f}")
        return
    single = single_rows(args.steps, args.hw_steps, r)
    print(f"load average at start: {load_start[0]:.2f}")
    print(f"{'single env via gymnasium.make':<34} {'source':<12} {'us/step':>9} {'steps/s':>9} "
          f"{'x hw':>6} {'sim s/s':>8} {'x hw':>6} {'resets':>6}")  # fmt: skip
    figures: dict[str, object] = {"single": single}
    for key, row in single.items():
        name, source = key.split("/")
        peer = single.get(f"highway-env/{source}")
        if peer is not None:
            row["ratio_steps"] = peer["us_per_step"] / row["us_per_step"]
            row["ratio_sim_time"] = row["sim_s_per_wall_s"] / peer["sim_s_per_wall_s"]
        print(f"{name:<34} {source:<12} {row['us_per_step']:9.1f} {row['steps_per_s']:9.0f} "
              f"{row.get('ratio_steps', float('nan')):6.2f} {row['sim_s_per_wall_s']:8.1f} "
              f"{row.get('ratio_sim_time', float('nan')):6.2f} "
              f"{row['resets_per_run']:>6}")  # fmt: skip
    vec = vector_rows(r)
    figures["vector_n1024_M_vehicle_steps_per_s"] = vec["rates"]
    figures["vector_n1024_resets_per_step"] = vec["resets_per_step"]
    figures["use_parallel_1024"] = {
        "linear": bool(lane_keep._use_parallel(1024, True)),
        "magic_formula": bool(lane_keep._use_parallel(1024)),
    }
    if not args.no_record:
        print("recorded", record("env", figures, load_start))


if __name__ == "__main__":
    main()
