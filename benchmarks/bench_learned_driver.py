"""Learned driver: inference cost and parity against SB3, then SDLP vs the MPC over the same
seeds, 60 s each, through ``aerohandling.drivers.rollout``.

Inference (first table): real observations of the campaign env (privileged info off, 120
km/h, road class A; 16 cars recovering from 0.3 m std offsets on the straight) fed, in
alternating repeats, to ``LearnedDriver.act`` (compiled kernel, the default), to SB3's
``policy.predict(obs, deterministic=True)`` (the reference) and to ``LearnedDriver(backend=
'torch').act``; median and p99 us per call, the ratio SB3 / ours; ``act_batch`` per car at
N = 1024; parity: the largest |action difference| against SB3 over all the observations
(target <= 1e-6) and against the float64 network. Target (issue 16): <= 30 us per step.

Both drivers drive ``LaneKeepEnv`` (120 km/h, straight lane, wake fluctuations of the
configuration, Magic Formula tyres) from the same seeds (common random numbers: the same
seed gives the same aero disturbance to both). The learned driver sees only the observation;
the MPC is privileged (state, lane preview) with its default Kalman disturbance observer.
Printed per configuration: mean SDLP over the seeds (population std of y over each 60 s run,
also 2 Hz point-sampled), the ratio learned / MPC (target <= 1.25 on baseline), the largest
|y|, steering-wheel rate RMS and steering torque RMS, and runs that left the lane.

Run: python benchmarks/bench_learned_driver.py [--policy PATH] [--seeds 10]
     [--configurations baseline,combi_lamp_vg] [--json OUT.json] [--timing-only]
     [--repeats 5] [--no-record]
Records section ``learned_driver`` of benchmarks/results/performance.json.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from _results import record  # noqa: E402

from aerohandling.core.files import atomic_write_text  # noqa: E402
from aerohandling.drivers.learned import LearnedDriver  # noqa: E402
from aerohandling.drivers.rollout import rollout  # noqa: E402
from aerohandling.evaluation.metrics import sdlp  # noqa: E402


def drive(make_driver, configuration: str, seeds, duration: float) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {
        k: []
        for k in ("sdlp", "sdlp_2hz", "max_y", "rate_rms", "torque_rms", "completed", "wall_s")
    }
    for seed in seeds:
        t0 = time.perf_counter()
        r = rollout(make_driver(), int(seed), duration, configuration=configuration)
        out["wall_s"].append(time.perf_counter() - t0)
        out["sdlp"].append(sdlp(r["y"], r.fs))
        out["sdlp_2hz"].append(sdlp(r["y"], r.fs, resample_hz=2.0))
        out["max_y"].append(float(np.abs(r["y"]).max()))
        out["rate_rms"].append(float(np.sqrt(np.mean(r["steer_rate"] ** 2))))
        out["torque_rms"].append(float(np.sqrt(np.mean(r["T_sw"] ** 2))))
        out["completed"].append(float(r.completed))
    return out


def observations(driver: LearnedDriver, cars: int = 16, steps: int = 250) -> np.ndarray:
    from aerohandling.envs.vector import LaneKeepVectorEnv

    env = LaneKeepVectorEnv(num_envs=cars, speed_kmh=120.0, road_class="A",
                            initial_offset_std=0.3, initial_heading_std=0.01)  # fmt: skip
    obs, _ = env.reset(seed=list(range(cars)))
    rec = []
    for _ in range(steps):
        rec.append(obs.copy())
        obs, *_ = env.step(driver.act_batch(obs))
    return np.concatenate(rec).astype(np.float32)


def _time_calls(fn, obs: np.ndarray) -> np.ndarray:
    t = np.empty(len(obs))
    for k, o in enumerate(obs):
        t0 = time.perf_counter()
        fn(o)
        t[k] = time.perf_counter() - t0
    return t * 1e6


def inference(policy_path, repeats: int) -> dict:
    import copy

    import torch as th

    ours = LearnedDriver(policy_path)
    torch_drv = LearnedDriver(policy_path, backend="torch")
    obs = observations(ours)
    info: dict = {}
    pol = ours.policy
    calls = {
        "act (compiled kernel)": lambda o: ours.act(o, info),
        "SB3 predict (reference)": lambda o: pol.predict(o, deterministic=True),
        "act, backend='torch'": lambda o: torch_drv.act(o, info),
    }
    sub = obs[:: max(1, len(obs) // 1000)]
    times: dict[str, list[np.ndarray]] = {k: [] for k in calls}
    for fn in calls.values():  # warm up
        _time_calls(fn, sub[:50])
    for _ in range(repeats):
        for name, fn in calls.items():
            times[name].append(_time_calls(fn, sub))
    out: dict = {"observations": int(len(obs)), "timed_calls": int(len(sub)) * repeats}
    print(f"LearnedDriver inference ({ours.path.name}, {ours.algo}; {len(sub)} real "
          f"observations x {repeats} repeats, interleaved)")  # fmt: skip
    print(f"{'call':<28}{'median us':>10}{'p99 us':>9}{'SB3 / this':>11}")
    ref_med = float(np.median(np.concatenate(times["SB3 predict (reference)"])))
    for name, ts in times.items():
        t = np.concatenate(ts)
        med, p99 = float(np.median(t)), float(np.percentile(t, 99))
        out[name] = {"median_us": med, "p99_us": p99, "ratio_sb3_over_this": ref_med / med}
        print(f"{name:<28}{med:>10.1f}{p99:>9.1f}{ref_med / med:>10.1f}x")
    big = np.ascontiguousarray(np.resize(obs, (1024, obs.shape[1])))
    ours.act_batch(big)
    tb = []
    for _ in range(repeats * 4):
        t0 = time.perf_counter()
        ours.act_batch(big)
        tb.append(time.perf_counter() - t0)
    per_car = float(np.median(tb)) / 1024 * 1e6
    out["act_batch_per_car_us_n1024"] = per_car
    print(f"{'act_batch, N = 1024, per car':<28}{per_car:>10.2f}")
    a = ours.act_batch(obs)
    ref = np.clip(pol.predict(obs, deterministic=True)[0], -1, 1)
    one = np.concatenate([np.clip(pol.predict(o[None], deterministic=True)[0], -1, 1)
                          for o in obs[::4]])  # fmt: skip
    p64 = copy.deepcopy(pol).double()
    with th.no_grad():
        exact = np.clip(p64._predict(th.as_tensor(obs.astype(np.float64)), True).numpy(), -1, 1)
    err, err_one = np.abs(a - ref), np.abs(a[::4] - one)
    single = np.stack([ours.act(o) for o in obs[:2000]])
    par = {
        "max_abs_vs_sb3_predict_batch": float(err.max()),
        "p999_abs_vs_sb3_predict_batch": float(np.percentile(err, 99.9)),
        "max_abs_vs_sb3_predict_single": float(err_one.max()),
        "sb3_single_vs_batch_max_abs": float(np.abs(one - ref[::4]).max()),
        "max_abs_vs_float64": float(np.abs(a - exact).max()),
        "sb3_max_abs_vs_float64": float(np.abs(ref - exact).max()),
        "batch_rows_bitwise_equal": bool(np.array_equal(single, a[:2000])),
    }
    out["parity"] = par
    print(f"parity over {len(obs)} observations (max |difference| of actions): vs SB3 predict "
          f"{par['max_abs_vs_sb3_predict_batch']:.1e} batched (99.9 % <= "
          f"{par['p999_abs_vs_sb3_predict_batch']:.1e}), "
          f"{par['max_abs_vs_sb3_predict_single']:.1e} one observation per call; SB3 single vs "
          f"batched {par['sb3_single_vs_batch_max_abs']:.1e}; vs the float64 network: ours "
          f"{par['max_abs_vs_float64']:.1e}, SB3 {par['sb3_max_abs_vs_float64']:.1e} "
          f"(target <= 1e-6); act_batch rows bitwise equal to act: "
          f"{par['batch_rows_bitwise_equal']}")  # fmt: skip
    med = out["act (compiled kernel)"]["median_us"]
    print(f"target <= 30 us per step: {'met' if med <= 30 else 'NOT met'} "
          f"(load average {os.getloadavg()[0]:.2f})")  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--policy", default=None, help="policy .zip (default: the shipped one)")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--configurations", default="baseline,combi_lamp_vg")
    ap.add_argument("--no-mpc", action="store_true", help="learned driver only")
    ap.add_argument("--json", default=None, help="write the per-seed figures here")
    ap.add_argument("--timing-only", action="store_true", help="inference table only")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved timing repeats")
    ap.add_argument("--no-record", action="store_true", help="do not write the JSON section")
    args = ap.parse_args()
    import torch as th

    th.set_num_threads(1)
    load_start = os.getloadavg()
    figures: dict = {"inference": inference(args.policy, args.repeats)}
    if args.timing_only:
        if not args.no_record:
            print(f"recorded section 'learned_driver' in "
                  f"{record('learned_driver', figures, load_start)}")  # fmt: skip
        return
    seeds = range(args.seeds)
    policy = LearnedDriver(args.policy)  # loaded once; reset per run
    drivers = {"learned": lambda: policy}
    if not args.no_mpc:
        from aerohandling.drivers.mpc import MPCDriver

        drivers["mpc"] = MPCDriver
    res: dict[str, dict[str, dict[str, list[float]]]] = {}
    for conf in args.configurations.split(","):
        res[conf] = {
            name: drive(make, conf, seeds, args.duration) for name, make in drivers.items()
        }
    print(
        f"SDLP over seeds 0..{args.seeds - 1}, {args.duration:g} s each, 120 km/h "
        f"(policy {policy.path.name})"
    )
    print(
        f"{'configuration':<15} {'driver':<8} {'SDLP mm':>8} {'+-sd':>6} {'2 Hz':>6} "
        f"{'max|y| mm':>9} {'rate rms':>8} {'T rms':>6} {'left':>4} {'s/run':>6}"
    )
    for conf, by in res.items():
        for name, f in by.items():
            s = 1e3 * np.array(f["sdlp"])
            print(
                f"{conf:<15} {name:<8} {s.mean():8.3f} {s.std(ddof=1):6.3f} "
                f"{1e3 * np.mean(f['sdlp_2hz']):6.3f} {1e3 * max(f['max_y']):9.2f} "
                f"{np.mean(f['rate_rms']):8.4f} {np.mean(f['torque_rms']):6.3f} "
                f"{int(len(s) - sum(f['completed'])):4d} {np.mean(f['wall_s']):6.2f}"
            )
        if "mpc" in by:
            ratio = np.mean(by["learned"]["sdlp"]) / np.mean(by["mpc"]["sdlp"])
            print(f"{conf:<15} ratio learned / MPC SDLP: {ratio:.2f} (target <= 1.25)")
            figures.setdefault("sdlp_ratio_learned_over_mpc", {})[conf] = float(ratio)
        figures.setdefault("sdlp_mm", {})[conf] = {
            name: float(1e3 * np.mean(f["sdlp"])) for name, f in by.items()
        }
    print("(rate rms: steering-wheel rate, rad/s; T rms: steering-wheel torque, N m)")
    if args.json:
        atomic_write_text(args.json, json.dumps(res, indent=1))
    if not args.no_record:
        print(f"recorded section 'learned_driver' in "
              f"{record('learned_driver', figures, load_start)}")  # fmt: skip


if __name__ == "__main__":
    main()
