"""Benchmark of the wake-fluctuation and wind generators (prints a table; no assertions).

Run: ``.venv/bin/python benchmarks/bench_aero_fluctuation.py [--repeats 5]``. Figures are
medians over repeats, after a warm-up call (numba compilation excluded).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from aerohandling.aero_models.fluctuation import WakeFluctuationGenerator
from aerohandling.aero_models.lateral import LateralAero, load_lateral_config
from aerohandling.aero_models.wind import DrydenTurbulence


def median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def per_step(step: Callable[[], object], n_steps: int, repeats: int) -> float:
    def run() -> None:
        for _ in range(n_steps):
            step()

    return median_time(run, repeats) / n_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=1000, help="steps per timing of step()")
    args = ap.parse_args()
    rep = args.repeats
    hour = 3600 * 100
    rows: list[tuple[str, str, str]] = []

    for cfg in ("baseline", "combi_lamp_spoiler"):
        for pressures in (True, False):
            tag = f"{cfg}, {'loads+Cp' if pressures else 'loads only'}"
            g = WakeFluctuationGenerator(cfg, dt=0.01, seeds=[0], pressures=pressures)
            t_blk = median_time(lambda g=g: g.generate(n_steps=hour), rep)
            t_chk = median_time(lambda g=g: (g.reset(), g.advance(hour)), rep)
            rows.append((f"1 h at 100 Hz, 1 car, block (lfilter) [{tag}]", f"{t_blk:.3f} s", ""))
            rows.append((f"1 h at 100 Hz, 1 car, streaming chunk [{tag}]", f"{t_chk:.3f} s", ""))

    for cfg, pressures in (("baseline", True), ("baseline", False), ("combi_lamp_spoiler", True)):
        for n in (1, 64, 1024, 4096):
            g = WakeFluctuationGenerator(cfg, dt=0.01, seeds=range(n), pressures=pressures)
            s = per_step(g.step, args.steps, rep)
            tag = f"{cfg}, {'loads+Cp' if pressures else 'loads only'}, {g.bank.n_states} normals"
            rows.append(
                (
                    f"step(), N={n} [{tag}]",
                    f"{s * 1e6:.1f} us/step",
                    f"{n / s / 1e6:.2f} M car-steps/s",
                )
            )

    n = 1024
    t = DrydenTurbulence(33.3, 0.01, seeds=range(n))
    s = per_step(t.step, args.steps, rep)
    rows.append(
        (
            f"Dryden turbulence step(), N={n}",
            f"{s * 1e6:.1f} us/step",
            f"{n / s / 1e6:.2f} M car-steps/s",
        )
    )
    la = LateralAero(load_lateral_config(), n=n)
    z, w = np.zeros(n), np.full(n, -5.0)
    s = per_step(lambda: la.step(z, z, w, 0.01), args.steps, rep)
    rows.append(
        (f"LateralAero step(), N={n}", f"{s * 1e6:.1f} us/step", f"{n / s / 1e6:.2f} M car-steps/s")
    )

    print(
        f"aero fluctuation benchmark ({platform.processor() or platform.machine()}, "
        f"numpy {np.__version__}, medians of {rep})"
    )
    w0 = max(len(r[0]) for r in rows)
    for a, b, c in rows:
        print(f"  {a:<{w0}}  {b:>14}  {c}")


if __name__ == "__main__":
    main()
