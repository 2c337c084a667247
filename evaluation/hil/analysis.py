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

import html
import json
import warnings
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import spearmanr, wilcoxon

from aerohandling.core.files import atomic_write_text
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
                    if METRICS[name].lower_is_better is None:
                        verdict = "no direction"
                    elif len(both) < 2:
                        verdict = TOO_FEW
                    else:
                        verdict = decide(name, clo, chi)
                    row.update({"relative_change": ch, "change_ci95": (clo, chi),
                                "verdict": verdict, "n_pairs": len(both)})  # fmt: skip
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


_CSS = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.improved,.agrees{background:#d9f2d9} .worse,.disagrees{background:#f6d5d5}
.unchanged,.inconclusive{background:#f2f2f2} .note{color:#555;font-size:0.9em}
"""


def _table(head: list[str], rows: list[list[Any]], classes: list[str | None] | None = None) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = []
    for i, row in enumerate(rows):
        cls = (classes or [None] * len(rows))[i]
        tds = "".join(
            f'<td class="l">{html.escape(str(c))}</td>'
            if j == 0
            else f"<td>{html.escape(str(c))}</td>"
            for j, c in enumerate(row)
        )
        body.append(f'<tr class="{cls}">{tds}</tr>' if cls else f"<tr>{tds}</tr>")
    return f"<table><tr>{th}</tr>{''.join(body)}</table>"


_SIGN = {-1: "-", 1: "+", None: "?"}
_NOTE = (
    "<p class='note'>SAE J1441 1-10 ratings of blind runs (higher is better); objective metrics "
    "of the same runs; Spearman correlations over runs and over paired differences (d). "
    "Expected sign: '-' where a lower metric is better.</p>"
)


def _rating_row(r: dict) -> list:
    return [r["configuration"], r["attribute"], _num(r["mean"], "{:.2f}"),
            _ci(r["ci95"], fmt="{:.2f}"), _num(r["median"], "{:.1f}"), r["n"]]  # fmt: skip


def _paired_row(p: dict, a: dict) -> list:
    return [p["attribute"], p["configuration"], _num(p["mean_difference"], "{:+.2f}"),
            _ci(p["ci95"]), _num(p["wilcoxon_p"], "{:.3f}"), p["verdict"], a["primary_metric"],
            a["metric_verdict"]]  # fmt: skip


def _metric_row(m: dict) -> list:
    return [m["metric"], m["attribute"], m["configuration"], m["unit"],
            _num(m["mean"], "{:.4g}"), _ci(m["ci95"], fmt="{:.4g}"),
            _num(m.get("relative_change"), "{:+.1%}"), _ci(m.get("change_ci95"), 100, "{:+.1f}"),
            m.get("verdict", "")]  # fmt: skip


def _corr_row(c: dict) -> list:
    return [c["attribute"], c["metric"], _SIGN[c["expected_sign"]], _num(c["rho"], "{:+.2f}"),
            _num(c["p"], "{:.3f}"), c["n"], c["agreement"], _num(c["rho_paired"], "{:+.2f}"),
            _num(c["p_paired"], "{:.3f}"), c["n_pairs"], c["agreement_paired"]]  # fmt: skip


def ratings_html(summary: dict[str, Any]) -> str:
    """A self-contained HTML page of the same tables."""
    parts = [
        f"<!doctype html><meta charset='utf-8'><title>ratings</title><style>{_CSS}</style>",
        "<h1>Subjective ratings beside the objective metrics</h1>",
        _NOTE,
    ]
    for s in summary["sessions"]:
        parts.append(f"<h2>Session {html.escape(s['session'])}</h2>")
        parts.append(
            f"<p>{s['rated_runs']} rated runs; drivers {html.escape(', '.join(s['drivers']))}; "
            f"reference {html.escape(s['reference'])}</p>"
        )
        head = ["configuration", "attribute", "mean rating", "95 % CI", "median", "n"]
        parts.append(_table(head, [_rating_row(r) for r in s["ratings"]]))
        head = ["attribute", "configuration", "mean d rating", "95 % CI", "Wilcoxon p",
                "verdict", "primary metric", "metric verdict"]  # fmt: skip
        rows = [_paired_row(p, a) for p, a in zip(s["paired_ratings"], s["agreement"], strict=True)]
        parts.append(_table(head, rows, [p["verdict"] for p in s["paired_ratings"]]))
        head = ["metric", "attribute", "configuration", "unit", "mean", "95 % CI", "change",
                "change CI", "verdict"]  # fmt: skip
        rows = [_metric_row(m) for m in s["metrics"]]
        parts.append(_table(head, rows, [m.get("verdict") for m in s["metrics"]]))
        head = ["attribute", "metric", "sign", "rho", "p", "n", "agreement", "rho d", "p d", "n d",
                "agreement d"]  # fmt: skip
        rows = [_corr_row(c) for c in s["correlations"]]
        parts.append(_table(head, rows, [c["agreement"] for c in s["correlations"]]))
    return "\n".join(parts)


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
    if session is not None and not summary["sessions"]:
        raise ValueError(f"{path}: no rated runs of session {session!r}")
    atomic_write_text(out_dir / "ratings.json", json.dumps(summary, indent=1))
    atomic_write_text(out_dir / "ratings.html", ratings_html(summary))
    return summary


__all__ = ["FORMAT", "primary_metrics", "rated_runs", "ratings_html", "ratings_summary",
           "ratings_text", "write_ratings_report"]  # fmt: skip
