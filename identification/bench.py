"""Detection benchmark: inject each effect into synthetic data, identify, score.

For every effect of :data:`~.synth.FO_EFFECTS` (and for nothing, the false-positive runs) and
every condition (effect size, white or coloured noise, noise level, one or three speeds) a
bundle is generated (:func:`~.synth.forced_oscillation`) and identified with the model that
lacks exactly the injected effect. Scores:

* detection: at least one effect accepted;
* attribution: the first accepted effect is the injected one (confusion matrix rows: injected,
  columns: first accepted, ``none`` if nothing);
* extra: an accepted effect other than the injected one (a false addition);
* parameter error: relative error of the injected effect's main parameter;
* false positive (nothing injected): anything accepted; ``flagged``: residual not white.
"""

from __future__ import annotations

import itertools
import os
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .synth import FO_EFFECTS, LT_EFFECTS, VT_EFFECTS, forced_oscillation, load_series, vehicle_test

MAIN_PARAM = {
    "added_mass": "c_m",
    "aero_stiffness": "dG0",
    "aero_damping": "dG1",
    "time_delay": "tau_s",
    "first_order_lag": "tau_s",
    "sensor_resonance": "fn_hz",
    "nonlinear_stiffness": "k2",
    "offset": "offset",
    "drift": "rate_per_s",
    "coupling": "kappa",
    "periodic_disturbance": "f_hz",
    "coloured_disturbance": "fn_hz",
    ("vehicle_test", "sensor_bias"): "bias",
    ("vehicle_test", "time_delay"): "tau_s",
    ("vehicle_test", "tire_relaxation"): "sigma_m",
    ("vehicle_test", "first_order_lag"): "tau_s",
    ("vehicle_test", "coupling"): "kappa",
    ("vehicle_test", "drift"): "rate_per_s",
    ("vehicle_test", "steering_compliance"): "k_c",
    ("load_time_series", "periodic_disturbance"): "f_hz",
    ("load_time_series", "sensor_resonance"): "fn_hz",
    ("load_time_series", "coloured_disturbance"): "st",
    ("load_time_series", "drift"): "rate_per_s",
    ("load_time_series", "offset"): "max_abs_offset",
    ("load_time_series", "coupling"): "kappa",
}
SIZES = ("small", "large")
NOISES = ("white", "coloured")
LEVELS = (1.0, 2.0)
SPEEDS = ((40.0,), (30.0, 40.0, 50.0))


@dataclass(frozen=True)
class Trial:
    effect: str | None
    size: str
    noise: str
    level: float
    speeds: tuple[float, ...]
    seed: int
    kind: str = "forced_oscillation"


@dataclass
class Outcome:
    trial: Trial
    steps: list[tuple[str, str, dict]]
    white: bool
    seconds: float
    truth: dict

    @property
    def first(self) -> str:
        return self.steps[0][0] if self.steps else "none"

    @property
    def detected(self) -> bool:
        return bool(self.steps)

    @property
    def attributed(self) -> bool:
        return self.first == self.trial.effect

    @property
    def extra(self) -> bool:
        return any(e != self.trial.effect for e, _, _ in self.steps)

    def param_error(self) -> float | None:
        eff = self.trial.effect
        key = eff if self.trial.kind == "forced_oscillation" else (self.trial.kind, eff)
        if eff is None or key not in MAIN_PARAM:
            return None
        name = MAIN_PARAM[key]
        for e, _ch, pars in self.steps:
            if e == eff and name in pars and name in self.truth and self.truth[name]:
                return abs(pars[name] - self.truth[name]) / abs(self.truth[name])
        return None


def trials(
    effects: Iterable[str | None],
    per_condition: int = 1,
    sizes: Sequence[str] = SIZES,
    noises: Sequence[str] = NOISES,
    levels: Sequence[float] = LEVELS,
    speeds: Sequence[tuple[float, ...]] = SPEEDS,
    seed0: int = 0,
    half: bool = False,
) -> list[Trial]:
    """Trials over the factorial of conditions; ``half``: the 2^(4-1) half fraction
    (size x noise x level x speeds coded +-1 with product +1), which keeps every level of
    every factor equally often for the effect trials."""
    out = []
    k = seed0
    for eff in effects:
        for size, noise, level, sp in itertools.product(
            sizes if eff is not None else ("-",), noises, levels, speeds
        ):
            if half and eff is not None:
                code = [
                    sizes.index(size) if len(sizes) > 1 else 0,
                    noises.index(noise) if len(noises) > 1 else 0,
                    levels.index(level) if len(levels) > 1 else 0,
                    speeds.index(sp) if len(speeds) > 1 else 0,
                ]
                if len(sizes) > 1 and len(noises) > 1 and len(levels) > 1 and len(speeds) > 1:
                    if sum(code) % 2:
                        continue
            for _ in range(per_condition):
                out.append(Trial(eff, size, noise, level, sp, k))
                k += 1
    return out


def vehicle_trials(per_size: int = 3, n_null: int = 12, seed0: int = 200000) -> list[Trial]:
    """Vehicle tests: every VT effect x 2 sizes x ``per_size`` seeds, plus nulls."""
    out = []
    k = seed0
    for eff in list(VT_EFFECTS) + [None]:
        for size in SIZES if eff else ("-",):
            for _ in range(per_size if eff else n_null):
                out.append(Trial(eff, size, "white", 1.0, (), k, "vehicle_test"))
                k += 1
    return out


def load_trials(n_null: int = 8, seed0: int = 300000) -> list[Trial]:
    """Load series: every LT effect x 2 sizes x {one, three speeds}, plus nulls."""
    out = []
    k = seed0
    for eff in list(LT_EFFECTS) + [None]:
        for size in SIZES if eff else ("-",):
            for sp in SPEEDS:
                for _ in range(1 if eff else n_null // 2):
                    out.append(Trial(eff, size, "coloured", 1.0, sp, k, "load_time_series"))
                    k += 1
    return out


def _synthetic(tr: Trial):
    size = tr.size if tr.effect else "large"
    if tr.kind == "vehicle_test":
        return vehicle_test(tr.effect, size, tr.seed)
    if tr.kind == "load_time_series":
        return load_series(tr.effect, size, tr.speeds, tr.seed, duration=10.0)
    return forced_oscillation(tr.effect, size, tr.noise, tr.level, tr.speeds, tr.seed)


def run_trial(tr: Trial) -> Outcome:
    from .api import identify

    syn = _synthetic(tr)
    t0 = time.perf_counter()
    ident = identify(syn.bundle, syn.model)
    dt = time.perf_counter() - t0
    steps = [(s["effect"], s["channel"], s["parameters"]) for s in ident.report["steps"]]
    return Outcome(tr, steps, bool(ident.report["final"]["residual_white"]), dt, syn.truth)


def map_trials(fn: Callable[[Any], Any], items: Sequence[Any], workers: int | None = None):
    """``[fn(x) for x in items]`` in order, over ``workers`` processes (default min(2,
    cores); one: in this process). ``fn`` must be a module-level function."""
    workers = workers or min(2, os.cpu_count() or 1)
    if workers <= 1:
        return [fn(t) for t in items]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(fn, items, chunksize=1))


def run(trial_list: Sequence[Trial], workers: int | None = None) -> list[Outcome]:
    return map_trials(run_trial, trial_list, workers)


def summarize(outcomes: Sequence[Outcome], kind: str = "forced_oscillation") -> dict:
    outcomes = [o for o in outcomes if o.trial.kind == kind]
    by: dict[str | None, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        by[o.trial.effect].append(o)
    rows = {}
    for eff, os_ in by.items():
        errs = [e for e in (o.param_error() for o in os_) if e is not None]
        rows[eff or "none"] = {
            "n": len(os_),
            "detected": float(np.mean([o.detected for o in os_])),
            "attributed": float(np.mean([o.attributed for o in os_])) if eff else None,
            "extra": float(np.mean([o.extra for o in os_])) if eff else None,
            "median_param_error": float(np.median(errs)) if errs else None,
            "white": float(np.mean([o.white for o in os_])),
            "seconds": float(np.mean([o.seconds for o in os_])),
            "confusion": dict(Counter(o.first for o in os_)),
            "by_size": {
                s: float(np.mean([o.attributed for o in os_ if o.trial.size == s]))
                for s in SIZES
                if eff and any(o.trial.size == s for o in os_)
            },
        }
    return rows


def format_table(rows: dict) -> str:
    head = (
        "| injected | trials | detected | attributed (small/large) | extra effect | "
        "median param. error | residual white |\n|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for eff, r in rows.items():
        if eff == "none":
            continue
        bs = r["by_size"]
        lines.append(
            f"| {eff} | {r['n']} | {r['detected']:.0%} | {r['attributed']:.0%} "
            f"({bs.get('small', float('nan')):.0%}/{bs.get('large', float('nan')):.0%}) | "
            f"{r['extra']:.0%} | "
            + (f"{r['median_param_error']:.1%}" if r["median_param_error"] is not None else "-")
            + f" | {r['white']:.0%} |"
        )
    if "none" in rows:
        r = rows["none"]
        lines.append(
            f"| nothing (false positives) | {r['n']} | {r['detected']:.1%} | - | - | - | "
            f"{r['white']:.0%} |"
        )
    return "\n".join(lines)


def format_confusion(rows: dict) -> str:
    cols = list(dict.fromkeys(list(FO_EFFECTS) + list(VT_EFFECTS) + list(LT_EFFECTS))) + ["none"]
    present = [c for c in cols if any(c in r["confusion"] for r in rows.values())]
    abbrev = {c: c.replace("_", " ") for c in present}
    lines = [
        "| injected \\ first accepted | " + " | ".join(abbrev[c] for c in present) + " |",
        "|---" * (len(present) + 1) + "|",
    ]
    for eff, r in rows.items():
        lines.append(
            f"| {eff} | " + " | ".join(str(r["confusion"].get(c, "")) for c in present) + " |"
        )
    return "\n".join(lines)
