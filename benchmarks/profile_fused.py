"""Where the fused N-car step spends its time, per block (ns per car and step).

Times the fused kernel (``envs/fused.py``) of a ``LaneKeepVectorEnv(n)`` with blocks switched
off in its header (wake, lateral aero), the plant kernel alone, the wake-noise refill (every
16 steps, Python side, amortised per step), one car reset, and ``venv.step`` itself, in
interleaved repeats (medians); the full serial kernel is the reference each row is a share
of. Prints only (nothing recorded): the figures behind the "floor" of the N = 1024 rows of
``bench_env.py``.

Run: python benchmarks/profile_fused.py [--n 1024] [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from aerohandling.aero_models.fluctuation import _refill
from aerohandling.envs import fused, lane_keep
from aerohandling.envs.vector import LaneKeepVectorEnv
from aerohandling.vehicle import plant as pl


def profile(n: int, tyres: str, repeats: int) -> dict[str, float]:
    """ns per car and step of each part (see the module docstring)."""
    venv = LaneKeepVectorEnv(n, max_episode_steps=10**9, tyre_model=tyres)
    venv.reset(seed=0)
    core = venv.core
    a32 = np.random.default_rng(0).uniform(-0.02, 0.02, (n, 1)).astype(np.float32)
    act = a32.astype(np.float64)
    F, C, I, obs, flags = core._F, core._C, core._I, core._obs, core._flags
    F0, I0 = F.copy(), I.copy()  # each run starts here (no car drifts off or terminates)
    inner = 30 if tyres == "linear" else 5

    def kernel(k, wake=None, lat=None):
        def run():
            saved = int(I[fused.H_HAS_WAKE]), int(I[fused.H_HAS_LAT])
            I[fused.H_HAS_WAKE] = saved[0] if wake is None else wake
            I[fused.H_HAS_LAT] = saved[1] if lat is None else lat
            F[:] = F0
            I[fused.N_HEADER :] = I0[fused.N_HEADER :]
            for _ in range(inner):
                while st := k(F, C, I, obs, flags, act):
                    core._rare_work(st)
            I[fused.H_HAS_WAKE], I[fused.H_HAS_LAT] = saved

        return run

    x0, u, y, p = core.plant.x.copy(), core._u.copy(), core.plant.y.copy(), core.plant.p.copy()
    x = x0.copy()
    if tyres == "linear":
        ad, bd, cc, dd, y0 = core.plant._zoh

        def plant():
            x[:] = x0
            for _ in range(inner):
                pl._step_zoh_serial(x, u, ad, bd, cc, dd, y0, y)
    else:

        def plant():
            x[:] = x0
            for _ in range(inner):
                pl._step_rk4_serial(x, u, p, core.plant.options.dt, core.plant.options.substeps, y)

    bank = core._banks()[0]
    nb = int(I[fused.H_WNB])

    def refill():
        _refill(bank._rngs, bank._noise)

    cars, seeds = np.array([n // 2]), np.array([7])

    def reset():
        core.reset_cars(cars, seeds)

    saved = lane_keep._use_parallel
    lane_keep._use_parallel = lambda _n, _light=False: False
    shell = LaneKeepVectorEnv(n, max_episode_steps=10**9, tyre_model=tyres)
    shell.reset(seed=0)  # as bench_env.py's vector rows: cars reset as they leave the lane
    resets = [0, 0]

    def vstep():
        for _ in range(inner):
            _, _, term, trunc, _ = shell.step(a32)
            resets[0] += int(np.count_nonzero(term | trunc))
            resets[1] += 1

    rows = {
        "kernel, serial (reference)": (kernel(fused.step_serial), inner),
        "kernel, parallel": (kernel(fused.step_parallel), inner),
        "kernel, wake off": (kernel(fused.step_serial, wake=0), inner),
        "kernel, wake and lateral aero off": (kernel(fused.step_serial, wake=0, lat=0), inner),
        "plant kernel alone": (plant, inner),
        "wake noise refill (per step)": (refill, nb),
        "one car reset (us per reset)": (reset, 1e3 / n),
        "venv.step, serial (with resets)": (vstep, inner),
    }
    try:
        times: dict[str, list[float]] = {k: [] for k in rows}
        for f, _ in rows.values():
            f()
        for _ in range(repeats):
            for k, (f, per) in rows.items():
                t0 = time.perf_counter()
                f()
                times[k].append((time.perf_counter() - t0) / per / n * 1e9)
    finally:
        lane_keep._use_parallel = saved
    out = {k: float(np.median(v)) for k, v in times.items()}
    out["car resets per venv.step"] = resets[0] / max(resets[1], 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    for tyres in ("linear", "magic_formula"):
        r = profile(args.n, tyres, args.repeats)
        ref = r["kernel, serial (reference)"]
        print(f"N = {args.n}, {tyres} tyres: ns per car and step (share of the serial kernel)")
        for k, v in r.items():
            share = "" if k.startswith(("one car", "car resets")) else f"  ({v / ref:5.2f})"
            print(f"  {k:<36} {v:9.2f}{share}")
    print(f"load average at start / end: {load:.2f} / {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
