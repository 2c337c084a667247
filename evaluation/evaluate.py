"""``aerohandling evaluate``: run a campaign, then write summary.json, report.html, exports."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from aerohandling.core.files import atomic_write_text

from .campaign import CampaignSpec, code_version, load_campaign
from .report import render_report
from .runner import run_campaign
from .stats import claim_drivers, summarise, summary_json
from .store import ResultStore

DEFAULT_OUT = Path("results") / "default"


def _progress(total: int, skipped: int):
    from tqdm import tqdm

    return tqdm(
        total=total, desc="runs", unit="run", dynamic_ncols=True, postfix={"resumed": skipped}
    )


def evaluate(
    campaign: str | Path | CampaignSpec | None = None,
    out: str | Path = DEFAULT_OUT,
    backend: str = "pool",
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    exports: tuple[str, ...] = ("csv", "parquet"),
) -> dict[str, Any]:
    """Run (or resume) a campaign into ``out`` and write its outputs; returns the summary."""
    spec = campaign if isinstance(campaign, CampaignSpec) else load_campaign(campaign)
    out_dir = Path(out)
    t0 = time.perf_counter()
    version = code_version()
    with ResultStore(out_dir / "results.sqlite") as store:
        counts = run_campaign(
            spec,
            store,
            out_dir,
            version,
            backend,
            workers,
            ray_address,
            _progress if progress else None,
        )
        rows = store.metric_rows(spec.name)
        summary = summary_json(spec, summarise(spec, rows))
        for fmt in exports:
            if fmt == "csv":
                store.export_csv(out_dir / "metrics.csv", spec.name)
            elif fmt == "parquet":
                store.export_parquet(out_dir / "metrics.parquet", spec.name)
            else:
                raise ValueError(f"unknown export format {fmt!r}: allowed ['csv', 'parquet']")
    wall = time.perf_counter() - t0
    summary["run_counts"] = counts
    summary["wall_s"] = wall
    summary["code_version"] = version
    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=1, sort_keys=False))
    info = {
        "code version": version,
        "backend": backend,
        "runs": counts,
        "wall time s": f"{wall:.1f}",
    }
    atomic_write_text(out_dir / "report.html", render_report(spec, summary, out_dir, info))
    return summary


def verdict_table(summary: dict[str, Any]) -> str:
    """Plain-text table of the verdicts (what the CLI prints)."""
    lines = [
        f"{'attribute':<25} {'configuration':<16} {'driver':<10} {'metric':<22} "
        f"{'change':>8} {'95 % CI':>19}  verdict"
    ]
    for v in summary["verdicts"]:
        lo, hi = v["ci95"]
        ci = "-" if lo is None else f"[{100 * lo:+.1f}, {100 * hi:+.1f}] %"
        ch = "-" if v["relative_change"] is None else f"{100 * v['relative_change']:+.1f} %"
        lines.append(
            f"{v['attribute']:<25} {v['configuration']:<16} {v['driver']:<10} "
            f"{v['metric']:<22} {ch:>8} {ci:>19}  {v['verdict']}"
        )
    if summary.get("claims"):
        drivers = claim_drivers(summary["claims"])
        lines.append("")
        lines.append(
            f"{'claims vs seed (combi_lamp_vg)':<32} {'seed':<10} "
            + " ".join(f"{d:<10}" for d in drivers)
        )
        for c in summary["claims"]:
            lines.append(
                f"{c['attribute']:<32} {c['seed_subjective']:<10} "
                + " ".join(f"{c.get(d, '-'):<10}" for d in drivers)
            )
    return "\n".join(lines)


__all__ = ["DEFAULT_OUT", "evaluate", "verdict_table"]
