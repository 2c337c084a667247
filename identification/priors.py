"""Stated, overridable priors on the size of identified effects (issue #13 item 7).

A prior replaces a hard cap. Each is a range [lo, hi] of one quantity of one effect, keyed
``"effect.param"``, with a softness ``scale``: inside the range it costs nothing; a value at a
distance d outside it costs a BIC penalty (d / scale)^2 (minus twice the log-density of a flat
prior with Gaussian tails, relative to its top), so a candidate outside its prior needs that
much more evidence: it is accepted when dBIC + penalty < the acceptance threshold. Nothing is
rejected outright for its size; the report states, per candidate, the prior, the penalty and
whether the prior decided the outcome (accepted without it, rejected with it).

Defaults (quantities that are not a fitted parameter are derived, stated in the table)::

    key                         lo     hi    scale unit  quantity [est: why]
    added_mass.c_m, .c_j        0      5     0.5   -     coefficient (bluff bodies 0.2-2)
    aero_stiffness.rel_dG0      -0.5   0.5   0.25  -     dG0 / max(|static deriv.|, 0.1)
    aero_damping.dG1            -5     5     2.5   -     extra heave damping (QUM: -2.5)
    time_delay.tau_s            0      0.02  0.01  s     chain delay (DAQ: a few ms)
    first_order_lag.tau_s       0      0.02  0.01  s     chain lag (balance filters)
    nonlinear_stiffness.ratio   0      0.5   0.5   -     nonlinear / linear part at max q
    coupling.kappa              -0.3   0.3   0.3   -     balance crosstalk
    offset.offset               -0.2   0.2   0.1   -     zero shift (coefficient units)
    load_coupling.kappa         -10    10    5     -     regression on another load

The nonlinear-stiffness prior used to be the hard cap "nonlinear part over half the linear
one", which rejected a true 72 % nonlinearity; as a prior, such a value costs
((0.72 - 0.5) / 0.5)^2 = 0.19 BIC units.

Override with ``identify(..., priors={"nonlinear_stiffness.ratio": (0.0, 1.0)})`` (or
``(lo, hi, scale)``; ``scale`` defaults to half the range's width; ``None`` removes a prior).
The vehicle family uses the same machinery and argument (its keys are its own).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Prior:
    """Flat on [lo, hi], Gaussian tails of standard deviation ``scale`` outside."""

    lo: float
    hi: float
    scale: float
    unit: str = ""
    why: str = ""

    def penalty(self, value: float) -> float:
        """BIC penalty of ``value``: (distance outside [lo, hi] / scale)^2, 0 inside."""
        if not math.isfinite(value):
            return math.inf
        d = max(self.lo - value, value - self.hi, 0.0)
        return (d / self.scale) ** 2

    def describe(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}] {self.unit}".strip() + f" (tails {self.scale:g})"


DEFAULTS: dict[str, Prior] = {
    # [est] bluff bodies carry added-mass coefficients of order 0.2-2 (seed: 1.79, 0.61)
    "added_mass.c_m": Prior(0.0, 5.0, 0.5, "", "added-mass coefficient, heave"),
    "added_mass.c_j": Prior(0.0, 5.0, 0.5, "", "added-inertia coefficient, pitch"),
    # [est] a dynamic stiffness within half the static derivative
    "aero_stiffness.rel_dG0": Prior(-0.5, 0.5, 0.25, "", "dG0 over max(|static|, 0.1)"),
    # [est] the QUM heave damping of the example is -2.5
    "aero_damping.dG1": Prior(-5.0, 5.0, 2.5, "", "extra heave damping"),
    # [est] data-acquisition and filter delays of a few ms
    "time_delay.tau_s": Prior(0.0, 0.02, 0.01, "s", "measurement-chain delay"),
    "first_order_lag.tau_s": Prior(0.0, 0.02, 0.01, "s", "measurement-chain lag"),
    # [est] was the hard cap 0.5; a 72 % nonlinearity is physical (separation)
    "nonlinear_stiffness.ratio": Prior(0.0, 0.5, 0.5, "", "nonlinear / linear part"),
    # [est] balance crosstalk of a few tens of %
    "coupling.kappa": Prior(-0.3, 0.3, 0.3, "", "crosstalk (forced oscillation)"),
    "offset.offset": Prior(-0.2, 0.2, 0.1, "", "zero shift, coefficient units"),
    "load_coupling.kappa": Prior(-10.0, 10.0, 5.0, "", "regression on another load"),
}

PriorSpec = Mapping[str, "tuple | None"]

_active: contextvars.ContextVar[dict[str, Prior] | None] = contextvars.ContextVar(
    "aerohandling_identification_priors", default=None
)


def resolve(overrides: PriorSpec | None = None, defaults: Mapping[str, Prior] = DEFAULTS):
    """The prior table: ``defaults`` with ``overrides`` applied; a bad key or value is a
    ValueError that names it and what is allowed."""
    table = dict(defaults)
    for key, val in (overrides or {}).items():
        if not isinstance(key, str) or "." not in key:
            raise ValueError(
                f"priors: key {key!r} must be 'effect.param' (e.g. {next(iter(DEFAULTS))!r})"
            )
        if val is None:
            table.pop(key, None)
            continue
        if not isinstance(val, (tuple, list)) or len(val) not in (2, 3):
            raise ValueError(f"priors[{key!r}] = {val!r}: must be (lo, hi) or (lo, hi, scale)")
        try:
            lo, hi = float(val[0]), float(val[1])
            old = table.get(key)
            sc = float(val[2]) if len(val) == 3 else max((hi - lo) / 2, 1e-12)
        except (TypeError, ValueError):
            raise ValueError(f"priors[{key!r}] = {val!r}: the bounds must be numbers") from None
        if not (lo <= hi) or not sc > 0 or math.isnan(lo) or math.isnan(hi):
            raise ValueError(f"priors[{key!r}] = {val!r}: need lo <= hi and scale > 0")
        table[key] = Prior(lo, hi, sc, old.unit if old else "", "user prior")
    return table


@contextlib.contextmanager
def using(overrides: PriorSpec | None) -> Iterator[dict[str, Prior]]:
    """Make the resolved table the active one for the identification run inside."""
    tok = _active.set(resolve(overrides, {**DEFAULTS, **_extra}))
    try:
        yield _active.get()
    finally:
        _active.reset(tok)


_extra: dict[str, Prior] = {}


def register(key: str, prior: Prior) -> None:
    """Add a family's default prior (e.g. the vehicle family's keys)."""
    _extra[key] = prior


def active() -> dict[str, Prior]:
    t = _active.get()
    return t if t is not None else {**DEFAULTS, **_extra}


@dataclass(frozen=True)
class PriorCheck:
    """Outcome of one candidate's priors: the keys, values, penalties and the decision."""

    items: tuple[tuple[str, float, str, float], ...]  # (key, value, range text, penalty)
    penalty: float
    delta_bic: float
    threshold: float

    @property
    def passes(self) -> bool:
        return self.delta_bic + self.penalty < self.threshold

    @property
    def decided(self) -> bool:
        """The prior changed the outcome: without it the candidate passed this test."""
        return self.delta_bic < self.threshold and not self.passes

    def as_dict(self) -> dict:
        return {
            "priors": [
                {"key": k, "value": v, "range": r, "penalty": p} for k, v, r, p in self.items
            ],
            "penalty": self.penalty,
            "decided": self.decided,
        }

    def reason(self) -> str:
        bits = ", ".join(f"{k} = {v:.3g} outside {r} (+{p:.1f})" for k, v, r, p in self.items if p)
        return (
            f"prior: {bits}; dBIC {self.delta_bic:.1f} + penalty {self.penalty:.1f} not below "
            f"{self.threshold:g} (override with identify(..., priors=...))"
        )


def check(values: Mapping[str, float], delta_bic: float, threshold: float) -> PriorCheck:
    """Penalties of ``values`` (by prior key) under the active table; keys without a prior
    cost nothing."""
    table = active()
    items = []
    for key, v in values.items():
        pr = table.get(key)
        if pr is None:
            continue
        items.append((key, float(v), pr.describe(), pr.penalty(float(v))))
    pen = float(sum(i[3] for i in items))
    return PriorCheck(tuple(items), pen, float(delta_bic), float(threshold))
