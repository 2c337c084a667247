"""Vehicle-test nulls WITH the env plant's body roll, which the identifier's single track lacks.

The independent benchmark (``bench_identification.py --independent``) stiffens the plant's
roll (``independent.ROLL_STIFF_FACTOR``) so that its nulls are null for the identifier's base
model. This script measures what the missing roll degree of freedom costs: the same null
seeds as the benchmark's vehicle nulls, the roll left as drawn (0.02-0.04 rad/s roll-rate
rms), identified with ``single_track``; it counts the nulls that add any effect and which.

    python benchmarks/bench_vehicle_roll_nulls.py [--nulls 20] [--workers 2]

Records section ``vehicle_roll_nulls`` of ``benchmarks/results/identification.json``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from _results import IDENTIFICATION, record


def _one(seed: int) -> tuple[int, list[str], float]:
    from aerohandling.identification import identify
    from aerohandling.identification.independent import vehicle_case

    c = vehicle_case(None, seed, body_roll=True)
    t0 = time.perf_counter()
    rep = identify(c.bundle, c.model).report
    return seed, [s["effect"] for s in rep["steps"]], time.perf_counter() - t0


def main() -> None:
    from aerohandling.identification.bench_independent import SEED0, VT, upper_bound

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nulls", type=int, default=20)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    if args.nulls < 1:
        raise SystemExit(f"--nulls must be >= 1, got {args.nulls}")
    load0 = os.getloadavg()
    seeds = [SEED0[VT] + i for i in range(args.nulls)]
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(_one, seeds))
    added = [r for r in rows if r[1]]
    count = Counter(e for r in rows for e in set(r[1]))
    figures = {
        "nulls": len(rows),
        "adding_any_effect": len(added),
        "upper95_if_clean": upper_bound(0, len(rows)),
        "effects": dict(sorted(count.items())),
        "per_null": [{"seed": s, "steps": st, "identify_s": t} for s, st, t in rows],
    }
    record("vehicle_roll_nulls", figures, load0, path=IDENTIFICATION)
    print(f"vehicle nulls with body roll: {len(added)} of {len(rows)} add an effect")
    for e, k in count.most_common():
        print(f"  {e}: {k}")


if __name__ == "__main__":
    main()
