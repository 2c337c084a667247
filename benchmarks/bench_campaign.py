"""Wall time of a campaign (default: the shipped ``default``) as ``aerohandling evaluate`` runs it.

Each measurement is a fresh interpreter calling :func:`aerohandling.evaluation.evaluate.evaluate`
into an empty folder (runs, statistics, exports, report: what the command does), on the pool
backend with ``--workers`` workers:

- ``batched, warm cache``: runs as batches (the default), numba kernels loaded from the cache;
- ``per run, warm cache``: the same campaign with ``max_batch=0`` (every run alone in its own
  ``LaneKeepEnv``, the path before batching): the reference, measured in the same rounds,
  interleaved, so machine load hits both alike; printed as the ratio per run / batched;
- ``batched, cold cache``: batched with a fresh, empty ``NUMBA_CACHE_DIR`` (a fresh checkout:
  every kernel compiles; the parent compiles once before the workers start where
  ``aerohandling.evaluation.warmup`` exists).

Printed: medians over ``--repeats`` rounds, the load average before and after, and with
``--profile`` where one worker's time goes: each (scenario, driver) group's first batch
profiled inline (cProfile), split into env step, driver, record/info glue, metrics and files,
setup. Figures go to section ``campaign`` of benchmarks/results/performance.json.

Target (issue 16): default campaign <= 60 s warm on a 2-core machine.

Run: python benchmarks/bench_campaign.py [--repeats 1] [--workers 2] [--profile] [--no-cold]
     python benchmarks/bench_campaign.py --profile-only   (the breakdown alone, inline)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import record  # noqa: E402

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from aerohandling.evaluation.evaluate import evaluate
t1 = time.perf_counter()
s = evaluate(sys.argv[1], sys.argv[2], backend="pool", workers=int(sys.argv[3]),
             progress=False, max_batch=int(sys.argv[4]))
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "evaluate_s": t2 - t1, "runs": s["run_counts"]["ran"],
                  "kernel_warmup_s": s.get("kernel_warmup_s")}))
"""


def _measure(campaign: str, workers: int, max_batch: int, env: dict[str, str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        t0 = time.perf_counter()
        r = subprocess.run(
            [sys.executable, "-c", CHILD, campaign, str(Path(tmp) / "out"), str(workers),
             str(max_batch)],
            env=env, capture_output=True, text=True, check=False,
        )  # fmt: skip
        wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"evaluate failed ({r.returncode}):\n{r.stderr[-3000:]}")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["process_s"] = wall
    return out


# function name fragments -> category of the profile breakdown (cumulative, outermost wins)
_CATEGORIES = (
    ("env step (LaneKeepCore.step)", "lane_keep.py", "step"),
    ("driver act", "base.py", "act_batch"),  # PerCarDriver or a driver's own act_batch
    ("metrics, spectra, trace (per run)", "runner.py", "_run_output"),
    ("info dicts", "lane_keep.py", "info"),
    ("driver build", "registry.py", "build_batch_driver"),
    ("env build (cores)", "rollout.py", "__init__"),
    ("reset", "rollout.py", "reset"),
)


def _profile(campaign: str) -> dict[str, dict[str, float]]:
    """cProfile of the first batch of each (scenario, driver) group, inline, warm."""
    import cProfile
    import pstats

    from aerohandling.evaluation.campaign import load_campaign
    from aerohandling.evaluation.runner import execute_batch, plan_batches

    spec = load_campaign(campaign)
    data = spec.model_dump()
    jobs = [(k, True) for k in spec.runs("bench")]
    plan = plan_batches(spec, jobs, workers=2)
    seen: dict[tuple[str, str], list] = {}
    for b in plan:
        seen.setdefault((b[0][0].scenario, b[0][0].driver), b)
    out: dict[str, dict[str, float]] = {}
    for (scenario, driver), batch in seen.items():
        execute_batch(data, batch[:1])  # kernels, imports and caches warm
        prof = cProfile.Profile()
        t0 = time.perf_counter()
        prof.enable()
        execute_batch(data, batch)
        prof.disable()
        wall = time.perf_counter() - t0
        st = pstats.Stats(prof)
        total = max(v[3] for v in st.stats.values())  # the outermost call's cumulative time
        parts: dict[str, float] = {}
        for label, file, func in _CATEGORIES:
            parts[label] = sum(
                v[3]
                for (f, _, fn), v in st.stats.items()
                if fn == func and (f.endswith(file) or func == "act_batch")  # any batch driver
            )
        parts["info dicts"] = max(0.0, parts["info dicts"])
        # the glue of rollout_batch: its own time minus what is counted above
        rb = sum(v[3] for (f, _, fn), v in st.stats.items()
                 if f.endswith("rollout.py") and fn == "rollout_batch")  # fmt: skip
        inner = parts["env step (LaneKeepCore.step)"] + parts["driver act"]
        inner += parts["info dicts"] + parts["env build (cores)"] + parts["reset"]
        parts["record and batch glue"] = max(0.0, rb - inner)
        parts["other"] = max(0.0, total - rb - parts["metrics, spectra, trace (per run)"]
                             - parts["driver build"])  # fmt: skip
        key = f"{scenario}/{driver} ({len(batch)} cars, {spec.scenarios[scenario].duration:g} s)"
        out[key] = {"wall_s": wall, "profiled_s": total, **{k: v / total for k, v in parts.items()}}
        print(f"\n{key}: {wall:.2f} s wall, {total:.2f} s profiled")
        for k, v in parts.items():
            print(f"  {k:<36} {100 * v / total:5.1f} %")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="default")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1, help="rounds (default 1: minutes each)")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-cache measurement")
    ap.add_argument("--profile", action="store_true", help="profile one batch per group")
    ap.add_argument("--profile-only", action="store_true", help="only the profile, not recorded")
    ap.add_argument("--no-record", action="store_true", help="print only")
    args = ap.parse_args()
    if args.profile_only:
        _profile(args.campaign)
        return
    load_start = os.getloadavg()
    env = dict(os.environ)
    print(f"campaign {args.campaign!r}, pool of {args.workers} workers; load average "
          f"{load_start[0]:.2f} at the start", flush=True)  # fmt: skip
    print("warming the numba cache (one untimed batched run) ...", flush=True)
    _measure(args.campaign, args.workers, 32, env)
    cases = {"batched, warm cache": 32, "per run, warm cache": 0}
    times: dict[str, list[dict]] = {k: [] for k in cases}
    for r in range(args.repeats):
        for label, mb in cases.items():
            m = _measure(args.campaign, args.workers, mb, env)
            times[label].append(m)
            print(f"round {r + 1} {label:<22} evaluate {m['evaluate_s']:7.1f} s, process "
                  f"{m['process_s']:7.1f} s ({m['runs']} runs); load "
                  f"{os.getloadavg()[0]:.2f}", flush=True)  # fmt: skip
    cold = None
    if not args.no_cold:
        with tempfile.TemporaryDirectory(prefix="bench_numba_cache_") as cache:
            cold = _measure(args.campaign, args.workers, 32, {**env, "NUMBA_CACHE_DIR": cache})
        print(f"batched, cold cache     evaluate {cold['evaluate_s']:7.1f} s, process "
              f"{cold['process_s']:7.1f} s; kernel warm-up in the parent: "
              f"{cold['kernel_warmup_s']}", flush=True)  # fmt: skip
    med = {k: statistics.median(m["evaluate_s"] for m in v) for k, v in times.items()}
    proc = {k: statistics.median(m["process_s"] for m in v) for k, v in times.items()}
    ratio = med["per run, warm cache"] / med["batched, warm cache"]
    load_end = os.getloadavg()
    print(
        f"\nmedian evaluate(): batched {med['batched, warm cache']:.1f} s, per run "
        f"{med['per run, warm cache']:.1f} s: batched is {ratio:.2f}x faster (process wall "
        f"{proc['batched, warm cache']:.1f} s vs {proc['per run, warm cache']:.1f} s)"
    )
    if cold is not None:
        print(f"cold numba cache: {cold['evaluate_s']:.1f} s ({cold['process_s']:.1f} s process)")
    print(
        f"target <= 60 s warm: {'met' if med['batched, warm cache'] <= 60 else 'NOT met'}; "
        f"load average {load_start[0]:.2f} -> {load_end[0]:.2f} on {os.cpu_count()} cores"
    )
    figures: dict = {
        "campaign": args.campaign,
        "workers": args.workers,
        "repeats": args.repeats,
        "evaluate_s_batched_warm": med["batched, warm cache"],
        "evaluate_s_per_run_warm": med["per run, warm cache"],
        "process_s_batched_warm": proc["batched, warm cache"],
        "process_s_per_run_warm": proc["per run, warm cache"],
        "speedup_batched_vs_per_run": ratio,
        "runs": times["batched, warm cache"][0]["runs"],
        "target_warm_s": 60.0,
    }
    if cold is not None:
        figures["evaluate_s_batched_cold"] = cold["evaluate_s"]
        figures["process_s_batched_cold"] = cold["process_s"]
        figures["kernel_warmup_s_cold"] = cold["kernel_warmup_s"]
    if args.profile:
        figures["profile"] = _profile(args.campaign)
    if not args.no_record:
        print(f"recorded in {record('campaign', figures, load_start)}")


if __name__ == "__main__":
    main()
