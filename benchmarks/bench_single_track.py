"""Cost of one 60 s single-track simulation (``aerohandling.vehicle.single_track.simulate``).

The identification simulates the single track thousands of times per bundle, so its cost per
call matters. Measured: the hatchback's single track (``SingleTrackParams.from_vehicle``) at
20 m/s, a handling-band multisine steering input (0.1-2 Hz), 60 s at 20, 50 and 100 Hz, for
the variants

- ``linear``: linear tyres, no relaxation (2 states);
- ``relaxation``: linear tyres with the slip-angle lag (sigma 0.45 m, 4 states);
- ``mf``: Magic-Formula axle saturation (mu 1), no relaxation;
- ``mf_relaxation``: both;
- ``all``: both, with bank, steering play and a speed slope, speed varying 15-25 m/s;

and, in the same run, the identification's former model (``identification.vehicle.simulate``,
linear input between samples, at least 4 RK4 sub-steps) for ``linear`` and ``relaxation``:
``ratio_old_over_new`` > 1 means the new model is faster. Each figure is the median over
``--repeats`` calls (after one warm-up call, so compile time is not in it), in microseconds,
with the RK4 sub-step count the call chose.

Section ``single_track`` of benchmarks/results/performance.json (``_results.record``):
{``fs<rate>``: {variant: {median_us, n_sub}, ``old_linear_us``, ``old_relaxation_us``,
``ratio_old_over_new_linear``, ``ratio_old_over_new_relaxation``}}, ``duration_s``, ``repeats``.

Run: python benchmarks/bench_single_track.py [--repeats 21] [--no-record]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

RATES = (20.0, 50.0, 100.0)
DURATION = 60.0  # s


def _median_us(fn, repeats: int) -> float:
    fn()  # warm-up (compile / cache load)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out) * 1e6)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--duration", type=float, default=DURATION, help="s of data per call")
    ap.add_argument("--no-record", action="store_true", help="print only")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()

    from aerohandling.identification import vehicle as old
    from aerohandling.vehicle import load_vehicle
    from aerohandling.vehicle.single_track import SingleTrackParams, simulate

    vp = load_vehicle()
    full = SingleTrackParams.from_vehicle(vp)  # MF (mu 1) + relaxation 0.45 m
    variants = {
        "linear": replace(full, mu_f=np.inf, mu_r=np.inf, relaxation_length=0.0),
        "relaxation": replace(full, mu_f=np.inf, mu_r=np.inf),
        "mf": replace(full, relaxation_length=0.0),
        "mf_relaxation": full,
        "all": replace(full, steering_play=0.01, cf_speed_slope=-0.005),
    }
    figures: dict = {"duration_s": args.duration, "repeats": args.repeats}
    rng = np.random.default_rng(0)
    phases = rng.uniform(0, 2 * np.pi, 5)
    for fs in RATES:
        n = int(args.duration * fs)
        t = np.arange(n) / fs
        dsw = sum(
            0.08 * np.sin(2 * np.pi * f * t + ph)
            for f, ph in zip((0.1, 0.3, 0.7, 1.2, 2.0), phases, strict=True)
        )
        v_var = 20.0 + 5.0 * np.sin(2 * np.pi * t / args.duration)
        bank = 0.02 * np.sin(2 * np.pi * 0.05 * t)
        row: dict = {}
        for name, p in variants.items():
            if name == "all":
                args_ = (p, dsw, v_var, fs)
                kw = {"bank": bank}
            else:
                args_, kw = (p, dsw, 20.0, fs), {}

            def call(a=args_, k=kw):
                return simulate(*a, **k)

            row[name] = {"median_us": _median_us(call, args.repeats), "n_sub": call().n_sub}
        d = dsw / full.steering_ratio
        v = np.full(n, 20.0)
        lin = variants["linear"]
        for name, sigma in (("linear", 0.0), ("relaxation", full.relaxation_length)):
            ops = (d, v, fs, lin.cf, lin.cr, lin.a, lin.b, lin.k2, sigma)
            us = _median_us(lambda a=ops: old.simulate(*a), args.repeats)
            row[f"old_{name}_us"] = us
            row[f"ratio_old_over_new_{name}"] = us / row[name]["median_us"]
        figures[f"fs{int(fs)}"] = row
        cells = ", ".join(f"{k} {v['median_us']:.0f} us (n_sub {v['n_sub']})"
                          for k, v in row.items() if isinstance(v, dict))  # fmt: skip
        print(f"{fs:5.0f} Hz, {args.duration:g} s: {cells}")
        print(f"         old linear {row['old_linear_us']:.0f} us "
              f"(x{row['ratio_old_over_new_linear']:.2f} of new), old relaxation "
              f"{row['old_relaxation_us']:.0f} us "
              f"(x{row['ratio_old_over_new_relaxation']:.2f})")  # fmt: skip
    if not args.no_record:
        from _results import record

        print("recorded in", record("single_track", figures, load0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
