"""Learned driver vs MPC: SDLP over the same seeds, 60 s each, through
``aerohandling.drivers.rollout``.

Both drivers drive ``LaneKeepEnv`` (120 km/h, straight lane, wake fluctuations of the
configuration, Magic Formula tyres) from the same seeds (common random numbers: the same
seed gives the same aero disturbance to both). The learned driver sees only the observation;
the MPC is privileged (state, lane preview) with its default Kalman disturbance observer.
Printed per configuration: mean SDLP over the seeds (population std of y over each 60 s run,
also 2 Hz point-sampled), the ratio learned / MPC (target <= 1.25 on baseline), the largest
|y|, steering-wheel rate RMS and steering torque RMS, and runs that left the lane.

Run: python benchmarks/bench_learned_driver.py [--policy PATH] [--seeds 10]
     [--configurations baseline,combi_lamp_vg] [--json OUT.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--policy", default=None, help="policy .zip (default: the shipped one)")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--configurations", default="baseline,combi_lamp_vg")
    ap.add_argument("--no-mpc", action="store_true", help="learned driver only")
    ap.add_argument("--json", default=None, help="write the per-seed figures here")
    args = ap.parse_args()
    import torch as th

    th.set_num_threads(1)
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
    print("(rate rms: steering-wheel rate, rad/s; T rms: steering-wheel torque, N m)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
