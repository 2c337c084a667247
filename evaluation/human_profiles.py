"""Measured figures of the human driver models (``docs/human_drivers.md``).

Every model x profile x configuration driven over the same seeds, with SDLP and steering
reversal rates. Run: ``python -m aerohandling.evaluation.human_profiles [seeds] [duration]``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aerohandling.drivers.human import HUMAN_MODELS, make_human_driver, profile_names
from aerohandling.drivers.rollout import rollout
from aerohandling.evaluation.metrics import get_metric

PROFILE_ORDER = ("expert", "attentive", "average", "relaxed", "distracted")


def _ordered_profiles() -> list[str]:
    names = profile_names()
    return [p for p in PROFILE_ORDER if p in names] + [p for p in names if p not in PROFILE_ORDER]


REPORTED_METRICS = ("sdlp", "steering_reversal_rate", "steering_reversal_rate_2hz")
"""Metrics of :func:`measure_profiles`: SDLP (m), reversal rates (1/min) at 1 deg gap / 0.6 Hz
and 0.1 deg gap / 2 Hz (``aerohandling.evaluation.metrics``)."""


def measure_profiles(
    seeds: int = 10,
    duration: float = 60.0,
    configurations: tuple[str, ...] = ("baseline", "combi_lamp_vg"),
    models: tuple[str, ...] = tuple(HUMAN_MODELS),
    profiles: tuple[str, ...] | None = None,
) -> list[dict[str, Any]]:
    """:data:`REPORTED_METRICS` of every model x profile x configuration over seeds
    0..seeds-1 (common random numbers: seed k gives the same aero, initial state and remnant in
    every configuration). One row per (model, profile, configuration); metric values are
    arrays over the seeds."""
    metrics = {name: get_metric(name) for name in REPORTED_METRICS}
    rows = []
    for model in models:
        for prof in profiles or _ordered_profiles():
            for conf in configurations:
                vals: dict[str, list[float]] = {k: [] for k in (*metrics, "terminated", "y")}
                for seed in range(seeds):
                    r = rollout(make_human_driver(model, prof), seed, duration, configuration=conf)
                    for name, m in metrics.items():
                        vals[name].append(m(r.signals, r.fs))
                    vals["terminated"].append(float(r.terminated))
                    vals["y"].append(float(np.abs(r["y"]).max()))
                row: dict[str, Any] = {"model": model, "profile": prof, "configuration": conf}
                row.update({k: np.array(vals[k]) for k in metrics})
                row["terminated"] = int(sum(vals["terminated"]))
                row["max_abs_y"] = max(vals["y"])
                rows.append(row)
    return rows


def _main() -> None:  # python -m aerohandling.evaluation.human_profiles [seeds] [duration]
    import sys
    import time

    from scipy import stats

    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
    t0 = time.perf_counter()
    rows = measure_profiles(seeds, duration)
    print(f"{seeds} seeds x {duration:g} s, 120 km/h, straight; mean (sd over seeds)")
    print("| model | profile | configuration | SDLP m | reversals 1 deg 1/min | "
          "reversals 0.1 deg 2 Hz 1/min | left lane | max abs y m |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        digits = {k: 3 if k == "sdlp" else 1 for k in REPORTED_METRICS}
        cells = [f"{r[k].mean():.{digits[k]}f} ({r[k].std(ddof=1):.{digits[k]}f})"
                 for k in REPORTED_METRICS]  # fmt: skip
        print(f"| {r['model']} | {r['profile']} | {r['configuration']} | " + " | ".join(cells)
              + f" | {r['terminated']}/{seeds} | {r['max_abs_y']:.2f} |")  # fmt: skip
    if len({r["configuration"] for r in rows}) == 2:
        print("\npaired differences, first - second configuration (same seeds): mean [95 % CI]")
        for a, b in zip(rows[::2], rows[1::2], strict=True):
            line = f"{a['model']} {a['profile']}:"
            for key in REPORTED_METRICS:
                d = a[key] - b[key]
                half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
                line += f"  {key} {d.mean():+.4f} [{d.mean() - half:+.4f}, {d.mean() + half:+.4f}]"
            print(line)
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    _main()
