"""Statistics and verdicts: bootstrap CIs per metric, paired relative changes, attributes.

- Per metric and group (configuration, driver, scenario): the mean over seeds and its
  bootstrap confidence interval (scipy.stats.bootstrap, BCa, percentile where BCa is
  degenerate).
- Per comparison against the reference configuration, paired by seed (common random
  numbers): the relative change of the mean, mean(x_cfg)/mean(x_ref) - 1, with a paired
  bootstrap CI.
- A verdict per attribute from the metric declared for it before the run: ``unchanged``
  whenever the CI contains zero; otherwise ``improved`` or ``worse`` by the metric's
  direction. Identical configurations give a zero change in every resample, hence
  ``unchanged`` on every attribute. A declared verdict that has no seed with finite values
  of both configurations is ``inconclusive`` with its ``reason``, never left out.

Resampling uses a fixed seed, so the same store gives the same numbers.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.stats import bootstrap

from aerohandling.evaluation.metrics import get_metric

from .campaign import ATTRIBUTES, CampaignSpec

SEED_VERDICT = {a: "improved" for a in ATTRIBUTES}
"""The seed's track test (four drivers, 120 km/h): with the combi-lamp VG every attribute was
rated better than baseline (seed §4.2.3)."""
SEED_CONFIGURATION = "combi_lamp_vg"


@dataclass(frozen=True)
class MetricSummary:
    configuration: str
    driver: str
    scenario: str
    metric: str
    unit: str
    mean: float
    ci95: tuple[float, float]
    n: int
    terminated: int


@dataclass(frozen=True)
class Verdict:
    attribute: str
    configuration: str
    reference: str
    driver: str
    verdict: str
    metric: str
    relative_change: float
    ci95: tuple[float, float]
    scenario: str
    n_pairs: int
    # the same comparison in the metric's unit: means over the paired seeds and the mean
    # paired difference (configuration - reference) with its bootstrap CI
    unit: str = ""
    reference_mean: float = float("nan")
    mean: float = float("nan")
    difference: float = float("nan")
    difference_ci95: tuple[float, float] = (float("nan"), float("nan"))
    reason: str = ""  # why an 'inconclusive' verdict could not be decided


#: fewest paired seeds (finite on both sides) that decide a verdict; below it a verdict is
#: ``inconclusive`` with its estimates shown: a bootstrap over 1-2 pairs has no real interval
MIN_PAIRS = 3


def _rng() -> np.random.Generator:
    return np.random.default_rng(20250101)


def mean_ci(x: np.ndarray, n_resamples: int, confidence: float) -> tuple[float, float, float]:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    m = float(x.mean())
    if x.size < 2 or np.all(x == x[0]):
        return m, m, m
    lo, hi = _bootstrap_ci((x,), np.mean, False, n_resamples, confidence)
    return m, lo, hi


def _bootstrap_ci(
    data: tuple[np.ndarray, ...], statistic, paired: bool, n_resamples: int, confidence: float
) -> tuple[float, float]:
    """BCa bootstrap CI, falling back to the percentile method where BCa is degenerate."""
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():  # a degenerate BCa is expected here: the fallback
            if method == "BCa":
                warnings.simplefilter("ignore", RuntimeWarning)  # DegenerateDataWarning too
            res = bootstrap(data, statistic, paired=paired, vectorized=True,
                            n_resamples=n_resamples, confidence_level=confidence,
                            method=method, random_state=_rng())  # fmt: skip
        lo, hi = res.confidence_interval
        if np.isfinite(lo) and np.isfinite(hi):
            return float(lo), float(hi)
    return float("nan"), float("nan")


def _rel(ref: np.ndarray, cfg: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(cfg, axis=axis) / np.mean(ref, axis=axis) - 1.0


def paired_relative_change(
    ref: np.ndarray, cfg: np.ndarray, n_resamples: int, confidence: float
) -> tuple[float, float, float]:
    """mean(cfg)/mean(ref) - 1 and its paired bootstrap CI (pairs: same seed)."""
    ref, cfg = np.asarray(ref, float), np.asarray(cfg, float)
    ok = np.isfinite(ref) & np.isfinite(cfg)
    ref, cfg = ref[ok], cfg[ok]
    if ref.size == 0 or ref.mean() == 0:
        return float("nan"), float("nan"), float("nan")
    change = float(_rel(ref, cfg))
    if ref.size < 2 or np.array_equal(ref, cfg):
        return change, change, change
    lo, hi = _bootstrap_ci((ref, cfg), _rel, True, n_resamples, confidence)
    return change, lo, hi


def decide(metric: str, lo: float, hi: float) -> str:
    if not (np.isfinite(lo) and np.isfinite(hi)):  # e.g. a reference mean of 0: no interval
        return "inconclusive"
    if lo <= 0.0 <= hi:
        return "unchanged"
    lower_better = get_metric(metric).lower_is_better
    decreased = hi < 0.0
    return "improved" if decreased == bool(lower_better) else "worse"


def _table(rows: list[dict[str, Any]]) -> dict[tuple, dict[int, float]]:
    out: dict[tuple, dict[int, float]] = defaultdict(dict)
    for r in rows:
        v = r["value"]
        out[(r["configuration"], r["driver"], r["scenario"], r["metric"])][r["seed"]] = (
            float("nan") if v is None else float(v)
        )
    return out


def summarise(spec: CampaignSpec, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Metric summaries, verdicts and the claims table from the store's metric rows."""
    table = _table(rows)
    term: dict[tuple, int] = defaultdict(int)
    seen: set[tuple] = set()
    for r in rows:
        k = (r["configuration"], r["driver"], r["scenario"], r["seed"])
        if k not in seen:
            seen.add(k)
            term[k[:3]] += int(r["terminated"])
    summaries = []
    for (cfg, drv, sc, metric), by_seed in sorted(table.items()):
        vals = np.array([by_seed[s] for s in sorted(by_seed)])
        m, lo, hi = mean_ci(vals, spec.bootstrap, spec.confidence)
        summaries.append(
            MetricSummary(
                cfg,
                drv,
                sc,
                metric,
                get_metric(metric).unit,
                m,
                (lo, hi),
                int(np.isfinite(vals).sum()),
                term[(cfg, drv, sc)],
            )
        )
    verdicts = []
    for attr, vs in spec.verdicts.items():
        for cfg in spec.configurations:
            if cfg == spec.reference:
                continue
            drivers = spec.scenarios[vs.scenario].drivers or list(spec.drivers)
            for drv in drivers:
                ref = table.get((spec.reference, drv, vs.scenario, vs.metric), {})
                cur = table.get((cfg, drv, vs.scenario, vs.metric), {})
                seeds = sorted(set(ref) & set(cur))
                x, y = np.array([ref[s] for s in seeds]), np.array([cur[s] for s in seeds])
                ok = np.isfinite(x) & np.isfinite(y)
                if not ok.any():  # declared, so reported: never silently dropped
                    verdicts.append(
                        _inconclusive(attr, cfg, spec.reference, drv, vs, len(seeds), ref, cur)
                    )
                    continue
                change, lo, hi = paired_relative_change(x, y, spec.bootstrap, spec.confidence)
                diff, dlo, dhi = mean_ci(y[ok] - x[ok], spec.bootstrap, spec.confidence)
                verdict, reason = decide(vs.metric, lo, hi), ""
                if int(ok.sum()) < MIN_PAIRS:  # the estimates stay, the decision does not
                    verdict = "inconclusive"
                    reason = (
                        f"only {int(ok.sum())} paired seed(s) with finite {vs.metric}; a "
                        f"verdict needs at least {MIN_PAIRS}"
                    )
                elif verdict == "inconclusive":
                    reason = (
                        f"the relative change of {vs.metric} has no finite interval (the "
                        f"reference mean {np.mean(x[ok]):.3g} is too close to zero)"
                    )
                verdicts.append(
                    Verdict(
                        attr,
                        cfg,
                        spec.reference,
                        drv,
                        verdict,
                        vs.metric,
                        change,
                        (lo, hi),
                        vs.scenario,
                        len(seeds),
                        get_metric(vs.metric).unit,
                        float(np.mean(x[ok])) if ok.any() else float("nan"),
                        float(np.mean(y[ok])) if ok.any() else float("nan"),
                        diff,
                        (dlo, dhi),
                        reason=reason,
                    )
                )
    claims = []
    for attr in spec.verdicts:
        row: dict[str, Any] = {"attribute": attr, "seed_subjective": SEED_VERDICT[attr]}
        for v in verdicts:
            if v.attribute == attr and v.configuration == SEED_CONFIGURATION:
                row[v.driver] = v.verdict
        claims.append(row)
    return {"metrics": summaries, "verdicts": verdicts, "claims": claims}


def _inconclusive(attr, cfg, reference, drv, vs, n_pairs, ref, cur) -> Verdict:
    if not ref or not cur:
        which = " and ".join(c for c, t in ((reference, ref), (cfg, cur)) if not t)
        reason = f"no stored value of {vs.metric} for {which} ({drv}, {vs.scenario})"
    elif not n_pairs:
        reason = f"no seed run with both {reference} and {cfg} ({drv}, {vs.scenario})"
    else:
        reason = (
            f"{vs.metric} is not finite on any of the {n_pairs} paired seeds (see the runs' "
            "metric_errors in the store)"
        )
    nan2 = (float("nan"), float("nan"))
    return Verdict(attr, cfg, reference, drv, "inconclusive", vs.metric, float("nan"), nan2,
                   vs.scenario, 0, get_metric(vs.metric).unit, reason=reason)  # fmt: skip


def claim_drivers(claims: list[dict[str, Any]]) -> list[str]:
    """The driver columns of a claims table (every key but the attribute and the seed's)."""
    return sorted({k for c in claims for k in c} - {"attribute", "seed_subjective"})


def summary_json(spec: CampaignSpec, summary: dict[str, Any]) -> dict[str, Any]:
    """The ``aerohandling-evaluation/1`` document (docs/data_formats.md §3)."""

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        out = {}
        for k, v in d.items():
            if isinstance(v, tuple):
                v = [None if not np.isfinite(x) else float(x) for x in v]
            elif isinstance(v, float) and not np.isfinite(v):
                v = None
            out[k] = v
        return out

    return {
        "format": "aerohandling-evaluation/1",
        "campaign": spec.name,
        "configurations": list(spec.configurations),
        "reference": spec.reference,
        "drivers": list(spec.drivers),
        "scenarios": list(spec.scenarios),
        "seeds": len(spec.seed_list),
        "confidence": spec.confidence,
        "metrics": [clean(asdict(m)) for m in summary["metrics"]],
        "verdicts": [clean(asdict(v)) for v in summary["verdicts"]],
        "claims": summary["claims"],
    }
