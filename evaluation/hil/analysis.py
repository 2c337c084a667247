"""Subjective ratings beside the objective metrics (``aerohandling evaluate --ratings``).

From the results store, per session (the store's campaign) and for the rated runs only:

- **ratings** per configuration and attribute: mean with a bootstrap CI (``stats.mean_ci``),
  median, n;
- **paired ratings** against the reference configuration, paired by (driver, block): the mean
  rating difference (configuration - reference) with a bootstrap CI of the mean difference,
  and the Wilcoxon signed-rank p-value (ratings are ordinal); ``improved`` / ``worse`` when
  the CI excludes zero, else ``unchanged``;
- **metrics**: each attribute's candidate metrics (the session's ``candidates``, default every
  registry metric of that attribute) per configuration (mean, CI) and paired against the
  reference (``stats.paired_relative_change``, verdict by ``stats.decide``);
- **correlations** between each rating and each of its candidate metrics: Spearman's rho over
  runs (all configurations pooled) and over paired differences (which removes the shared
  disturbance of a block), with the sign a metric should have if it tracks the rating
  (negative when lower is better) and ``agrees`` / ``disagrees`` when p < 0.05,
  ``inconclusive`` otherwise;
- **agreement** per configuration and attribute: the rating verdict beside the verdict of the
  attribute's primary metric (the one ``configs/campaigns/default.yaml`` declares for it).

Nothing here imports pygame.
"""

from __future__ import annotations

import json
import warnings
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import spearmanr, wilcoxon

from aerohandling.core.files import atomic_write_text
from aerohandling.core.report import (
    Cell,
    Page,
    Text,
    figure,
    fmt_ci,
    fmt_num,
    fmt_p,
    fmt_pct,
    new_figure,
    num,
    render_page,
    table,
)
from aerohandling.evaluation.campaign import ATTRIBUTES
from aerohandling.evaluation.metrics import METRICS
from aerohandling.evaluation.stats import decide, mean_ci, paired_relative_change
from aerohandling.evaluation.store import ResultStore

FORMAT = "aerohandling-ratings/1"
ALPHA = 0.05
TOO_FEW = "too few pairs"  # a verdict needs at least two pairs


def _f(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _clean(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, float | np.floating):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def primary_metrics() -> dict[str, str]:
    """attribute -> the verdict metric the default campaign declares for it."""
    from aerohandling.evaluation.campaign import load_campaign

    try:
        return {a: v.metric for a, v in load_campaign().verdicts.items()}
    except Exception:  # the report must not fail on a campaign file problem
        return {}


def rated_runs(store: ResultStore, session: str | None = None) -> list[dict[str, Any]]:
    """Runs with at least one rating: run row, ``extra``, ``ratings`` (mean over raters per
    attribute) and ``metrics`` (name -> value, NaN where undefined)."""
    ratings: dict[int, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in store.rating_rows():
        if session is None or r["campaign"] == session:
            ratings[r["run_id"]][r["attribute"]].append(float(r["rating"]))
    metrics: dict[int, dict[str, float]] = defaultdict(dict)
    for m in store.metric_rows(session):
        if m["run_id"] in ratings:
            metrics[m["run_id"]][m["metric"]] = _f(m["value"])
    out = []
    for run in store.runs(session):
        rid = run["run_id"]
        if rid not in ratings:
            continue
        extra = json.loads(run.get("extra") or "{}")
        out.append(
            {
                **{
                    k: run[k]
                    for k in (
                        "run_id",
                        "campaign",
                        "configuration",
                        "driver",
                        "scenario",
                        "seed",
                        "terminated",
                    )
                },  # fmt: skip
                "block": extra.get("block", run["seed"]),
                "extra": extra,
                "ratings": {a: float(np.mean(v)) for a, v in ratings[rid].items()},
                "metrics": metrics.get(rid, {}),
            }
        )
    return out


def _wilcoxon(d: np.ndarray) -> float:
    d = d[np.isfinite(d)]
    if d.size == 0:
        return float("nan")
    if np.all(d == 0):
        return 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return float(wilcoxon(d).pvalue)
        except ValueError:
            return float("nan")


def _spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, float, int]:
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n < 3 or np.all(x == x[0]) or np.all(y == y[0]):
        return float("nan"), float("nan"), n
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = spearmanr(x, y)
    return float(res.statistic), float(res.pvalue), n


def _agreement(rho: float, p: float, expected: int | None) -> str:
    if expected is None:
        return "no direction"
    if not (np.isfinite(rho) and np.isfinite(p)) or p >= ALPHA:
        return "inconclusive"
    return "agrees" if np.sign(rho) == expected else "disagrees"


def _rating_verdict(lo: float, hi: float) -> str:
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo <= 0.0 <= hi:
        return "unchanged"
    return "improved" if lo > 0 else "worse"


def _session_summary(
    runs: list[dict[str, Any]], reference: str | None, n_resamples: int, confidence: float
) -> dict[str, Any]:
    configs = sorted({r["configuration"] for r in runs})
    refs = Counter(r["extra"].get("reference") for r in runs if r["extra"].get("reference"))
    ref = reference or (refs.most_common(1)[0][0] if refs else None)
    if ref not in configs:
        ref = "baseline" if "baseline" in configs else configs[0]
    seen = {a for r in runs for a in r["ratings"]}
    attributes = [a for a in ATTRIBUTES if a in seen] + sorted(seen - set(ATTRIBUTES))
    cand: dict[str, list[str]] = {}
    for a in attributes:
        stored = next((r["extra"]["candidates"][a] for r in runs
                       if a in r["extra"].get("candidates", {})), None)  # fmt: skip
        names = stored or [
            n for n, m in METRICS.items() if m.attribute == a and m.scenario == "any"
        ]
        cand[a] = [n for n in names if n in METRICS]
    primary = primary_metrics()
    # pairs: (driver, block) -> configuration -> run
    pairs: dict[tuple, dict[str, dict]] = defaultdict(dict)
    for r in runs:
        pairs[(r["driver"], r["block"])][r["configuration"]] = r

    def rating(r: dict, a: str) -> float:
        return r["ratings"].get(a, float("nan"))

    def metric(r: dict, m: str) -> float:
        return r["metrics"].get(m, float("nan"))

    rating_rows = []
    for cfg in configs:
        sel = [r for r in runs if r["configuration"] == cfg]
        for a in attributes:
            v = np.array([rating(r, a) for r in sel])
            m, lo, hi = mean_ci(v, n_resamples, confidence)
            fin = v[np.isfinite(v)]
            rating_rows.append({
                "configuration": cfg, "attribute": a, "mean": m, "ci95": (lo, hi),
                "median": float(np.median(fin)) if fin.size else float("nan"),
                "n": int(fin.size),
            })  # fmt: skip
    paired_rows, metric_rows, agreement = [], [], []
    for cfg in configs:
        sel = [r for r in runs if r["configuration"] == cfg]
        for a in attributes:
            for name in cand[a]:
                v = np.array([metric(r, name) for r in sel])
                m, lo, hi = mean_ci(v, n_resamples, confidence)
                row: dict[str, Any] = {
                    "configuration": cfg, "attribute": a, "metric": name,
                    "unit": METRICS[name].unit, "mean": m, "ci95": (lo, hi),
                    "n": int(np.isfinite(v).sum()),
                }  # fmt: skip
                if cfg != ref:
                    both = [p for p in pairs.values() if cfg in p and ref in p]
                    x = np.array([metric(p[ref], name) for p in both])
                    y = np.array([metric(p[cfg], name) for p in both])
                    ch, clo, chi = paired_relative_change(x, y, n_resamples, confidence)
                    ok = np.isfinite(x) & np.isfinite(y)
                    dm, dlo, dhi = mean_ci(y[ok] - x[ok], n_resamples, confidence)
                    if METRICS[name].lower_is_better is None:
                        verdict = "no direction"
                    elif len(both) < 2:
                        verdict = TOO_FEW
                    else:
                        verdict = decide(name, clo, chi)
                    row.update({"relative_change": ch, "change_ci95": (clo, chi),
                                "verdict": verdict, "n_pairs": len(both),
                                "difference": dm, "difference_ci95": (dlo, dhi)})  # fmt: skip
                metric_rows.append(row)
        if cfg == ref:
            continue
        both = [p for p in pairs.values() if cfg in p and ref in p]
        for a in attributes:
            d = np.array([rating(p[cfg], a) - rating(p[ref], a) for p in both])
            m, lo, hi = mean_ci(d, n_resamples, confidence)
            verdict = _rating_verdict(lo, hi) if np.isfinite(d).sum() >= 2 else TOO_FEW
            paired_rows.append({
                "configuration": cfg, "reference": ref, "attribute": a, "mean_difference": m,
                "ci95": (lo, hi), "wilcoxon_p": _wilcoxon(d), "n_pairs": int(np.isfinite(d).sum()),
                "verdict": verdict,
            })  # fmt: skip
            pm = primary.get(a)
            mv = next(
                (r.get("verdict") for r in metric_rows
                 if r["configuration"] == cfg and r["attribute"] == a and r["metric"] == pm),
                None,
            )  # fmt: skip
            agreement.append({
                "configuration": cfg, "attribute": a, "rating_verdict": verdict,
                "primary_metric": pm, "metric_verdict": mv,
                "agree": None if mv is None else mv == verdict,
            })  # fmt: skip
    corr_rows = []
    for a in attributes:
        for name in cand[a]:
            lib = METRICS[name].lower_is_better
            expected = None if lib is None else (-1 if lib else 1)
            rho, p, n = _spearman(
                np.array([rating(r, a) for r in runs]), np.array([metric(r, name) for r in runs])
            )
            dr, dm = [], []
            for pr in pairs.values():
                if ref not in pr:
                    continue
                for cfg, r in pr.items():
                    if cfg != ref:
                        dr.append(rating(r, a) - rating(pr[ref], a))
                        dm.append(metric(r, name) - metric(pr[ref], name))
            prho, pp, pn = _spearman(np.array(dr), np.array(dm))
            corr_rows.append({
                "attribute": a, "metric": name, "expected_sign": expected,
                "rho": rho, "p": p, "n": n, "agreement": _agreement(rho, p, expected),
                "rho_paired": prho, "p_paired": pp, "n_pairs": pn,
                "agreement_paired": _agreement(prho, pp, expected),
            })  # fmt: skip
    drivers = sorted({r["driver"] for r in runs})
    return {
        "session": runs[0]["campaign"],
        "reference": ref,
        "configurations": configs,
        "attributes": attributes,
        "drivers": drivers,
        "rated_runs": len(runs),
        "ratings": rating_rows,
        "paired_ratings": paired_rows,
        "metrics": metric_rows,
        "correlations": corr_rows,
        "agreement": agreement,
    }


def ratings_summary(
    store: ResultStore,
    session: str | None = None,
    reference: str | None = None,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> dict[str, Any]:
    """The ``aerohandling-ratings/1`` document for every rated session in ``store`` (or the
    one named ``session``)."""
    runs = rated_runs(store, session)
    by_session: dict[str, list] = defaultdict(list)
    for r in runs:
        by_session[r["campaign"]].append(r)
    with warnings.catch_warnings():  # degenerate bootstrap samples (few, tied ratings)
        warnings.simplefilter("ignore")
        sessions = [
            _session_summary(rs, reference, n_resamples, confidence)
            for _, rs in sorted(by_session.items())
        ]
    unrated = sum(
        1
        for run in store.runs(session)
        if json.loads(run.get("extra") or "{}").get("driver_type") == "human"
        and run["run_id"] not in {r["run_id"] for r in runs}
    )
    return _clean(
        {
            "format": FORMAT,
            "confidence": confidence,
            "sessions": sessions,
            "unrated_human_runs": unrated,
        }
    )


# -- text and HTML --------------------------------------------------------------------------------
def _ci(ci: list | None, scale: float = 1.0, fmt: str = "{:+.2f}") -> str:
    if not ci or ci[0] is None:
        return "-"
    return f"[{fmt.format(scale * ci[0])}, {fmt.format(scale * ci[1])}]"


def _num(v: Any, fmt: str = "{:.3g}") -> str:
    return "-" if v is None else fmt.format(v)


def ratings_text(summary: dict[str, Any]) -> str:
    """Plain-text tables (what the CLI prints)."""
    out: list[str] = []
    if not summary["sessions"]:
        return "no rated runs in the store (drive a session: aerohandling drive --session FILE)"
    for s in summary["sessions"]:
        out.append(
            f"session {s['session']}: {s['rated_runs']} rated runs, drivers "
            f"{', '.join(s['drivers'])}; reference {s['reference']}"
        )
        out.append(f"{'attribute':<25} " + " ".join(f"{c:>22}" for c in s["configurations"]))
        for a in s["attributes"]:
            cells = []
            for c in s["configurations"]:
                r = next(x for x in s["ratings"] if x["configuration"] == c and x["attribute"] == a)
                cells.append(
                    f"{_num(r['mean'], '{:.2f}')} {_ci(r['ci95'], fmt='{:.1f}')} n={r['n']}"
                )
            out.append(f"{a:<25} " + " ".join(f"{c:>22}" for c in cells))
        out.append("")
        out.append(
            f"{'paired vs ' + s['reference']:<25} {'configuration':<16} {'d rating':>8} "
            f"{'95 % CI':>16} {'Wilcoxon p':>10} {'rating':>10}  primary metric: verdict"
        )
        for p in s["paired_ratings"]:
            ag = next(x for x in s["agreement"] if x["configuration"] == p["configuration"]
                      and x["attribute"] == p["attribute"])  # fmt: skip
            mv = f"{ag['primary_metric']}: {ag['metric_verdict']}" if ag["primary_metric"] else "-"
            if ag["agree"] is not None:
                mv += " (agrees)" if ag["agree"] else " (differs)"
            out.append(
                f"{p['attribute']:<25} {p['configuration']:<16} "
                f"{_num(p['mean_difference'], '{:+.2f}'):>8} {_ci(p['ci95']):>16} "
                f"{_num(p['wilcoxon_p'], '{:.3f}'):>10} {p['verdict']:>10}  {mv}"
            )
        out.append("")
        out.append(
            f"{'rating vs metric':<25} {'metric':<30} {'sign':>4} {'rho':>6} {'p':>6} {'n':>3} "
            f"{'':<13} {'rho_d':>6} {'p_d':>6} {'n_d':>3}"
        )
        for c in s["correlations"]:
            sign = {-1: "-", 1: "+", None: "?"}[c["expected_sign"]]
            out.append(
                f"{c['attribute']:<25} {c['metric']:<30} {sign:>4} {_num(c['rho'], '{:+.2f}'):>6} "
                f"{_num(c['p'], '{:.3f}'):>6} {c['n']:>3} {c['agreement']:<13} "
                f"{_num(c['rho_paired'], '{:+.2f}'):>6} {_num(c['p_paired'], '{:.3f}'):>6} "
                f"{c['n_pairs']:>3}"
            )
        out.append("")
    if summary.get("unrated_human_runs"):
        out.append(
            f"({summary['unrated_human_runs']} driven runs have no ratings and are left out)"
        )
    return "\n".join(out).rstrip()


VERDICT_COLOURS = {"improved": "#2e7d32", "worse": "#c62828"}
_NOTE = (
    "SAE J1441 1-10 ratings of blind runs (10 ideal, 5 borderline, 1 not acceptable; higher "
    "is better); objective metrics of the same runs; Spearman correlations over runs and over "
    "paired differences (d). Expected sign: '-' where a lower metric is better."
)


def _unit(u: str) -> str:
    return f"[{u}]" if u and u not in ("-", "1") else "[-]"


def _rating_plot(s: dict) -> Any:
    """Mean rating with its CI per attribute, one marker per configuration."""
    attrs, cfgs = s["attributes"], s["configurations"]
    fig = new_figure(10, 0.32 * len(attrs) * len(cfgs) + 1.5)
    ax = fig.add_subplot(111)
    off = np.linspace(0.2, -0.2, len(cfgs)) if len(cfgs) > 1 else np.zeros(1)
    for ci, cfg in enumerate(cfgs):
        ys, ms, los, his = [], [], [], []
        for ai, a in enumerate(attrs):
            r = next(x for x in s["ratings"] if x["configuration"] == cfg and x["attribute"] == a)
            if r["mean"] is None:
                continue
            lo, hi = r["ci95"] if r["ci95"][0] is not None else (r["mean"], r["mean"])
            ys.append(len(attrs) - 1 - ai + off[ci])
            ms.append(r["mean"])
            los.append(r["mean"] - lo)
            his.append(hi - r["mean"])
        ax.errorbar(ms, ys, xerr=[los, his], fmt="o", capsize=3, label=cfg)
    ax.set_yticks(range(len(attrs)), attrs[::-1])
    ax.set_xlim(0.5, 10.5)
    ax.set_xticks(range(1, 11))
    ax.set_xlabel("rating [SAE J1441 points, 1-10]")
    ax.grid(axis="x", color="0.9")
    ax.legend(fontsize=8, loc="best")
    conf = "95 %"
    return figure(
        fig,
        "Mean SAE J1441 rating (1-10) per attribute and configuration with its bootstrap "
        "confidence interval",
        f"Dot: mean over the rated runs (raters averaged per run); bar: bootstrap {conf} CI.",
    )


def _paired_plot(s: dict) -> Any:
    rows = s["paired_ratings"]
    if not rows:
        return None
    fig = new_figure(10, 0.5 * len(rows) + 1.5)
    ax = fig.add_subplot(111)
    several = len(s["configurations"]) > 2
    labels = []
    for i, p in enumerate(rows):
        y = len(rows) - 1 - i
        labels.append(p["attribute"] + (f" ({p['configuration']})" if several else ""))
        if p["mean_difference"] is None:
            continue
        c = VERDICT_COLOURS.get(p["verdict"], "#616161")
        lo, hi = p["ci95"]
        if lo is not None and hi is not None:
            ax.plot([lo, hi], [y, y], color=c, lw=2.2, solid_capstyle="butt")
        ax.plot([p["mean_difference"]], [y], "o", color=c, ms=7)
        ax.annotate(f"{p['verdict']}, n = {p['n_pairs']}", (p["mean_difference"], y),
                    xytext=(0, 7), textcoords="offset points", ha="center", fontsize=8.5,
                    color=c)  # fmt: skip
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(range(len(rows)), labels[::-1])
    ax.set_ylim(-0.7, len(rows) - 0.2)
    ax.set_xlabel(f"\u0394 rating (configuration \u2212 {s['reference']}) [J1441 points]")
    ax.margins(x=0.2)
    return figure(
        fig,
        f"Mean paired rating difference against {s['reference']} per attribute with its "
        "confidence interval and zero line",
        "Pairs: the same driver and block. Dot: mean difference; bar: bootstrap 95 % CI; "
        "'improved'/'worse' where the CI excludes zero. No perceptibility threshold is "
        "declared for the rating scale, so no band is drawn.",
    )


def _scatter_plot(s: dict, runs: list[dict[str, Any]]) -> Any:
    """Rating against the primary metric of each attribute, every rated run."""
    from matplotlib.ticker import MaxNLocator

    primary = {a["attribute"]: a["primary_metric"] for a in s["agreement"]}
    attrs = [a for a in s["attributes"] if primary.get(a) in METRICS]
    if not attrs or not runs:
        return None
    ncol = 2 if len(attrs) > 1 else 1
    nrow = -(-len(attrs) // ncol)
    fig = new_figure(10, 3.4 * nrow)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, a in zip(axes, attrs, strict=False):
        m = primary[a]
        for cfg in s["configurations"]:
            sel = [r for r in runs if r["configuration"] == cfg and a in r["ratings"]]
            x = [r["metrics"].get(m, np.nan) for r in sel]
            y = [r["ratings"][a] for r in sel]
            ax.plot(x, y, "o", ms=5, alpha=0.75, label=cfg)
        c = next((c for c in s["correlations"] if c["attribute"] == a and c["metric"] == m), None)
        rho = f", Spearman rho {fmt_num(c['rho'], '+.2f')}" if c and c["rho"] is not None else ""
        ax.set_title(f"{a}{rho}", fontsize=10)
        ax.set_xlabel(f"{m} {_unit(METRICS[m].unit)}")
        ax.set_ylabel("rating [J1441 points]")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=8)
    for ax in axes[len(attrs) :]:
        ax.set_visible(False)
    return figure(
        fig,
        "SAE J1441 rating against the attribute's primary objective metric, one dot per rated "
        "run, coloured by configuration",
        "Primary metric: the one the default campaign declares for the attribute.",
    )


def _rating_row(r: dict) -> list:
    return [r["configuration"], r["attribute"], num(fmt_num(r["mean"], ".2f")),
            num(fmt_ci(*r["ci95"], ".2f")), num(fmt_num(r["median"], ".1f")), r["n"]]  # fmt: skip


def _paired_row(p: dict, a: dict) -> list:
    return [p["attribute"], p["configuration"], num(fmt_num(p["mean_difference"], "+.2f")),
            num(fmt_ci(*p["ci95"], "+.2f")), num(fmt_p(p["wilcoxon_p"])),
            Cell(p["verdict"], p["verdict"]), a["primary_metric"] or "\u2013",
            Cell(a["metric_verdict"] or "\u2013", a["metric_verdict"] or "")]  # fmt: skip


def _metric_row(m: dict) -> list:
    u = m["unit"]
    dci = m.get("difference_ci95") or (None, None)
    cci = m.get("change_ci95") or (None, None)
    return [m["metric"], m["attribute"], m["configuration"],
            num(f"{fmt_num(m['mean'], unit=u)}\n{fmt_ci(*m['ci95'])}"),
            num(f"{fmt_num(m.get('difference'), '+.3g', u)}\n{fmt_ci(*dci, '+.3g')}"
                if "verdict" in m else "\u2013"),
            num(f"{fmt_pct(m.get('relative_change'))}\n{fmt_ci(*cci, '+.1f', pct=True)}"
                if "verdict" in m else "\u2013"),
            Cell(m.get("verdict", "reference"), m.get("verdict", ""))]  # fmt: skip


def _corr_row(c: dict) -> list:
    return [c["attribute"], c["metric"], _SIGN[c["expected_sign"]],
            num(fmt_num(c["rho"], "+.2f")), num(fmt_p(c["p"])), c["n"],
            Cell(c["agreement"], c["agreement"]), num(fmt_num(c["rho_paired"], "+.2f")),
            num(fmt_p(c["p_paired"])), c["n_pairs"],
            Cell(c["agreement_paired"], c["agreement_paired"])]  # fmt: skip


_SIGN = {-1: "-", 1: "+", None: "?"}


def ratings_html(summary: dict[str, Any], runs: list[dict[str, Any]] | None = None) -> str:
    """A self-contained HTML page: the tables of :func:`ratings_text` with plots (``runs``,
    from :func:`rated_runs`, adds the rating-against-metric scatter plots)."""
    page = Page("Subjective ratings beside the objective metrics", [Text(_NOTE, "note")])
    if not summary["sessions"]:
        page.lead.append(Text("No rated runs in the store."))
    for s in summary["sessions"]:
        title = f"Session {s['session']}"
        page.section(
            title,
            table(
                ("setting", "value"),
                [("rated runs", s["rated_runs"]), ("drivers", ", ".join(s["drivers"])),
                 ("configurations", ", ".join(s["configurations"])),
                 ("reference", s["reference"]),
                 ("attributes", ", ".join(s["attributes"]))],
            ),
        )  # fmt: skip
        page.section(
            f"{title}: ratings per configuration",
            _rating_plot(s),
            table(
                ("configuration", "attribute", "mean rating", "95 % CI", "median", "n"),
                [_rating_row(r) for r in s["ratings"]],
                "Ratings per configuration and attribute (J1441 points)",
            ),
        )
        head = ("attribute", "configuration", "mean \u0394 rating [points]", "95 % CI",
                "Wilcoxon p", "verdict", "primary metric", "metric verdict")  # fmt: skip
        rows = [_paired_row(p, a) for p, a in zip(s["paired_ratings"], s["agreement"], strict=True)]
        page.section(
            f"{title}: paired ratings against {s['reference']}",
            _paired_plot(s),
            table(head, rows, f"Paired rating differences (configuration \u2212 "
                  f"{s['reference']}, same driver and block) and the primary metric's verdict"),
        )  # fmt: skip
        have = {(m["metric"], m["attribute"]) for m in s["metrics"] if m["n"]}
        empty = sorted({m["metric"] for m in s["metrics"]} - {k[0] for k in have})
        shown = [m for m in s["metrics"] if (m["metric"], m["attribute"]) in have]
        sel = [m for m in shown if "verdict" in m] or shown
        refs = {(m["metric"], m["attribute"]): m for m in shown if "verdict" not in m}
        rows = []
        for m in sel:
            r = refs.get((m["metric"], m["attribute"]))
            if r is not None and "verdict" in m:
                rows.append(_metric_row(r))
            rows.append(_metric_row(m))
        page.section(
            f"{title}: objective metrics of the rated runs",
            table(
                ("metric", "attribute", "configuration", "mean [95 % CI]",
                 "\u0394 [95 % CI]", "relative change [95 % CI]", "verdict"),
                rows,
                f"Candidate metrics per attribute: each configuration beside {s['reference']}; "
                "\u0394: mean paired difference in the metric's unit",
            ),
            Text(f"Candidate metrics without a value in these runs, left out: "
                 f"{', '.join(empty)}.", "note") if empty else None,
        )  # fmt: skip
        head = ("attribute", "metric", "expected sign", "rho", "p", "n", "agreement", "rho d",
                "p d", "n d", "agreement d")  # fmt: skip
        page.section(
            f"{title}: ratings against metrics",
            _scatter_plot(s, [r for r in (runs or []) if r["campaign"] == s["session"]]),
            table(head, [_corr_row(c) for c in s["correlations"]],
                  "Spearman correlation of each rating with each candidate metric: over runs, "
                  "and over paired differences (d)"),
        )  # fmt: skip
    if summary.get("unrated_human_runs"):
        page.lead.append(
            Text(f"{summary['unrated_human_runs']} driven runs have no ratings and are left out.")
        )
    return render_page(page)


def write_ratings_report(
    out: str | Path,
    session: str | None = None,
    reference: str | None = None,
    n_resamples: int = 2000,
) -> dict[str, Any]:
    """Read ``out/results.sqlite``, write ``out/ratings.json`` and ``out/ratings.html``."""
    out_dir = Path(out)
    path = out_dir / "results.sqlite"
    if not path.is_file():
        raise ValueError(f"{path}: no results store there (drive a session into it first)")
    with ResultStore(path) as store:
        summary = ratings_summary(store, session, reference, n_resamples)
        runs = rated_runs(store, session)
    if session is not None and not summary["sessions"]:
        raise ValueError(f"{path}: no rated runs of session {session!r}")
    atomic_write_text(out_dir / "ratings.json", json.dumps(summary, indent=1))
    atomic_write_text(out_dir / "ratings.html", ratings_html(summary, runs))
    return summary


__all__ = ["FORMAT", "primary_metrics", "rated_runs", "ratings_html", "ratings_summary",
           "ratings_text", "write_ratings_report"]  # fmt: skip
