"""Detection benchmark on cases from the independent generators (:mod:`.independent`), scored
per data kind.

A trial is (kind, injected effect or ``None``, seed): the case is generated from its seed
alone, identified with :func:`~.api.identify` and the model the case names, and scored.
Trials run in a process pool (``workers``); each is a pure function of its seed, so the
result does not depend on the number of workers or the order.

Per data kind (:func:`summarize`):

* attribution per injected effect: the first accepted effect is the injected one (with the
  channel / target :data:`EXPECT` asks for), "named anywhere" (any accepted step names it) and
  "extra" (an accepted effect other than the injected one); a confusion table (rows:
  injected, columns: first accepted);
* parameter coverage: for every truth parameter of the injected effect, the first step
  naming the effect that reports that parameter (added mass: c_m on CZ and c_j on CMY are
  two steps) and, where it gives a 95 % interval, whether the interval covers the truth;
  the fraction with its two-sided 95 % Clopper-Pearson interval; steps naming the effect
  without an interval are counted apart (``no_interval``);
* false positives: the nulls with any accepted step, with the one-sided 95 % Clopper-Pearson
  upper bound (0 of n gives 1 - 0.05^(1/n), ~3/n);
* errors: a trial whose identification raised is NOT scored (neither a clean null nor a
  miss): it is left out of every n and counted in ``errors`` (per effect, nulls, kind);
* validation: accepted steps whose held-out free-run NRMSE got worse
  (``validation_nrmse_after > validation_nrmse_before``), and steps without a held-out value
  (``not_held_out``: families whose problem does not implement ``validation_error`` yet);
* wall time per trial, median (generation and identification apart).
"""

from __future__ import annotations

import math
import statistics
import time
import zlib
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from scipy import stats as sps

from .bench import map_trials
from .independent import EFFECTS_BY_KIND, FO, LT, VT, case

KINDS = (VT, FO, LT)
#: the accepted steps that count as naming the injected effect: (kind, effect) -> allowed
#: (channel, target prefix) pairs, None: any; effects not listed: any channel and target.
#: The heave nonlinearity must be on the heave input (the issue's failing case accepted a
#: pitch one instead); a load coupling is symmetric (CMZ on CY or CY on CMZ).
EXPECT: dict[tuple[str, str], tuple[tuple[str | None, str | None], ...]] = {
    (FO, "nonlinear_stiffness"): (("CZ", "z"),),
    (FO, "first_order_lag"): (("CZ", None),),
    # vehicle tests: the term's channel and target as the identifier names them (joint
    # problem "r+ay": each term names the output it acts on; branch vframe's make_terms)
    (VT, "sensor_bias"): (("r", "r"),),
    (VT, "coupling"): (("ay", "ax"),),
    (VT, "time_delay"): (("r", "delta_sw"),),
    (VT, "first_order_lag"): (("r", "r"),),
    (VT, "imu_misalignment"): (("r", "p"),),
    (LT, "coupling"): (("CMZ", "CY"), ("CY", "CMZ")),
}
#: other names an identifier may give an injected effect (kind, effect) -> names; empty
#: today: fill when the vocabulary names one of these effects otherwise
ALIASES: dict[tuple[str, str], tuple[str, ...]] = {}
#: default design: trials per injected effect and nulls per kind (the full benchmark, ~12 min
#: on 2 cores with today's per-trial costs: vehicle ~5 s, forced-oscillation null ~0.5 s and
#: effect ~2 s, load series ~0.5 s; 0 false positives of 100 / 300 nulls bound the rate at
#: 3.0 % / 1.0 %, one-sided 95 %)
PER_EFFECT = {VT: 8, FO: 8, LT: 8}
NULLS = {VT: 100, FO: 300, LT: 300}
SEED0 = {VT: 1_000_000, FO: 2_000_000, LT: 3_000_000}


@dataclass(frozen=True)
class Trial:
    kind: str
    effect: str | None
    seed: int


@dataclass
class Outcome:
    trial: Trial
    steps: list[dict[str, Any]]  # effect, channel, target, parameters, ci95, validation_*
    truth: dict[str, float]
    white: bool
    identify_s: float
    generate_s: float
    meta: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def first(self) -> str:
        return self.steps[0]["effect"] if self.steps else "none"

    def names(self, step: dict[str, Any]) -> bool:
        """Does ``step`` name the injected effect (with the expected channel / target)?"""
        kind, eff = self.trial.kind, self.trial.effect
        if eff is None:
            return False
        if step["effect"] != eff and step["effect"] not in ALIASES.get((kind, eff), ()):
            return False
        for ch, tgt in EXPECT.get((kind, eff), ((None, None),)):
            if (ch is None or step["channel"] == ch) and (
                tgt is None or str(step.get("target") or "").startswith(tgt)
            ):
                return True
        return False

    @property
    def attributed(self) -> bool:
        return bool(self.steps) and self.names(self.steps[0])

    @property
    def named(self) -> bool:
        return any(self.names(s) for s in self.steps)

    @property
    def extra(self) -> bool:
        return any(not self.names(s) for s in self.steps)

    def reporting_step(self, param: str) -> dict[str, Any] | None:
        """The first step naming the injected effect that reports ``param`` (the coverage of
        that parameter's interval)."""
        for s in self.steps:
            if self.names(s) and param in (s.get("parameters") or {}):
                return s
        return None

    def naming_step(self) -> dict[str, Any] | None:
        """The first step naming the injected effect in the channel / target its truth is
        stated for (the first pair of :data:`EXPECT`), for the coverage of its intervals."""
        exp = EXPECT.get((self.trial.kind, self.trial.effect or ""))
        for s in self.steps:
            if not self.names(s):
                continue
            if exp and exp[0][0] is not None and s["channel"] != exp[0][0]:
                continue
            return s
        return None


def trials(
    kinds: Iterable[str] = KINDS,
    per_effect: dict[str, int] | int | None = None,
    nulls: dict[str, int] | int | None = None,
    effects: dict[str, Sequence[str]] | None = None,
) -> list[Trial]:
    """The trial list: per kind, every effect (or ``effects[kind]``) x ``per_effect`` seeds
    plus ``nulls`` null cases; seeds fixed per (kind, effect, index) by :func:`effect_seed0`
    (a stable hash of the names: adding or removing an effect changes no other's seeds)."""

    def pick(v, kind, default):
        if v is None:
            return default[kind]
        return v if isinstance(v, int) else v.get(kind, default[kind])

    out = []
    for kind in kinds:
        effs = list(effects[kind]) if effects and kind in effects else list(EFFECTS_BY_KIND[kind])
        n_eff = pick(per_effect, kind, PER_EFFECT)
        for eff in sorted(EFFECTS_BY_KIND[kind]):
            if eff not in effs:
                continue
            s0 = effect_seed0(kind, eff)
            out += [Trial(kind, eff, s0 + i) for i in range(n_eff)]
        out += [Trial(kind, None, SEED0[kind] + i) for i in range(pick(nulls, kind, NULLS))]
    return out


def effect_seed0(kind: str, effect: str) -> int:
    """First seed of the trials of (``kind``, ``effect``): SEED0[kind] + 10 000 x (1 + the
    CRC-32 of ``"kind/effect"`` mod 99 991), so it depends on the names alone (the nulls use
    SEED0[kind] + i, i < 10 000; two effects of a kind colliding is checked in tests)."""
    h = zlib.crc32(f"{kind}/{effect}".encode()) % 99_991
    return SEED0[kind] + 10_000 * (1 + h)


def run_trial(tr: Trial) -> Outcome:
    """Generate and identify one trial (a failure is recorded, not raised)."""
    from .api import identify

    t0 = time.perf_counter()
    c = case(tr.kind, tr.effect, tr.seed)
    tg = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        rep = identify(c.bundle, c.model).report
    except Exception as err:  # noqa: BLE001  (a benchmark records what broke, then goes on)
        return Outcome(tr, [], c.truth, False, time.perf_counter() - t0, tg, _meta(c),
                       f"{type(err).__name__}: {err}")  # fmt: skip
    ti = time.perf_counter() - t0
    keys = ("effect", "channel", "target", "parameters", "ci95", "delta_bic",
            "validation_nrmse_before", "validation_nrmse_after")  # fmt: skip
    steps = [{k: s.get(k) for k in keys} for s in rep["steps"]]
    return Outcome(tr, steps, c.truth, bool(rep["final"]["residual_white"]), ti, tg, _meta(c))


def _meta(c: Any) -> dict[str, Any]:
    """The trial record's conditions: what the case drew, the base truths (vehicle, body)."""
    return {**c.meta, "base": dict(c.base), "model": c.model, "channel": c.channel}


def run(trial_list: Sequence[Trial], workers: int | None = None) -> list[Outcome]:
    """All trials, in order, over ``workers`` processes (default min(2, cores))."""
    return map_trials(run_trial, trial_list, workers)


# ------------------------------------------------------------------------------ statistics


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided Clopper-Pearson interval of a binomial proportion k / n."""
    if n == 0:
        return (0.0, 1.0)
    a = 1 - level
    lo = 0.0 if k == 0 else float(sps.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(sps.beta.ppf(1 - a / 2, k + 1, n - k))
    return (lo, hi)


def upper_bound(k: int, n: int, level: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound of k / n (0 of n: 1 - (1 - level)^(1/n))."""
    if n == 0:
        return 1.0
    return 1.0 if k == n else float(sps.beta.ppf(level, k + 1, n - k))


def _rate(k: int, n: int) -> dict[str, Any]:
    return {"k": k, "n": n, "rate": k / n if n else None, "ci95": list(clopper_pearson(k, n))}


def _covers(iv: Any, truth: float) -> bool | None:
    if not (isinstance(iv, (list, tuple)) and len(iv) == 2):
        return None
    lo, hi = iv
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    return lo <= truth <= hi


def summarize(outcomes: Sequence[Outcome], kind: str) -> dict[str, Any]:
    """The per-kind figures (see the module docstring); JSON-ready."""
    outs_all = [o for o in outcomes if o.trial.kind == kind]
    outs = [o for o in outs_all if o.error is None]  # an errored trial is not scored
    by: dict[str | None, list[Outcome]] = defaultdict(list)
    err_by: Counter = Counter(o.trial.effect for o in outs_all if o.error is not None)
    for o in outs_all:
        by.setdefault(o.trial.effect, [])
    for o in outs:
        by[o.trial.effect].append(o)
    effects = {}
    for eff in sorted(e for e in by if e is not None):
        os_ = by[eff]
        n = len(os_)
        cov: dict[str, dict[str, Any]] = {}
        no_iv: Counter = Counter()
        rel_err: dict[str, list[float]] = defaultdict(list)
        for o in os_:
            for p, tv in o.truth.items():
                s = o.reporting_step(p)
                if s is None:
                    continue
                val = s["parameters"][p]
                if tv:
                    rel_err[p].append(abs(val - tv) / abs(tv))
                c = _covers((s.get("ci95") or {}).get(p), tv)
                if c is None:
                    no_iv[p] += 1
                    continue
                d = cov.setdefault(p, {"k": 0, "n": 0})
                d["k"] += int(c)
                d["n"] += 1
        effects[eff] = {
            "n": n,
            "attributed": _rate(sum(o.attributed for o in os_), n),
            "named": _rate(sum(o.named for o in os_), n),
            "extra": _rate(sum(o.extra for o in os_), n),
            "confusion": dict(Counter(o.first for o in os_)),
            "coverage": {p: _rate(d["k"], d["n"]) for p, d in cov.items()},
            "no_interval": dict(no_iv),
            "median_rel_error": {p: statistics.median(v) for p, v in rel_err.items()},
            "errors": err_by[eff],
        }
    nulls = by.get(None, [])
    n0 = len(nulls)
    k0 = sum(bool(o.steps) for o in nulls)
    named = Counter(s["effect"] for o in nulls for s in o.steps)
    first = Counter(o.first for o in nulls)
    steps = [s for o in outs for s in o.steps]
    vb = [s for s in steps if s.get("validation_nrmse_before") is not None
          and s.get("validation_nrmse_after") is not None]  # fmt: skip
    worse = [s for s in vb if s["validation_nrmse_after"] > s["validation_nrmse_before"]]
    all_att = [o.attributed for e, os_ in by.items() if e is not None for o in os_]
    return {
        "trials": len(outs_all),
        "scored": len(outs),
        "errored": sum(err_by.values()),
        "effects": effects,
        "attributed_all": _rate(sum(all_att), len(all_att)),
        "nulls": {
            "n": n0,
            "false_positives": k0,
            "rate": k0 / n0 if n0 else None,
            "upper95": upper_bound(k0, n0) if n0 else None,
            "effects_named": dict(named),
            "first": dict(first),
            "errors": err_by[None],
        },
        "validation": {
            "accepted_steps": len(steps),
            "held_out": len(vb),
            "worse": len(worse),
            "not_held_out": len(steps) - len(vb),
        },
        "seconds_median": {
            "identify": statistics.median(o.identify_s for o in outs) if outs else None,
            "generate": statistics.median(o.generate_s for o in outs) if outs else None,
        },
        "seconds_total": sum(o.identify_s + o.generate_s for o in outs),
        "errors": [f"{o.trial.effect}/{o.trial.seed}: {o.error}" for o in outs_all if o.error][
            :10
        ],  # fmt: skip
    }


def outcome_rows(outcomes: Sequence[Outcome]) -> list[dict[str, Any]]:
    """Every trial, JSON-ready (the raw record the summary is computed from)."""
    return [
        {**asdict(o.trial), "first": o.first, "steps": o.steps, "truth": o.truth,
         "white": o.white, "identify_s": o.identify_s, "generate_s": o.generate_s,
         "meta": o.meta, "error": o.error}
        for o in outcomes
    ]  # fmt: skip


def outcomes_from_rows(rows: Sequence[dict[str, Any]]) -> list[Outcome]:
    """The outcomes back from :func:`outcome_rows` (re-score a saved run without rerunning)."""
    return [
        Outcome(Trial(r["kind"], r["effect"], r["seed"]), r["steps"], r["truth"], r["white"],
                r["identify_s"], r["generate_s"], r.get("meta") or {}, r.get("error"))
        for r in rows
    ]  # fmt: skip


# ------------------------------------------------------------------------------ text tables


def _pct(r: dict[str, Any] | None) -> str:
    if not r or r.get("rate") is None:
        return "-"
    return f"{r['rate']:.0%} ({r['k']}/{r['n']})"


def format_kind(summary: dict[str, Any]) -> str:
    """Markdown table of one kind: attribution, named, extra, coverage per parameter."""
    head = ("| injected | trials | errors (not scored) | first accepted = injected "
            "| named anywhere | extra effects | 95 % interval covers the truth |\n"
            "|---|---|---|---|---|---|---|")  # fmt: skip
    lines = [head]
    for eff, r in summary["effects"].items():
        cov = "; ".join(f"{p} {_pct(c)}" for p, c in r["coverage"].items()) or "-"
        if r["no_interval"]:
            cov += (
                " (no interval: " + ", ".join(f"{p} {k}" for p, k in r["no_interval"].items()) + ")"
            )
        lines.append(f"| {eff} | {r['n']} | {r.get('errors', 0)} | {_pct(r['attributed'])} | "
                     f"{_pct(r['named'])} | {_pct(r['extra'])} | {cov} |")  # fmt: skip
    nl = summary["nulls"]
    if nl["n"] or nl.get("errors"):
        named = ", ".join(f"{e} {k}" for e, k in sorted(nl["effects_named"].items())) or "-"
        ub = f"{nl['upper95']:.1%}" if nl.get("upper95") is not None else "-"
        lines.append(f"| nothing (false positives) | {nl['n']} | {nl.get('errors', 0)} | "
                     f"{nl['false_positives']} of {nl['n']}, upper bound {ub} | {named} | - "
                     "| - |")  # fmt: skip
    return "\n".join(lines)


def format_confusion(summary: dict[str, Any]) -> str:
    rows = {e: r["confusion"] for e, r in summary["effects"].items()}
    if summary["nulls"]["n"]:
        rows["nothing"] = summary["nulls"]["first"]
    cols = sorted({c for r in rows.values() for c in r if c != "none"}) + ["none"]
    head = " | ".join(c.replace("_", " ") for c in cols)
    lines = ["| injected \\ first accepted | " + head + " |", "|---" * (len(cols) + 1) + "|"]
    for e, r in rows.items():
        lines.append(f"| {e} | " + " | ".join(str(r.get(c, "")) for c in cols) + " |")
    return "\n".join(lines)
