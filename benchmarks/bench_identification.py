"""Identification: detection benchmark and timings.

Run from the repository root::

    .venv/bin/python benchmarks/bench_identification.py            # full: 320 trials
    .venv/bin/python benchmarks/bench_identification.py --quick    # 1 condition per effect

Design (see identification/bench.py): 12 injected effects, each over the half
fraction of 2 sizes x {white, coloured} noise x noise level {1, 2} (x the example's noise) x
{one speed, three speeds}: 8 conditions, 96 trials; plus 96 trials with nothing injected
(12 per noise/level/speed condition) for the false-positive rate: 192 trials, a few minutes
on 2 cores. ``--full`` runs the full factorial (192 + 96 trials). Each trial is an Ahmed
shaker campaign (8 static runs, 8 frequencies 1-12 Hz at one
speed or 5 at each of 30/40/50 m/s, 4 cycles or 1 s per run, 400 Hz), generated from the FUM,
with the effect injected, identified with the model that lacks it.

Also times one identification of the shipped example (data/examples/ahmed_forced_oscillation,
QUM and FUM) and of the comma2k19 road segment: ``identify()`` in this process (bundle to
report document), and the whole ``aerohandling identify ... --out DIR`` command as a subprocess
(interpreter start, imports, fit, report with its figures, exit), the median of
``--repeats``; that is the figure in the README. ``--timings-only`` skips the detection part.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from aerohandling.identification import identify
from aerohandling.identification.bench import (
    LEVELS,
    NOISES,
    SPEEDS,
    format_confusion,
    format_table,
    load_trials,
    run,
    summarize,
    trials,
    vehicle_trials,
)
from aerohandling.identification.synth import FO_EFFECTS

ROOT = Path(__file__).resolve().parents[1]


def timings() -> list[tuple[str, float, str]]:
    out = []
    for path, model in (
        (ROOT / "data/examples/ahmed_forced_oscillation.csv.gz", "qum"),
        (ROOT / "data/examples/ahmed_forced_oscillation.csv.gz", "fum"),
        (ROOT / "data/real/comma2k19_rav4_segment.csv", "single_track"),
    ):
        if not path.exists():
            continue
        best = None
        for _ in range(2):
            t0 = time.perf_counter()
            ident = identify(path, model)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        steps = ", ".join(s["effect"] + "/" + s["channel"] for s in ident.report["steps"]) or "-"
        out.append((f"{path.name} --model {model}", best, steps))
    return out


def command_timings(repeats: int) -> list[tuple[str, float]]:
    """Median wall time of the whole command, as a user runs it."""
    exe = Path(sys.executable).with_name("aerohandling")
    cli = str(exe) if exe.exists() else shutil.which("aerohandling")
    if cli is None:
        return []
    out = []
    for path, model in (
        (ROOT / "data/examples/ahmed_forced_oscillation.csv.gz", "qum"),
        (ROOT / "data/real/comma2k19_rav4_segment.csv", "single_track"),
    ):
        if not path.exists():
            continue
        times = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [cli, "identify", str(path), "--model", model, "--out", tmp]
                t0 = time.perf_counter()
                subprocess.run([*cmd, "--no-progress"], check=True, stdout=subprocess.DEVNULL)
                times.append(time.perf_counter() - t0)
        out.append((f"aerohandling identify {path.name} --model {model}", statistics.median(times)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one condition per effect")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--null-per-condition", type=int, default=12)
    ap.add_argument("--full", action="store_true", help="full factorial for the effects")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each whole command")
    ap.add_argument("--timings-only", action="store_true", help="no detection benchmark")
    args = ap.parse_args()
    print("identify() in this process (best of 2, includes reading the bundle, no files):")
    for name, sec, steps in timings():
        print(f"  {name:60s} {sec:6.2f} s   steps: {steps}")
    print(f"the whole command, subprocess wall time (median of {args.repeats}):")
    for name, sec in command_timings(args.repeats):
        print(f"  {name:60s} {sec:6.2f} s")
    if args.timings_only:
        return
    if args.quick:
        kw = {"noises": ("coloured",), "levels": (1.0,), "speeds": ((40.0,),)}
        n_null = 4
    else:
        kw = {"noises": NOISES, "levels": LEVELS, "speeds": SPEEDS}
        n_null = args.null_per_condition
    tl = trials(
        list(FO_EFFECTS), per_condition=1, half=not (args.full or args.quick), **kw
    ) + trials([None], per_condition=n_null, seed0=100000, **kw)
    if not args.quick:
        tl += vehicle_trials() + load_trials()
    t0 = time.perf_counter()
    out = run(tl, workers=args.workers)
    wall = time.perf_counter() - t0
    print(
        f"\n{len(tl)} trials in {wall:.0f} s wall ({sum(o.seconds for o in out):.0f} s in identify)"
    )
    for kind in ("forced_oscillation", "vehicle_test", "load_time_series"):
        rows = summarize(out, kind)
        if not rows:
            continue
        print(f"\n### {kind}\n")
        print(format_table(rows))
        print()
        print(format_confusion(rows))


if __name__ == "__main__":
    main()
