"""Model-agnostic machinery of the identification loop.

A *channel problem* (one measured output of one bundle under one base model) says:

* its observations, one array per run (:meth:`ChannelProblem.observations`);
* its structure: the base term and the effect terms (:class:`Term`), each with parameters
  (:class:`Param`), linear ones (columns of a design matrix) or nonlinear ones;
* :meth:`ChannelProblem.design`: for given nonlinear values, the fixed part ``y0`` and the
  design columns ``X`` of the prediction ``y0 + X beta`` (variable projection: the linear
  parameters are solved for, the nonlinear ones searched);
* :meth:`ChannelProblem.noise`: the noise model (whitening filter) the fit is judged with;
* :meth:`ChannelProblem.diagnose` and :meth:`ChannelProblem.candidates`: residual tests and
  the candidate effects that could explain what they find.

:func:`fit_channel` fits a structure by (generalised) least squares on whitened residuals and
returns parameters with HAC intervals, widened by the uncertainty of the problem's fixed
(e.g. static) parameters. :func:`close_loop` runs the loop fit -> diagnose -> try candidates ->
accept the best by the rule (delta-BIC < -10, interval excluding zero, plausible, and the
held-out free-run error of :meth:`ChannelProblem.validation_error` not worse) -> repeat.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import optimize, stats

from .stats import Noise, gram_pinv, hac_cov, lsq

Z95 = float(stats.norm.ppf(0.975))
ALPHA = 0.01  # level of every residual test (Holm-corrected per channel)
DBIC_MAX = -10.0  # a candidate must lower the BIC by more than 10
AMBIGUOUS = 10.0  # accepted rivals within this many BIC units are reported as alternatives
#: a candidate may not raise the held-out free-run NRMSE by more than this (relative): the
#: rule is "does not get worse"; the tolerance only absorbs round-off of the simulation
VALIDATION_TOL = 1e-9


@dataclass(frozen=True)
class Param:
    """One parameter of a term. ``linear`` ones are solved for; others are searched in
    [lower, upper] from the best point of ``grid`` (or ``init``)."""

    name: str
    init: float = 0.0
    lower: float = -np.inf
    upper: float = np.inf
    linear: bool = True
    grid: tuple[float, ...] = ()
    unit: str = ""


@dataclass(frozen=True)
class Term:
    """The base model or one effect (FORMAT.md §2 vocabulary name) on one channel.

    ``target`` says what the effect acts on (an input, a motion, another channel, ''),
    ``primary`` the parameter whose interval must exclude ``null`` for acceptance,
    ``noise`` whether the term changes the noise model, ``info`` free data for the problem.
    """

    effect: str
    channel: str
    target: str = ""
    params: tuple[Param, ...] = ()
    primary: str | None = None
    null: float = 0.0
    noise: bool = False
    info: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        return f"{self.effect}[{self.channel}{'/' + self.target if self.target else ''}]"

    def get(self, key: str, default: Any = None) -> Any:
        return dict(self.info).get(key, default)


@dataclass
class ChannelFit:
    """A fitted structure on one channel."""

    channel: str
    terms: tuple[Term, ...]
    names: list[tuple[int, str]]  # (term index, parameter name), in ``theta`` order
    theta: np.ndarray
    cov: np.ndarray  # HAC + fixed-parameter propagation
    cov_hac: np.ndarray
    prediction: list[np.ndarray]
    residual: list[np.ndarray]
    white: list[np.ndarray]
    noise: Noise
    rss: float
    n: int
    k: int
    bic: float
    identifiable: dict[tuple[int, str], bool] = field(default_factory=dict)
    condition: float = 1.0
    #: whitened-residual sensitivity to the fixed parameters after refitting (n_white, n_fixed)
    fixed_sens: np.ndarray | None = None
    fixed_cov: np.ndarray | None = None

    def split_white(self, a: np.ndarray) -> list[np.ndarray]:
        """Split an array over the whitened samples into per-run pieces."""
        idx = np.cumsum([0] + [w.shape[0] for w in self.white])
        return [a[i:j] for i, j in zip(idx[:-1], idx[1:], strict=True)]

    def value(self, term: int, name: str) -> float:
        return float(self.theta[self.names.index((term, name))])

    def std(self, term: int, name: str) -> float:
        i = self.names.index((term, name))
        return float(np.sqrt(max(self.cov[i, i], 0.0)))

    def ci95(self, term: int, name: str) -> tuple[float, float]:
        v, s = self.value(term, name), self.std(term, name)
        return v - Z95 * s, v + Z95 * s

    def term_values(self, term: int) -> dict[str, float]:
        return {n: float(self.theta[i]) for i, (t, n) in enumerate(self.names) if t == term}

    def term_index(self, effect: str, target: str | None = None) -> int | None:
        for i, t in enumerate(self.terms):
            if t.effect == effect and (target is None or t.target == target):
                return i
        return None


class ChannelProblem:
    """Interface of one channel under one base model (see the module docstring)."""

    channel: str = ""
    fs: float = 1.0
    #: re-estimate the noise model from the candidate's own residual this many times
    noise_refinements: int = 0
    #: Newey-West bandwidth (samples) of the interval covariance: how far the whitened
    #: residual may stay correlated (what the noise model leaves, e.g. slow sensor drift)
    hac_bandwidth: int = 2

    def observations(self) -> list[np.ndarray]:
        raise NotImplementedError

    def base_terms(self) -> tuple[Term, ...]:
        raise NotImplementedError

    def design(
        self, terms: Sequence[Term], nl: dict[tuple[int, str], float], fixed: np.ndarray | None
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """(y0 per run, X per run (n, n_lin)) for nonlinear values ``nl``; ``fixed``
        overrides the problem's fixed parameters (None: nominal)."""
        raise NotImplementedError

    def noise(
        self,
        terms: Sequence[Term],
        nl: dict[tuple[int, str], float],
        residual: list[np.ndarray] | None,
        base: Noise | None,
    ) -> Noise:
        raise NotImplementedError

    def fixed(self) -> tuple[np.ndarray, np.ndarray]:
        """(nominal fixed parameters, their covariance); empty if none."""
        return np.zeros(0), np.zeros((0, 0))

    def noise_params(self, noise: Noise) -> int:
        return noise.order

    def diagnose(self, fit: ChannelFit) -> Diagnosis:
        """Residual tests of ``fit`` (one Holm family per channel at ``ALPHA``)."""
        raise NotImplementedError

    def candidates(self, fit: ChannelFit, diagnosis: Diagnosis) -> list[Term]:
        """Effect terms (not yet in ``fit``) that could explain what ``diagnosis`` found."""
        raise NotImplementedError

    def plausible(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        """(sign and size of term ``ti`` plausible, why not)."""
        raise NotImplementedError

    def identifiability(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        """Model-specific identifiability of term ``ti`` beyond the design rank that
        :func:`fit_channel` checks (e.g. confounders the model does not hold): (ok, why not).
        Default: nothing beyond the rank."""
        return True, ""

    def validation_error(self, fit: ChannelFit) -> float | None:
        """Free-run (simulation) NRMSE of ``fit`` on the held-out validation part of the
        bundle, which the fit never saw; None where the problem holds nothing out. A
        candidate whose validation error is higher than the current model's is not accepted
        (:func:`close_loop`), however much it lowers the BIC on the estimation part."""
        return None


def _split(terms: Sequence[Term]) -> tuple[list[tuple[int, Param]], list[tuple[int, Param]]]:
    lin, nl = [], []
    for i, t in enumerate(terms):
        for p in t.params:
            (lin if p.linear else nl).append((i, p))
    return lin, nl


def fit_channel(
    problem: ChannelProblem,
    terms: Sequence[Term],
    noise: Noise | None = None,
    start: dict[tuple[int, str], float] | None = None,
    propagate_fixed: bool = True,
) -> ChannelFit:
    """Fit ``terms`` to ``problem`` by least squares on whitened residuals.

    Linear parameters are solved exactly for each trial of the nonlinear ones (variable
    projection); the nonlinear ones start from the best point of their grids and are refined
    with a bounded trust-region solver. The interval covariance is the Newey-West sandwich of
    the whitened residual (robust to what whitening leaves) plus, by a Gauss-Newton
    sensitivity, the covariance of the problem's fixed parameters.
    """
    terms = tuple(terms)
    y = problem.observations()
    lin, nl = _split(terms)
    nl_keys = [(i, p.name) for i, p in nl]
    noise_dep = any(t.noise for t in terms)
    start = start or {}

    def get_noise(nlv: dict, resid: list[np.ndarray] | None) -> Noise:
        if noise is not None and not noise_dep:
            return noise
        return problem.noise(terms, nlv, resid, noise)

    fixed_noise: list[Noise | None] = [None if noise_dep else get_noise({}, None)]
    lens0: list[int] = []  # per-run whitened lengths of the first trial (noise-model terms)

    def solve(x_nl: np.ndarray, fixed: np.ndarray | None = None, nz: Noise | None = None):
        nlv = dict(zip(nl_keys, map(float, x_nl), strict=True))
        y0, X = problem.design(terms, nlv, fixed)
        nzm = nz or fixed_noise[0] or get_noise(nlv, None)
        bad = not all(np.all(np.isfinite(a)) for a in y0) or not all(
            np.all(np.isfinite(a)) for a in X
        )
        if bad:  # a trial point where the model diverges: a large, finite residual
            y0 = [np.full_like(a, 1e3 * (np.std(a) + 1.0)) for a in y]
            X = [np.zeros_like(a) for a in X]
        rw = np.concatenate(nzm.whiten_all([a - b for a, b in zip(y, y0, strict=True)]))
        if lin:
            Xw = np.vstack(nzm.whiten_all(X))
        if noise_dep:
            # a noise-model parameter may change the whitening filter's order, and with it
            # the start-up samples dropped: every trial is cut to the first one's lengths
            if not lens0:
                lens0.extend(max(a.size - nzm.lag, 0) for a in y)
            if rw.size != sum(lens0):
                rw = _aligned(rw, y, lens0)
                if lin:
                    Xw = _aligned(Xw, y, lens0)
        if lin:
            with np.errstate(over="ignore", invalid="ignore"):
                beta = lsq(Xw, rw)
            if not np.all(np.isfinite(beta)):
                beta = np.zeros(Xw.shape[1])
            r = rw - Xw @ beta
        else:
            Xw = np.zeros((rw.size, 0))
            beta = np.zeros(0)
            r = rw
        return r, beta, nlv, y0, X, nzm, Xw

    x0 = np.array([start.get(k, p.init) for k, (_, p) in zip(nl_keys, nl, strict=True)], float)
    lo = np.array([p.lower for _, p in nl], float)
    hi = np.array([p.upper for _, p in nl], float)
    for _round in range(problem.noise_refinements + 1):
        if nl:
            # coarse search over the grids (cartesian for up to two parameters)
            grids = [list(p.grid) or [x0[j]] for j, (_, p) in enumerate(nl)]
            if any(k in start for k in nl_keys):
                grids = [[x0[j]] + g for j, g in enumerate(grids)]
            pts = [x0]
            if int(np.prod([len(g) for g in grids])) <= 48:
                mesh = np.meshgrid(*grids, indexing="ij")
                pts += [np.array(m) for m in zip(*[g.ravel() for g in mesh], strict=True)]
            else:
                pts += [
                    np.array([g[min(i, len(g) - 1)] for g in grids])
                    for i in range(max(map(len, grids)))
                ]
            best = None
            for pt in pts:
                pt = np.clip(pt, lo, hi)
                r = solve(pt)[0]
                c = float(r @ r)
                if best is None or c < best[0]:
                    best = (c, pt)
            xb = best[1]
            span = np.where(np.isfinite(hi - lo), hi - lo, np.maximum(np.abs(xb), 1.0))
            xb = np.clip(xb, lo + 1e-9 * span, hi - 1e-9 * span)
            res = optimize.least_squares(
                lambda x: solve(x)[0],
                xb,
                bounds=(lo, hi),
                method="trf",
                x_scale=np.maximum(np.abs(xb), 1e-3 * span),
                xtol=1e-8,
                ftol=1e-9,
                max_nfev=60,
            )
            x_nl = res.x
        else:
            x_nl = np.zeros(0)
        r, beta, nlv, y0, X, nzm, Xw = solve(x_nl)
        if problem.noise_refinements and _round < problem.noise_refinements:
            resid = _residuals(y, y0, X, beta)
            fixed_noise[0] = problem.noise(terms, nlv, resid, nzm)
            x0 = x_nl

    # full Jacobian of the whitened residual: linear columns -Xw, nonlinear by differences
    J_cols = [-Xw[:, j] for j in range(Xw.shape[1])]
    for j in range(len(nl)):
        h = max(1e-6 * abs(x_nl[j]), 1e-9)
        xp = x_nl.copy()
        xm = x_nl.copy()
        xp[j] = min(x_nl[j] + h, hi[j])
        xm[j] = max(x_nl[j] - h, lo[j])
        nzf = (lambda v: problem.noise(terms, v, None, noise)) if noise_dep else None
        rp = _resid_fixed_beta(problem, terms, nl_keys, xp, beta, y, nzm, noise_fn=nzf)
        rm = _resid_fixed_beta(problem, terms, nl_keys, xm, beta, y, nzm, noise_fn=nzf)
        if noise_dep and lens0:
            # a noise-model parameter may move the whitening filter's order (its start-up
            # samples) between the two points: compare each run's whitened tail
            rp = _aligned(rp, y, lens0) if rp.size != r.size else rp
            rm = _aligned(rm, y, lens0) if rm.size != r.size else rm
        J_cols.append((rp - rm) / (xp[j] - xm[j]))
    names = [(i, p.name) for i, p in lin] + nl_keys
    theta = np.r_[beta, x_nl]
    k = len(names)
    J = np.column_stack(J_cols) if J_cols else np.zeros((r.size, 0))
    lens = list(lens0) if (noise_dep and lens0) else [max(a.size - nzm.lag, 0) for a in y]
    bounds_idx = np.cumsum([0] + lens)
    J_segs = [J[a:b] for a, b in zip(bounds_idx[:-1], bounds_idx[1:], strict=True)]
    r_segs = [r[a:b] for a, b in zip(bounds_idx[:-1], bounds_idx[1:], strict=True)]
    ident: dict[tuple[int, str], bool] = {}
    cond = 1.0
    if k:
        colnorm = np.sqrt(np.sum(J**2, axis=0))
        colnorm[colnorm == 0] = 1.0
        ev = np.linalg.eigvalsh((J / colnorm).T @ (J / colnorm))
        cond = float(np.sqrt(ev[-1] / max(ev[0], 1e-300)))
        cov_h = hac_cov(J_segs, r_segs, bandwidth=problem.hac_bandwidth)
        # identifiability: a parameter is not identifiable if it is (almost) a combination
        # of the others -> variance inflation beyond 1e6
        JtJ = (J / colnorm).T @ (J / colnorm)
        w_, V_ = np.linalg.eigh(JtJ)
        if w_.min() <= 1e-12 * max(w_.max(), 1e-300):
            vif = np.where(
                np.abs(V_[:, w_ <= 1e-12 * max(w_.max(), 1e-300)]).max(axis=1) > 1e-3, np.inf, 1.0
            )
        else:
            vif = np.diag((V_ / w_) @ V_.T)
        for j, nm in enumerate(names):
            ident[nm] = bool(np.isfinite(vif[j]) and vif[j] < 1e6 and colnorm[j] > 0)
    else:
        cov_h = np.zeros((0, 0))
    cov = cov_h.copy()
    fx, fcov = problem.fixed()
    sens = np.zeros((r.size, fx.size))
    if propagate_fixed and fx.size:
        # whitened-residual sensitivity to the fixed parameters, R = dr/dfixed; the fitted
        # parameters follow by one Gauss-Newton step, d theta/d fixed = -(J'J)^-1 J' R, and
        # the residual that remains, (I - J (J'J)^-1 J') R, is what the diagnosis must
        # allow for (the fixed parameters are measured, not known)
        sd = np.sqrt(np.maximum(np.diag(fcov), 0))
        R = np.zeros((r.size, fx.size))
        for j in range(fx.size):
            if sd[j] == 0:
                continue
            h = sd[j]
            fp = fx.copy()
            fp[j] += h
            rf = _resid_fixed_beta(problem, terms, nl_keys, x_nl, beta, y, nzm, fp)
            if rf.size != r.size and lens0:
                rf = _aligned(rf, y, lens0)
            R[:, j] = (rf - r) / h
        if k:
            JtJ_inv = gram_pinv(J)
            D = -JtJ_inv @ (J.T @ R)
            cov = cov + D @ fcov @ D.T
            sens = R + J @ D
        else:
            sens = R
    pred = [a + (b @ beta if beta.size else 0.0) for a, b in zip(y0, X, strict=True)]
    resid = [a - b for a, b in zip(y, pred, strict=True)]
    rss = float(r @ r)
    n = int(r.size)
    kk = k + problem.noise_params(nzm) + sum(int(t.get("extra_k", 0)) for t in terms)
    # BIC on a common sample count (all samples): models whose whitening filters drop
    # different start-up samples stay comparable (per-sample likelihood x N)
    n_all = int(sum(a.size for a in y))
    return ChannelFit(
        channel=problem.channel,
        terms=terms,
        names=names,
        theta=theta,
        cov=cov,
        cov_hac=cov_h,
        prediction=pred,
        residual=resid,
        white=nzm.whiten_all(resid),
        noise=nzm,
        rss=rss,
        n=n,
        k=kk,
        bic=n_all * float(np.log(max(rss, 1e-300) / n)) + kk * float(np.log(n_all)),
        identifiable=ident,
        condition=cond,
        fixed_sens=sens,
        fixed_cov=fcov,
    )


def _aligned(w: np.ndarray, y: list[np.ndarray], lens: list[int]) -> np.ndarray:
    """Whitened residual ``w`` (runs concatenated, each run's start-up samples dropped by a
    filter of unknown order) cut or zero-padded per run at its start to ``lens`` samples."""
    n_w = w.shape[0]
    lag = (sum(a.size for a in y) - n_w) // max(len(y), 1)  # the same order for every run
    out, i = [], 0
    for a, n in zip(y, lens, strict=True):
        m = max(a.size - lag, 0)
        seg = w[i : i + m]
        i += m
        if seg.shape[0] >= n:
            out.append(seg[seg.shape[0] - n :])
        else:
            out.append(np.concatenate([np.zeros((n - seg.shape[0],) + seg.shape[1:]), seg]))
    return np.concatenate(out) if out else w


def _residuals(y, y0, X, beta) -> list[np.ndarray]:
    return [a - b - (c @ beta if beta.size else 0.0) for a, b, c in zip(y, y0, X, strict=True)]


def _resid_fixed_beta(
    problem, terms, nl_keys, x_nl, beta, y, nzm, fixed=None, noise_fn=None
) -> np.ndarray:
    nlv = dict(zip(nl_keys, map(float, x_nl), strict=True))
    y0, X = problem.design(terms, nlv, fixed)
    if noise_fn is not None:
        nzm = noise_fn(nlv)
    return np.concatenate(nzm.whiten_all(_residuals(y, y0, X, beta)))


# ----------------------------------------------------------------------------- diagnosis


@dataclass(frozen=True)
class Finding:
    """Residual structure a test found: ``family`` says which kind of candidate may explain it
    (forcing, mean, trend, spectral, whiteness, input)."""

    family: str
    channel: str
    description: str
    p_value: float
    frequency_hz: float | None = None
    run: str | None = None
    extra: tuple[tuple[str, Any], ...] = ()


@dataclass
class Diagnosis:
    channel: str
    findings: list[Finding]
    tests: dict[str, float]
    arrays: dict[str, Any] = field(default_factory=dict)

    @property
    def white(self) -> bool:
        return not self.findings

    def families(self) -> set[str]:
        return {f.family for f in self.findings}


# ----------------------------------------------------------------------------- the loop


@dataclass
class Attempt:
    """One candidate tried in one round."""

    round: int
    term: Term
    fit: ChannelFit | None
    delta_bic: float
    accepted: bool
    reason: str
    params: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    #: held-out free-run NRMSE of the current model and of the candidate (None: no hold-out)
    validation_before: float | None = None
    validation_after: float | None = None


@dataclass
class Step:
    term: Term
    fit_before: ChannelFit
    fit_after: ChannelFit
    diag_before: Diagnosis
    delta_bic: float
    params: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    #: other accepted candidates of the same round within ``AMBIGUOUS`` of the chosen dBIC
    alternatives: list[tuple[str, str, float]] = field(default_factory=list)
    #: held-out free-run NRMSE before and after the step (None: the problem holds nothing out)
    validation_before: float | None = None
    validation_after: float | None = None


@dataclass
class LoopResult:
    base: dict[str, ChannelFit]
    base_diag: dict[str, Diagnosis]
    final: dict[str, ChannelFit]
    final_diag: dict[str, Diagnosis]
    steps: list[Step]
    attempts: list[Attempt]


Judge = Callable[[ChannelProblem, ChannelFit, ChannelFit, int], tuple[bool, str]]


def judge_candidate(
    problem: ChannelProblem,
    cur: ChannelFit,
    cand: ChannelFit,
    ti: int,
    dbic_max: float = DBIC_MAX,
) -> tuple[bool, float, str]:
    """The acceptance rule: delta-BIC < ``dbic_max``, the primary parameter identifiable and
    its 95 % interval excluding the null value, and the problem's plausibility check."""
    term = cand.terms[ti]
    dbic = cand.bic - cur.bic
    if not all(cand.identifiable.get((ti, p.name), True) for p in term.params):
        bad = [p.name for p in term.params if not cand.identifiable.get((ti, p.name), True)]
        return False, dbic, f"not identifiable: {', '.join(bad)} (design rank-deficient)"
    ok, why = problem.identifiability(cand, ti)
    if not ok:
        return False, dbic, f"not identifiable: {why}"
    if not dbic < dbic_max:
        return False, dbic, f"delta-BIC {dbic:.1f} not below {dbic_max:g}"
    if term.primary is not None:
        lo, hi = cand.ci95(ti, term.primary)
        if lo <= term.null <= hi:
            return (
                False,
                dbic,
                f"95 % interval of {term.primary} [{lo:.3g}, {hi:.3g}] contains {term.null:g}",
            )
    # the same rule on the Wald statistic with the full (HAC + fixed-parameter) covariance:
    # a likelihood ratio on whitened residuals ignores that the fixed (static) parameters are
    # themselves estimates, which a correction to them (offset, stiffness) would exploit
    dbic_w = wald_dbic(cand, ti)
    if dbic_w is not None and not dbic_w < dbic_max:
        return (
            False,
            dbic,
            (
                f"Wald delta-BIC {dbic_w:.1f} (HAC + fixed-parameter covariance) not below "
                f"{dbic_max:g}"
            ),
        )
    ok, why = problem.plausible(cand, ti)
    if not ok:
        return False, dbic, f"implausible: {why}"
    return True, dbic, "accepted"


def wald_dbic(cand: ChannelFit, ti: int) -> float | None:
    """-W + k log N for the parameters of term ``ti`` (W the Wald statistic against the
    null with the full covariance); None for noise-model terms."""
    term = cand.terms[ti]
    if term.noise:
        return None
    lin = [
        j
        for j, (i, n) in enumerate(cand.names)
        if i == ti and any(p.name == n and p.linear for p in term.params)
    ]
    if term.primary is not None and not lin:
        lin = [cand.names.index((ti, term.primary))]
    if not lin:
        return None
    null = term.null if (term.primary is not None and len(lin) == 1) else 0.0
    v = cand.theta[lin] - null
    w = float(v @ gram_pinv_small(cand.cov[np.ix_(lin, lin)]) @ v)
    return -w + len(term.params) * float(np.log(max(cand.n, 2)))


def gram_pinv_small(C: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(np.atleast_2d(C))
    keep = w > 1e-12 * max(w.max(), 1e-300)
    return (V[:, keep] / w[keep]) @ V[:, keep].T


def close_loop(
    problems: Sequence[ChannelProblem],
    max_steps: int = 8,
    dbic_max: float = DBIC_MAX,
    log: Callable[[str], None] | None = None,
) -> LoopResult:
    """Fit the base of every channel, then repeatedly try the candidates the diagnosis calls
    for and apply the single best accepted one, until every residual is white or nothing is
    accepted (the problems' ``diagnose``, ``candidates`` and ``plausible``, see
    :class:`ChannelProblem`)."""
    fits: dict[str, ChannelFit] = {}
    diags: dict[str, Diagnosis] = {}
    by_ch = {p.channel: p for p in problems}
    for p in problems:
        fits[p.channel] = fit_channel(p, p.base_terms())
        diags[p.channel] = p.diagnose(fits[p.channel])
    base = dict(fits)
    base_diag = dict(diags)
    steps: list[Step] = []
    attempts: list[Attempt] = []
    cache: dict[str, tuple | None] = {}
    val_cur: dict[str, float | None] = {}  # held-out error of the current model per channel
    accepted_round: dict[str, list[tuple[Term, float]]] = {}
    rnd = 0
    while len(steps) < max_steps:
        rnd += 1
        for ch, p in by_ch.items():
            if ch in cache:
                continue
            cache[ch] = None
            accepted_round[ch] = []
            cur, dg = fits[ch], diags[ch]
            if dg.white:
                continue
            passed: list[tuple] = []
            for term in p.candidates(cur, dg):
                terms = cur.terms + (term,)
                start = {(i, n): cur.theta[j] for j, (i, n) in enumerate(cur.names)}
                try:
                    cf = fit_channel(p, terms, noise=cur.noise, start=start)
                except (np.linalg.LinAlgError, ValueError, FloatingPointError) as err:
                    attempts.append(Attempt(rnd, term, None, math.inf, False, str(err), {}, {}))
                    continue
                ti = len(terms) - 1
                ok, dbic, why = judge_candidate(p, cur, cf, ti, dbic_max)
                v_before = v_after = None
                if ok:
                    if ch not in val_cur:
                        val_cur[ch] = p.validation_error(cur)
                    v_before = val_cur[ch]
                    v_after = p.validation_error(cf) if v_before is not None else None
                    if v_after is not None and not v_after <= v_before * (1 + VALIDATION_TOL):
                        ok = False
                        why = (
                            f"held-out free-run NRMSE worse: {v_before:.4g} -> {v_after:.4g} "
                            f"(dBIC {dbic:.1f} on the estimation part)"
                        )
                vals = cf.term_values(ti)
                cis = {n: cf.ci95(ti, n) for n in vals}
                attempts.append(Attempt(rnd, term, cf, dbic, ok, why, vals, cis, v_before, v_after))
                if log:
                    log(f"  round {rnd} {term.label}: dBIC {dbic:.1f} -> {why}")
                if ok:
                    accepted_round[ch].append((term, dbic))
                    passed.append((cf, dbic, ti, vals, cis, v_before, v_after))
            cache[ch] = _choose(passed)
        choice = None
        for ch, b in cache.items():
            if b is not None and (choice is None or b[1] < choice[1][1]):
                choice = (ch, b)
        if choice is None:
            break
        ch, (cf, dbic, ti, vals, cis, v_before, v_after) = choice
        p = by_ch[ch]
        alts = [
            (t.effect, t.target, d)
            for t, d in accepted_round.get(ch, [])
            if t is not cf.terms[ti] and d - dbic < AMBIGUOUS
        ]
        steps.append(
            Step(cf.terms[ti], fits[ch], cf, diags[ch], dbic, vals, cis, alts, v_before, v_after)
        )
        fits[ch] = cf
        diags[ch] = p.diagnose(cf)
        del cache[ch]
        val_cur.pop(ch, None)
    return LoopResult(base, base_diag, fits, diags, steps, attempts)


def _choose(passed: list[tuple]) -> tuple | None:
    """The candidate of a round to apply: the lowest delta-BIC, except that among candidates
    within ``AMBIGUOUS`` of it (a near tie: the estimation data do not tell them apart) the one
    with the lowest held-out free-run error wins, where every tied candidate has one (the
    held-out data are the only evidence left that separates them)."""
    if not passed:
        return None
    best = min(passed, key=lambda c: c[1])
    ties = [c for c in passed if c[1] - best[1] < AMBIGUOUS]
    if len(ties) > 1 and all(c[6] is not None for c in ties):
        return min(ties, key=lambda c: (c[6], c[1]))
    return best


def with_params(term: Term, **changes: Any) -> Term:
    return replace(term, **changes)
