"""Timing of the transient aero model: frequency responses, time realisation, coupling, Fig. 7.

Run: ``.venv/bin/python benchmarks/bench_transient_aero.py`` from the repository root.
"""

from __future__ import annotations

import timeit

import numpy as np

from aerohandling.aero_models.ahmed import load_aero_params
from aerohandling.aero_models.transient import (
    PrescribedMotion,
    TransientAeroModel,
    full_scale,
)
from aerohandling.envs.coupling import fig7, ride_coupling


def _best(fn, number: int, repeat: int = 5) -> float:
    """Best time per call (s) over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    params = load_aero_params()
    model = TransientAeroModel(params, "fum")
    fs = np.linspace(0.0, 0.5, 10_000)
    t = np.arange(0.0, 250.0, 1.0 / 400.0)  # 100k samples at 400 Hz
    motion = PrescribedMotion.sinusoid(t, "heave", 0.008, 8.0)
    big = TransientAeroModel(full_scale(params), "fum")
    rows = [
        ("frequency_response, 10k f*", _best(lambda: model.frequency_response(fs), 20)),
        ("gain_phase, 10k f*", _best(lambda: model.gain_phase(fs), 20)),
        ("time_response, 100k samples", _best(lambda: model.time_response(motion, 40.0), 20)),
        ("ride_coupling (level D)", _best(lambda: ride_coupling(big, 40.0, 1.2), 200)),
        ("fig7, 4 levels x 2000 f", _best(fig7, 1, repeat=3)),
    ]
    for name, sec in rows:
        print(f"{name:32s} {sec * 1e3:10.3f} ms")


if __name__ == "__main__":
    main()
