"""``aerohandling evaluate``: run a campaign, then write summary.json, report.html, exports."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from aerohandling.core.files import atomic_write_text, check_writable_dir
from aerohandling.core.progress import progress_bar

from .campaign import CampaignSpec, check_campaign, code_version, load_campaign
from .perception import display_scale
from .report import render_report
from .runner import BACKENDS, MAX_BATCH, run_campaign
from .stats import claim_drivers, summarise, summary_json
from .store import ResultStore, StoreError, out_dir_lock
from .traces import SERIES, out_path

DEFAULT_OUT = Path("results") / "default"
#: ``--export`` formats of the metric table
EXPORTS = ("csv", "parquet")


def _progress(total: int, skipped: int):
    return progress_bar(total, "runs", "run", postfix={"resumed": skipped})


def evaluate(
    campaign: str | Path | CampaignSpec | None = None,
    out: str | Path = DEFAULT_OUT,
    backend: str = "pool",
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    exports: tuple[str, ...] = ("csv", "parquet"),
    series: str = "all",
    wait: bool = False,
    max_batch: int = MAX_BATCH,
) -> dict[str, Any]:
    """Run (or resume) a campaign into ``out`` and write its outputs; returns the summary.

    ``campaign``: a :class:`CampaignSpec`, a campaign file or a shipped campaign name
    (default ``default``); ``progress``: bars on stderr over the runs, then over statistics,
    exports and report (:func:`aerohandling.core.progress.progress_bar`); ``series``: which
    runs keep their time series in ``out/traces`` (``all``, ``first`` seed, ``none``; see
    :mod:`aerohandling.evaluation.traces`).

    Everything is checked before ``out`` is touched: the campaign whole (its drivers built
    once), the options, and that ``out`` is (or can be made) a writable folder. ``out`` then
    holds ``out/.lock`` while this runs: a second process on the same folder is refused
    (StoreError naming the holder's pid), or with ``wait`` waits for it. A full disk or an
    unwritable file while running raises StoreError naming the file; the runs stored before
    stay, and the same call resumes them.

    Runs execute as batches of at most ``max_batch`` cars (one scenario and driver each,
    :mod:`aerohandling.evaluation.runner`); 0 runs each alone (the per-run path), for
    comparison: the stored metrics are the same either way."""
    if isinstance(campaign, CampaignSpec):
        spec, source = campaign, None
    else:
        spec, source = load_campaign(campaign), str(campaign or "default")
    if series not in SERIES:
        raise ValueError(f"unknown --export-series {series!r}: allowed {list(SERIES)}")
    bad = [f for f in exports if f not in EXPORTS]
    if bad:
        raise ValueError(f"unknown export format {bad[0]!r}: allowed {list(EXPORTS)}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: allowed {list(BACKENDS)}")
    if isinstance(max_batch, bool) or not isinstance(max_batch, int) or max_batch < 0:
        raise ValueError(f"max_batch must be an int >= 0 (0: no batches), got {max_batch!r}")
    check_campaign(spec, source)
    out_dir = check_writable_dir(out, "--out")
    t0 = time.perf_counter()
    version = code_version()
    with out_dir_lock(out_dir, wait=wait):
        try:
            return _evaluate(spec, out_dir, t0, version, backend, workers, ray_address,
                             progress, exports, series, max_batch)  # fmt: skip
        except OSError as err:  # writing an output: a full disk, a file turned read-only
            raise StoreError(
                f"{err.filename or out_dir}: cannot write ({err.strerror or err}); the runs "
                "stored before are kept: fix it and rerun the same command to resume"
            ) from None


def _evaluate(spec, out_dir, t0, version, backend, workers, ray_address, progress, exports,
              series, max_batch) -> dict[str, Any]:  # fmt: skip
    warmup: dict[str, Any] = {}
    with ResultStore(out_path(out_dir, "results.sqlite")) as store:
        counts = run_campaign(
            spec,
            store,
            out_dir,
            version,
            backend,
            workers,
            ray_address,
            _progress if progress else None,
            series,
            max_batch,
            compiled=lambda s, c: warmup.update(kernel_warmup_s=s, kernels_compiled=c),
        )
        bar = progress_bar(2 + len(exports), "outputs", "stage", progress)
        bar.set_postfix_str("statistics")
        rows = store.metric_rows(spec.name)
        summary = summary_json(spec, summarise(spec, rows))
        bar.update()
        for fmt in exports:
            bar.set_postfix_str(fmt, refresh=True)
            if fmt == "csv":
                store.export_csv(out_path(out_dir, "metrics.csv"), spec.name)
            else:
                store.export_parquet(out_path(out_dir, "metrics.parquet"), spec.name)
            bar.update()
    bar.set_postfix_str("report", refresh=True)
    wall = time.perf_counter() - t0  # runs, statistics and exports (the report follows)
    summary["run_counts"] = counts
    summary["wall_s"] = wall
    if warmup:  # pool/ray: the kernels compiled (or loaded) once before the workers started
        summary.update(warmup)
    summary["code_version"] = version
    summary_text = json.dumps(summary, indent=1, sort_keys=False)
    atomic_write_text(out_path(out_dir, "summary.json"), summary_text)
    info = {
        "code version": version,
        "backend": backend,
        "runs": counts,
        "wall time s": f"{wall:.1f}",
    }
    atomic_write_text(out_path(out_dir, "report.html"), render_report(spec, summary, out_dir, info))
    bar.update()
    bar.close()
    return summary


def _delta(v: dict[str, Any]) -> tuple[str, str]:
    """The paired difference and its CI as text, in ms for a delay."""
    scale, unit = display_scale(v.get("unit") or "")
    d, (lo, hi) = v.get("difference"), v.get("difference_ci95") or (None, None)
    if d is None:
        return "-", ""
    ci = "" if lo is None or hi is None else f"[{scale * lo:+.3g}, {scale * hi:+.3g}]"
    return f"{scale * d:+.3g} {unit}".strip(), ci


def _rows(items: list[dict[str, Any]], word: str) -> list[str]:
    lines = [
        f"{word:<25} {'configuration':<16} {'driver':<10} {'metric':<26} "
        f"{'difference [95 % CI]':>34} {'relative':>9}  {'verdict':<13} replication"
    ]
    for v in items:
        d, ci = _delta(v)
        rel = v["relative_change"]
        rel = "n/a" if rel is None else f"{100 * rel:+.1f} %"
        lines.append(
            f"{v['attribute']:<25} {v['configuration']:<16} {v['driver']:<10} "
            f"{v['metric']:<26} {d + ' ' + ci:>34} {rel:>9}  {v['verdict']:<13} "
            f"{v.get('replication', 'n/a')}"
        )
    return lines


def verdict_table(summary: dict[str, Any]) -> str:
    """Plain-text table of the verdicts (what the CLI prints)."""
    lines = _rows(summary["verdicts"], "attribute")
    fam = summary.get("family")
    if fam:
        lines.append(
            f"family: {fam['members']} comparisons, {fam['correction_name']} correction, alpha "
            f"{fam['alpha']:g}; improved/worse: beyond the smallest perceptible effect; "
            f"detectable: real but below it; unchanged: inside it (TOST); min "
            f"{fam['min_pairs']} paired seeds; replication over {fam['replication_blocks']} "
            "seed blocks"
        )
    if summary.get("checks"):
        lines.append("")
        lines += _rows(summary["checks"], "check (expect unchanged)")
    if summary.get("claims"):
        drivers = claim_drivers(summary["claims"])
        lines.append("")
        lines.append(
            f"{'claims vs seed (combi_lamp_vg)':<32} {'seed':<10} "
            + " ".join(f"{d:<13}" for d in drivers)
        )
        for c in summary["claims"]:
            lines.append(
                f"{c['attribute']:<32} {c['seed_subjective']:<10} "
                + " ".join(f"{c.get(d, '-'):<13}" for d in drivers)
            )
    return "\n".join(lines)


__all__ = ["DEFAULT_OUT", "EXPORTS", "evaluate", "verdict_table"]
