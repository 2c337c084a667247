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

``--independent``: the benchmark on cases from the independent generators
(``identification/independent.py``, harness ``identification/bench_independent.py``), scored
per data kind (attribution, interval coverage, false positives with their Clopper-Pearson
upper bound, accepted steps that worsen the held-out free-run error, median wall time per
trial)::

    .venv/bin/python benchmarks/bench_identification.py --independent            # full
    .venv/bin/python benchmarks/bench_identification.py --independent --quick    # 2/effect, 6 nulls
    .venv/bin/python benchmarks/bench_identification.py --independent --nulls 300 --per-effect 10

The full default (``bench_independent.PER_EFFECT`` / ``NULLS``): vehicle tests 11 effects x 8
+ 100 nulls, forced oscillation 12 x 8 + 300 nulls, load series 6 x 8 + 300 nulls (932
trials; per trial on this 2-core machine, today's identifier: vehicle ~5 s, forced
oscillation ~0.5 s a null and ~2 s an effect, loads ~0.5 s: about 12 min on 2 workers with
nothing else running). Every run records its figures and the CLI wall times (median of
``--repeats``, report included) into ``benchmarks/results/identification.json``
(``_results.record``) and the tables of docs/identification.md are rendered from it
(``benchmarks/render_tables.py``). The synthetic benchmark records its rows there too
(section ``synth``); ``--no-record`` prints only.
"""

from __future__ import annotations

import argparse
import os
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import IDENTIFICATION, record  # noqa: E402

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
    """Median wall time of the whole command, as a user runs it (none when ``repeats`` < 1)."""
    if repeats < 1:
        return []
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


def _parse_counts(text: str | None) -> dict[str, int] | int | None:
    """``N`` (every kind) or ``vehicle_test=60,forced_oscillation=300`` (abbreviations vt, fo,
    lt allowed)."""
    if text is None:
        return None
    abbrev = {"vt": "vehicle_test", "fo": "forced_oscillation", "lt": "load_time_series"}
    if "=" not in text:
        return int(text)
    out = {}
    for part in text.split(","):
        k, v = part.split("=")
        out[abbrev.get(k.strip(), k.strip())] = int(v)
    return out


def independent(args: argparse.Namespace) -> None:
    from aerohandling.identification import bench_independent as bi

    kinds = tuple(args.kinds.split(",")) if args.kinds else bi.KINDS
    abbrev = {"vt": "vehicle_test", "fo": "forced_oscillation", "lt": "load_time_series"}
    kinds = tuple(abbrev.get(k, k) for k in kinds)
    per_effect = _parse_counts(args.per_effect)
    nulls = _parse_counts(args.nulls)
    if args.quick:
        per_effect = 2 if per_effect is None else per_effect
        nulls = 6 if nulls is None else nulls
    tl = bi.trials(kinds, per_effect, nulls)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    out = bi.run(tl, workers=args.workers)
    wall = time.perf_counter() - t0
    workers = args.workers or min(2, os.cpu_count() or 1)
    print(f"\n{len(tl)} independent trials in {wall:.0f} s wall on {workers} workers")
    figures: dict = {
        "design": {
            "quick": bool(args.quick),
            # fewer trials than the default design (--quick, --per-effect, --nulls)
            "reduced": any(
                sum(1 for t in tl if t.kind == k and t.effect) < bi.PER_EFFECT[k] * n_eff
                or sum(1 for t in tl if t.kind == k and t.effect is None) < bi.NULLS[k]
                for k in kinds
                for n_eff in [len(bi.EFFECTS_BY_KIND[k])]
            ),
            "per_effect": {k: sum(1 for t in tl if t.kind == k and t.effect) for k in kinds},
            "nulls": {k: sum(1 for t in tl if t.kind == k and t.effect is None) for k in kinds},
            "workers": workers,
        },
        "wall_s": wall,
        "kinds": {},
    }
    for kind in kinds:
        summ = bi.summarize(out, kind)
        figures["kinds"][kind] = summ
        nl, va, sm = summ["nulls"], summ["validation"], summ["seconds_median"]
        print(f"\n### {kind} (independent generator)\n")
        print(bi.format_kind(summ))
        print()
        print(bi.format_confusion(summ))
        print(f"\nnulls: {nl['false_positives']} of {nl['n']} add an effect (one-sided 95 % "
              f"upper bound {nl['upper95']:.1%}); accepted steps {va['accepted_steps']}, "
              f"held out {va['held_out']}, worse on validation {va['worse']}; median per "
              f"trial: identify {sm['identify']:.2f} s, "
              f"generate {sm['generate']:.2f} s")  # fmt: skip
        if summ["errors"]:
            print("errors:", *summ["errors"], sep="\n  ")
    if args.trials_out:
        import json

        from aerohandling.core.files import atomic_write_text

        atomic_write_text(Path(args.trials_out), json.dumps(bi.outcome_rows(out), default=float))
    if not args.no_record:
        record("independent", figures, load0, path=IDENTIFICATION)
        print(f"recorded section 'independent' in {IDENTIFICATION}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--independent", action="store_true",
                    help="the benchmark on the independent generators, per data kind")  # fmt: skip
    ap.add_argument("--nulls", default=None,
                    help="independent: nulls per kind, N or vt=100,fo=300,lt=300")  # fmt: skip
    ap.add_argument("--per-effect", default=None,
                    help="independent: trials per effect, N or vt=8,fo=8,lt=8")  # fmt: skip
    ap.add_argument("--kinds", default=None, help="independent: vt,fo,lt (default all)")
    ap.add_argument("--trials-out", default=None, help="independent: every trial as JSON")
    ap.add_argument("--no-record", action="store_true", help="print only, record nothing")
    ap.add_argument("--quick", action="store_true", help="one condition per effect")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--null-per-condition", type=int, default=12)
    ap.add_argument("--full", action="store_true", help="full factorial for the effects")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each whole command")
    ap.add_argument("--timings-only", action="store_true", help="no detection benchmark")
    args = ap.parse_args()
    if args.independent:
        load0 = os.getloadavg()
        cmd = command_timings(args.repeats)
        for name, sec in cmd:
            print(f"  {name:60s} {sec:6.2f} s (median of {args.repeats}, report included)")
        if cmd and not args.no_record:
            record("cli", {"repeats": args.repeats,
                           "commands": {name: sec for name, sec in cmd}}, load0,
                   path=IDENTIFICATION)  # fmt: skip
        independent(args)
        return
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
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    out = run(tl, workers=args.workers)
    wall = time.perf_counter() - t0
    print(
        f"\n{len(tl)} trials in {wall:.0f} s wall ({sum(o.seconds for o in out):.0f} s in identify)"
    )
    kinds = {}
    for kind in ("forced_oscillation", "vehicle_test", "load_time_series"):
        rows = summarize(out, kind)
        if not rows:
            continue
        kinds[kind] = rows
        print(f"\n### {kind}\n")
        print(format_table(rows))
        print()
        print(format_confusion(rows))
    if not args.no_record:  # the docs' synthetic-generator tables (perf:ident_synth_*)
        design = "quick" if args.quick else "full factorial" if args.full else "half fraction"
        record("synth", {"design": design, "trials": len(tl), "wall_s": wall,
                         "identify_s": sum(o.seconds for o in out), "kinds": kinds}, load0,
               path=IDENTIFICATION)  # fmt: skip


if __name__ == "__main__":
    main()
