"""Forced-oscillation bundles (wind-tunnel shaker records) under the seed's QUM or FUM.

The models stay predictive (seed Eqs. 5-15,
:class:`aerohandling.aero_models.transient.TransientAeroModel`): the static runs give the mean
coefficients and the static derivatives by least squares; the stiffness and damping of every entry
follow from them (Eqs. 6-9; the heave damping of CZ is (dCZ/dtheta + CX) L/U); the dynamic runs fit
only R*12, R*22 (pitch) and, in the FUM, c_m and c_j. Nothing else is free, so what the model lacks
stays in the residual.

Time-domain realisation. Each dynamic run is a sinusoid at ``f_hz``: the measured inputs are
reduced to their harmonic series (constant + ``K_IN`` harmonics, least squares), so rates and
accelerations are analytic. The prediction of output c in a run is::

    y(t) = Cbar_c + G0_c q0 + sum_k Re{ S_c(j k w) sum_in H_c,in(p_k) X_in,k e^{j k w t} } + extras

with p_k = j k w L / U, H = G0 + G1 p + G2 p^2 and S_c the measurement chain (1 unless an
effect adds a delay, lag or resonance). Static runs use the measured inputs.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from aerohandling.aero_models.transient import TransientAeroModel, TransientAeroParams
from aerohandling.core.report import P_FLOOR
from aerohandling.measurements.bundle import Bundle, BundleError

from . import priors
from .core import (
    ALPHA,
    DBIC_MAX,
    Z95,
    ChannelFit,
    ChannelProblem,
    Diagnosis,
    Finding,
    LoopResult,
    Param,
    Step,
    Term,
    close_loop,
)
from .effects import (
    NOISE_SHAPE,
    band_term,
    coupling_term,
    damping_at_lower_bound,
    drift_column,
    drift_term,
    effects_for,
    joint_wald_p,
    line_search,
    narrow_line,
    noise_factors,
    periodic_column,
    periodic_intervals,
    periodic_report,
    periodic_term,
    resonance_term,
    resonant,
)
from .protocols import Figure, Log, ParamIntervals, ParamValues
from .stats import (
    NoiseModel,
    ccf_test,
    fit_noise,
    gram_pinv,
    holm,
    ljung_box,
    lsq,
    nrmse,
    pooled_ccf,
    projector,
    psd_peaks,
    wald_p,
)

#: fraction of every dynamic run held out at its end for the free-run validation [est]: the
#: last block of each run (not whole runs), so every motion and every frequency keeps
#: estimation data (every dynamic run is at a different frequency); static runs are not
#: held out (they are the fixed static derivatives every model is built on). 20 % of a run
#: of >= 4 cycles is >= 0.8 cycle: enough to see a phase or gain error, a drift's line
#: continued, a line's phase carried on.
HOLDOUT = 0.2
K_IN = 3  # harmonics kept in the input representation and tested in the residual
K_PURE = 6  # harmonics removed per run for the model-free noise estimate
CHANNELS = ("CZ", "CMY")
INPUTS = ("z", "theta")
MOTION_INPUT = {"heave": "z", "pitch": "theta"}


@dataclass
class FORun:
    id: str
    motion: str
    f_hz: float
    U: float
    t: np.ndarray
    y: dict[str, np.ndarray]
    q: dict[str, np.ndarray]  # measured z/L and theta
    X: dict[str, np.ndarray] = field(default_factory=dict)  # input harmonics k=0..K_IN (complex)
    Y: dict[str, np.ndarray] = field(default_factory=dict)  # output harmonics k=1..K_IN
    #: reference time of the drift column: the mean time of the estimation part (s)
    t_ref: float | None = None

    @property
    def static(self) -> bool:
        return self.f_hz == 0

    @property
    def n(self) -> int:
        return self.t.size

    def p(self, L: float) -> np.ndarray:
        """Dimensionless Laplace variable p_k = j k w L / U, k = 1..K_IN."""
        return 1j * np.arange(1, K_IN + 1) * 2 * np.pi * self.f_hz * L / self.U

    def s(self) -> np.ndarray:
        return 1j * np.arange(1, K_IN + 1) * 2 * np.pi * self.f_hz

    def synth(self, a: np.ndarray) -> np.ndarray:
        """Re sum_k a_k e^{j k w t}; ``a`` (K_IN,) or (K_IN, m)."""
        return self.C @ np.concatenate([a.real, -a.imag])

    @cached_property
    def C(self) -> np.ndarray:
        """(n, 2 K_IN) real harmonic basis [cos k w t..., sin k w t...], k = 1..K_IN."""
        w = 2 * np.pi * self.f_hz
        kt = w * np.outer(self.t, np.arange(1, K_IN + 1))
        return np.ascontiguousarray(np.hstack([np.cos(kt), np.sin(kt)]))

    def basis(self, K: int, trend: bool = True) -> np.ndarray:
        cols = [np.ones(self.n)]
        if trend:
            cols.append(self.t - (self.t.mean() if self.t_ref is None else self.t_ref))
        w = 2 * np.pi * self.f_hz
        if not self.static:
            for k in range(1, K + 1):
                cols += [np.cos(k * w * self.t), np.sin(k * w * self.t)]
        return np.column_stack(cols)

    @cached_property
    def pure_projector(self) -> tuple[np.ndarray, np.ndarray]:
        """(B, M) of the model-free basis (constant, trend, K_PURE harmonics): the
        projection of x on it is B (M x)."""
        B = self.basis(K_PURE, trend=True)
        return B, np.ascontiguousarray(projector(B))

    @cached_property
    def static_regressors(self) -> np.ndarray:
        """[1, z/L, theta] as the model uses them (the static fit's design)."""
        q = self.input_series
        return np.column_stack([np.ones(self.n), q["z"], q["theta"]])

    @cached_property
    def input_series(self) -> dict[str, np.ndarray]:
        """z/L and theta as used by the model: measured (static) or harmonic series."""
        if self.static:
            return dict(self.q)
        return {k: self.X[k][0].real + self.synth(self.X[k][1:]) for k in INPUTS}


def harmonic_fit(run: FORun, x: np.ndarray, K: int) -> tuple[float, np.ndarray]:
    """Least-squares sine fit with harmonics: x ~ c0 + sum Re(X_k e^{j k w t}), k = 1..K."""
    B = run.basis(K, trend=False)
    c = lsq(B, x)
    X = c[1::2] - 1j * c[2::2]
    return float(c[0]), X


class ForcedOscillationData:
    """A validated forced-oscillation bundle prepared for identification."""

    def __init__(self, bundle: Bundle, holdout: float = HOLDOUT):
        self.bundle = bundle
        self.holdout = holdout
        #: the held-out end blocks of the dynamic runs, by index in ``runs`` (validation)
        self.val_runs: dict[int, FORun] = {}
        body = bundle.body
        side = bundle.sidecar_path.name
        for key in ("L_m", "A_m2"):
            v = body.get(key)
            if not (isinstance(v, (int, float)) and v > 0):
                raise BundleError(
                    f"{side}: body.{key} must be a positive number for identification"
                )
        self.L = float(body["L_m"])
        self.A = float(body["A_m2"])
        self.V = float(body["V_m3"]) if body.get("V_m3") else None
        self.IV = float(body["IV_m5"]) if body.get("IV_m5") else None
        self.fs = bundle.sample_rate_hz
        self.runs: list[FORun] = []
        for rid, r in bundle.runs.items():
            m = r.meta
            U = float(m.get("U_mps", body.get("U_mps")))
            y = {c: r.signals[c] for c in ("CX", "CZ", "CMY") if c in r.signals}
            q = {"z": r.signals["z"] / self.L, "theta": r.signals["theta"]}
            run = FORun(rid, m["motion"], float(m["f_hz"]), U, r.t, y, q)
            if not run.static:
                if run.n * run.f_hz / self.fs < 2:
                    raise BundleError(
                        f"{bundle.path.name}: run '{rid}' holds fewer than 2 cycles of "
                        f"{run.f_hz:g} Hz; cannot fit its sine"
                    )
                if run.f_hz * K_IN >= self.fs / 2:
                    raise BundleError(
                        f"{bundle.sidecar_path.name}: runs.{rid}.f_hz = {run.f_hz:g} Hz is too "
                        f"close to the Nyquist frequency {self.fs / 2:g} Hz"
                    )
                # the input harmonics from the whole run (the inputs of the held-out block
                # are measured: the model predicts the output from them)
                for inp in INPUTS:
                    c0, Xk = harmonic_fit(run, q[inp], K_IN)
                    run.X[inp] = np.r_[c0, Xk]
                m_est = run.n - int(round(holdout * run.n))
                if holdout > 0 and m_est * run.f_hz / self.fs >= 1.5 and m_est < run.n:
                    val = FORun(
                        rid,
                        run.motion,
                        run.f_hz,
                        U,
                        r.t[m_est:],
                        {c: v[m_est:] for c, v in y.items()},
                        {k: v[m_est:] for k, v in q.items()},
                        dict(run.X),
                    )
                    # the outputs' harmonics (the coupling column's other channel) from the
                    # held-out block alone: no estimation sample reaches the validation
                    for c, v in val.y.items():
                        val.Y[c] = harmonic_fit(val, v, K_IN)[1]
                    run = FORun(
                        rid,
                        run.motion,
                        run.f_hz,
                        U,
                        r.t[:m_est],
                        {c: v[:m_est] for c, v in y.items()},
                        {k: v[:m_est] for k, v in q.items()},
                        dict(run.X),
                    )
                    run.t_ref = val.t_ref = float(run.t.mean())
                    self.val_runs[len(self.runs)] = val
                for c, v in run.y.items():
                    run.Y[c] = harmonic_fit(run, v, K_IN)[1]
            self.runs.append(run)
        self.static_runs = [r for r in self.runs if r.static]
        self.dynamic_runs = [r for r in self.runs if not r.static]
        self._check_design()
        self.static = {c: self._static_fit(c) for c in CHANNELS}
        cx = self._cx()
        self.CX, self.CX_var = cx

    def _check_design(self) -> None:
        name = self.bundle.path.name
        if not self.static_runs:
            raise BundleError(
                f"{name}: no static run (f_hz = 0): the static derivatives cannot be measured"
            )
        for motion, inp in MOTION_INPUT.items():
            st = [r for r in self.static_runs if r.motion == motion]
            if len({round(float(np.mean(r.q[inp])), 9) for r in st}) < 2:
                raise BundleError(
                    f"{name}: static {motion} runs at fewer than 2 distinct {inp} positions: "
                    f"d(C)/d{inp} cannot be measured"
                )
        if not self.dynamic_runs:
            raise BundleError(f"{name}: no dynamic run (f_hz > 0) to identify anything from")

    @cached_property
    def static_design(self) -> np.ndarray:
        return np.vstack(
            [np.column_stack([np.ones(r.n), r.q["z"], r.q["theta"]]) for r in self.static_runs]
        )

    def _static_fit(self, c: str) -> tuple[np.ndarray, np.ndarray]:
        """[Cbar, dC/d(z/L), dC/dtheta] by pooled least squares over the static runs, with the
        larger of the AR-whitened and the run-mean covariance (turbulence is coloured)."""
        D = self.static_design
        y = np.concatenate([r.y[c] for r in self.static_runs])
        beta = lsq(D, y)
        e = y - D @ beta
        idx = np.cumsum([0] + [r.n for r in self.static_runs])
        segs = [e[a:b] for a, b in zip(idx[:-1], idx[1:], strict=True)]
        nz = fit_noise(segs, self.fs, p_max=6)
        Dw = np.vstack([nz.whiten(D[a:b]) for a, b in zip(idx[:-1], idx[1:], strict=True)])
        cov_w = nz.sigma**2 * gram_pinv(Dw)
        # run means: regression of the per-run means on the per-run mean inputs
        Dm = np.array([[1.0, r.q["z"].mean(), r.q["theta"].mean()] for r in self.static_runs])
        ym = np.array([r.y[c].mean() for r in self.static_runs])
        cov = cov_w
        if Dm.shape[0] > 3:
            bm = lsq(Dm, ym)
            em = ym - Dm @ bm
            s2 = float(em @ em / (Dm.shape[0] - 3))
            cov_m = s2 * gram_pinv(Dm)
            if np.trace(cov_m) > np.trace(cov_w):
                cov = cov_m
        return beta, cov

    def _cx(self) -> tuple[float, float]:
        if not all("CX" in r.y for r in self.runs):
            return 0.0, 0.0
        means = np.array([r.y["CX"].mean() for r in self.static_runs])
        v = float(means.var(ddof=1) / means.size) if means.size > 1 else 0.0
        return float(means.mean()), v

    def params(self, fixed: dict[str, np.ndarray], R12=0.0, R22=0.0, c_m=0.0, c_j=0.0, cx=None):
        """TransientAeroParams from static fits (``fixed[c]`` = [Cbar, dC/dzL, dC/dth])."""
        fz, fm = fixed["CZ"], fixed["CMY"]
        return TransientAeroParams(
            L=self.L,
            A=self.A,
            V=self.V or self.A * self.L,
            IV=self.IV or self.A * self.L**3 / 12,
            CX=self.CX if cx is None else cx,
            CZ_mean=float(fz[0]),
            CMY_mean=float(fm[0]),
            dCZ_dzL=float(fz[1]),
            dCZ_dtheta=float(fz[2]),
            dCMY_dzL=float(fm[1]),
            dCMY_dtheta=float(fm[2]),
            R12_star=R12,
            R22_star=R22,
            c_m=c_m,
            c_j=c_j,
        )

    def validation_data(self) -> ForcedOscillationData | None:
        """A view of this data with every dynamic run replaced by its held-out block (the
        static runs and static fits are the same objects): the model's design on it is the
        free-run prediction of the held-out blocks. None if nothing is held out."""
        if not self.val_runs:
            return None
        v = copy.copy(self)
        v.runs = [self.val_runs.get(i, r) for i, r in enumerate(self.runs)]
        v.dynamic_runs = [r for r in v.runs if not r.static]
        v.val_runs = {}
        v.val_runs_index = tuple(sorted(self.val_runs))
        return v

    @cached_property
    def f_max(self) -> float:
        return max(r.f_hz for r in self.dynamic_runs)

    @cached_property
    def speeds(self) -> list[float]:
        return sorted({r.U for r in self.dynamic_runs})


# ----------------------------------------------------------------------------- sensor chain


def chain_response(terms: Sequence[Term], nl: dict, s: np.ndarray) -> np.ndarray:
    """S(s) of the measurement chain from the delay / lag / resonance terms."""
    S = np.ones_like(s, dtype=complex)
    for i, t in enumerate(terms):
        if t.effect == "time_delay":
            S = S * np.exp(-s * nl[(i, "tau_s")])
        elif t.effect == "first_order_lag":
            S = S / (1 + s * nl[(i, "tau_s")])
        elif t.effect == "sensor_resonance":
            wn = 2 * np.pi * nl[(i, "fn_hz")]
            z = nl[(i, "zeta")]
            S = S * wn**2 / (s**2 + 2 * z * wn * s + wn**2)
    return S


CHAIN = ("time_delay", "first_order_lag", "sensor_resonance")
P_BASE = 6  # AR order cap of the (smooth) noise model
PEAK_RATIO = 1.5  # a PSD peak must also be this many times its background
ROW = {"CZ": 0, "CMY": 1}
COL = {"z": 0, "theta": 1}


class ForcedChannel(ChannelProblem):
    """One output (CZ or CMY) of a forced-oscillation bundle under the QUM or the FUM."""

    def __init__(
        self,
        data: ForcedOscillationData,
        channel: str,
        base: str,
        val_data: ForcedOscillationData | None = None,
    ):
        if base not in ("qum", "fum"):
            raise ValueError(f"forced-oscillation model must be 'qum' or 'fum', got {base!r}")
        self.data = data
        self.channel = channel
        self.base = base
        self.fs = data.fs
        self.row = ROW[channel]
        self.other = "CMY" if channel == "CZ" else "CZ"
        self._y = [r.y[channel] for r in data.runs]
        beta, cov = data.static[channel]
        # fixed parameters of this channel: [Cbar, dC/dzL, dC/dth] (+ CX for CZ)
        self._fx = np.r_[beta, data.CX] if channel == "CZ" else beta.copy()
        fc = np.zeros((self._fx.size, self._fx.size))
        fc[:3, :3] = cov
        if channel == "CZ":
            fc[3, 3] = data.CX_var
        self._fcov = fc
        self._noise_cache: dict = {}
        self._g_cache: dict = {}
        self._col_cache: dict = {}
        self._pure_cache: dict = {}
        self._basis_cache: dict = {}
        sd = data.static_design
        self._sd_pinv = projector(sd)
        self.val_data = val_data
        self._val: ForcedChannel | None = None
        self._cur_bic: float | None = None  # BIC of the model the candidates are tried on
        #: prior checks of the judged candidates, by id of the candidate term
        self.prior_checks: dict[int, tuple[Term, priors.PriorCheck]] = {}
        self._hyp: dict[int, tuple[ChannelFit, dict | None]] = {}  # lag_hypothesis by fit
        self._design_memo: dict = {}

    # -- ChannelProblem -------------------------------------------------------------------
    def observations(self) -> list[np.ndarray]:
        return self._y

    def validation_prediction(self, fit: ChannelFit) -> list[np.ndarray] | None:
        """Free-run prediction of the held-out blocks (one array per run; the static runs'
        entries are their fit): the fitted model synthesised from the measured inputs of
        each held-out block; None if nothing is held out."""
        if self.val_data is None:
            return None
        if self._val is None:
            self._val = ForcedChannel(self.val_data, self.channel, self.base)
        nl = {}
        nlin = 0
        for j, (i, name) in enumerate(fit.names):
            prm = next(p for p in fit.terms[i].params if p.name == name)
            if prm.linear:
                nlin = j + 1
            else:
                nl[(i, name)] = float(fit.theta[j])
        y0, X = self._val.design(fit.terms, nl, None)
        beta = fit.theta[:nlin]
        return [a + (b @ beta if beta.size else 0.0) for a, b in zip(y0, X, strict=True)]

    def validation_error(self, fit: ChannelFit) -> float | None:
        """NRMSE of the free-run prediction over the held-out blocks of the dynamic runs
        (:data:`HOLDOUT`, the end of every dynamic run)."""
        pred = self.validation_prediction(fit)
        if pred is None:
            return None
        idx = list(self.val_data.val_runs_index)
        yv = self._val.observations()
        return nrmse([yv[i] for i in idx], [pred[i] for i in idx])

    def fixed(self) -> tuple[np.ndarray, np.ndarray]:
        return self._fx, self._fcov

    def base_terms(self) -> tuple[Term, ...]:
        rname = "R12_star" if self.channel == "CZ" else "R22_star"
        base = Term("base", self.channel, self.base, (Param(rname, 0.0),), primary=None)
        terms = [base]
        if self.base == "fum":
            terms.append(self.added_mass_term(base_model=True))
        return tuple(terms)

    def added_mass_term(self, base_model: bool = False) -> Term:
        name = "c_m" if self.channel == "CZ" else "c_j"
        target = "z" if self.channel == "CZ" else "theta"
        return Term(
            "added_mass",
            self.channel,
            target,
            (Param(name, 1.0),),
            primary=None if base_model else name,
            info=(("in_base", base_model),),
        )

    def _G_uncached(self, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Rows of G0, G1 (with R*=0) and the unit derivatives dG1/dR*, dG2/dc_m (or c_j)."""
        d = self.data
        fx = {"CZ": d.static["CZ"][0], "CMY": d.static["CMY"][0]}
        fx[self.channel] = fixed[:3]
        cx = float(fixed[3]) if self.channel == "CZ" else None
        m0 = TransientAeroModel(d.params(fx, cx=cx), "fum")
        G0, G1, G2 = m0.coefficients()
        unit = {}
        for key, kw in (("R", {"R12": 1.0, "R22": 1.0}), ("c", {"c_m": 1.0, "c_j": 1.0})):
            Gu = TransientAeroModel(d.params(fx, cx=cx, **kw), "fum").coefficients()
            unit[key] = [Gu[j][self.row] - (G0, G1, G2)[j][self.row] for j in range(3)]
        return G0[self.row], G1[self.row], G2[self.row], unit

    def _G(self, fixed: np.ndarray):
        key = fixed.tobytes()
        if key not in self._g_cache:
            self._g_cache[key] = self._G_uncached(fixed)
        return self._g_cache[key]

    def design(self, terms, nl, fixed):
        # the noise-only parameters (a resonance's floor ratio) do not change the design:
        # a small memo spares the trial points and Jacobian columns that only move them
        fkey = b"" if fixed is None else fixed.tobytes()
        key = (tuple(terms), fkey, tuple(sorted((k, v) for k, v in nl.items() if k[1] != "ratio")))
        memo = self._design_memo
        if key in memo:
            return memo[key]
        out = self._design(terms, nl, fixed)
        if len(memo) > 6:
            memo.pop(next(iter(memo)))
        memo[key] = out
        return out

    def _design(self, terms, nl, fixed):
        d = self.data
        fixed = self._fx if fixed is None else fixed
        fkey = fixed.tobytes()
        g0, g1, g2, unit = self._G(fixed)
        cbar = float(fixed[0])
        cols = [(i, p.name) for i, t in enumerate(terms) for p in t.params if p.linear]
        chain = [t if t.effect in CHAIN else Term("none", "") for t in terms]
        has_chain = any(t.effect in CHAIN for t in terms)
        cache = self._col_cache
        if len(cache) > 4000:
            cache.clear()
        y0s, Xs = [], []
        for ri, run in enumerate(d.runs):
            X = np.empty((run.n, len(cols)))
            S = None
            if not run.static and has_chain:
                S = chain_response(chain, nl, run.s())
            key0 = ("y0", ri, fkey)
            if S is None and key0 in cache:
                y0 = cache[key0]
            elif run.static:
                y0 = cbar + run.q["z"] * g0[0] + run.q["theta"] * g0[1]
                cache[key0] = y0
            else:
                p = run.p(d.L)
                Xz, Xt = run.X["z"], run.X["theta"]
                # G0 at k = 0 (S(0) = 1) and H with R* = 0, c = 0 at k >= 1
                a = (g0[0] + g1[0] * p) * Xz[1:] + (g0[1] + g1[1] * p) * Xt[1:]
                y0 = (
                    cbar
                    + g0[0] * Xz[0].real
                    + g0[1] * Xt[0].real
                    + run.synth(a if S is None else S * a)
                )
                if S is None:
                    cache[key0] = y0
            for j, (i, pname) in enumerate(cols):
                t = terms[i]
                ckey = ("col", ri, t.effect, t.target, pname, fkey)
                cacheable = S is None and t.effect != "periodic_disturbance"
                if cacheable and ckey in cache:
                    X[:, j] = cache[ckey]
                    continue
                if run.static:
                    col = self._time_column(run, ri, t, pname, nl, i)
                else:
                    h = self._harmonic_column(run, t, pname, unit, run.p(d.L))
                    if h is None:
                        col = self._time_column(run, ri, t, pname, nl, i)
                    else:
                        col = h[0] + run.synth(h[1] if S is None else S * h[1])
                if cacheable:
                    cache[ckey] = col
                X[:, j] = col
            y0s.append(y0)
            Xs.append(X)
        # static adjustment: a column that is non-zero in the static runs changes the static
        # least-squares fit; subtract the implied change of Cbar and G0 from every run
        if cols:
            Xst = np.vstack([X for X, r in zip(Xs, d.runs, strict=True) if r.static])
            nzc = np.flatnonzero(np.any(Xst != 0, axis=0))
            if nzc.size:
                gam = self._sd_pinv @ Xst[:, nzc]
                for X, run in zip(Xs, d.runs, strict=True):
                    X[:, nzc] -= self._static_regressors(run) @ gam
        return y0s, Xs

    def _static_regressors(self, run: FORun) -> np.ndarray:
        return run.static_regressors

    def _harmonic_column(self, run, t: Term, pname, unit, p):
        """(constant, amplitudes k=1..K_IN) of a column that passes the measurement chain,
        or None for a column built in the time domain."""
        eff = t.effect
        X = run.X
        if eff == "base":  # R*: dG1/dR* (only the theta column is non-zero)
            return 0.0, (unit["R"][1][0] * X["z"][1:] + unit["R"][1][1] * X["theta"][1:]) * p
        if eff == "added_mass":
            return 0.0, unit["c"][2][COL[t.target]] * p**2 * X[t.target][1:]
        if eff == "aero_stiffness":
            return X[t.target][0].real, X[t.target][1:]
        if eff == "aero_damping":
            return 0.0, p * X[t.target][1:]
        if eff == "coupling":
            go = self.data.static[self.other][0][1:]
            return 0.0, run.Y[self.other] - (go[0] * X["z"][1:] + go[1] * X["theta"][1:])
        return None

    def _time_column(self, run, ri, t: Term, pname, nl, ti) -> np.ndarray:
        """Design column built in the time domain (not passed through the chain)."""
        eff = t.effect
        if eff == "drift":
            return drift_column(run.t, run.t_ref)
        if eff == "nonlinear_stiffness":
            q = run.input_series[t.target.split(":")[0]]
            return q**2 if pname == "k2" else q**3
        if eff == "periodic_disturbance":
            return periodic_column(run.t, t, pname, ri)
        if eff == "offset":
            return np.zeros(run.n) if run.static else np.ones(run.n)
        if run.static:
            return np.zeros(run.n)
        raise KeyError(f"no design column for {eff}.{pname}")

    def noise(self, terms, nl, residual, base):
        """Low-order AR noise model (smooth spectrum) of the model-free residual
        (:meth:`pure_error`), with the second-order factors of a resonance or a band in the
        structure removed first."""
        periodic = tuple(
            round(t.get("f_hz"), 6) for t in terms if t.effect == "periodic_disturbance"
        )
        return self._noise(periodic, tuple(noise_factors(terms, nl)))

    def _noise(self, periodic: tuple, factors: tuple) -> NoiseModel:
        key = (
            periodic,
            tuple((k, round(a, 9), round(b, 9), round(c, 9)) for k, a, b, c in factors),
        )
        if key not in self._noise_cache:
            segs = self.pure_error(periodic)
            order = self._noise(periodic, ()).order if factors else None
            nz = fit_noise(segs, self.fs, p_max=P_BASE, order=order, factors=factors)
            if len(self._noise_cache) > 256:
                self._noise_cache.clear()
            self._noise_cache[key] = nz
        return self._noise_cache[key]

    def pure_error(self, periodic: Sequence[float] = ()) -> list[np.ndarray]:
        """Model-free residual: each run minus its own least-squares constant, trend,
        harmonics up to K_PURE of the forcing and any periodic disturbance in the structure."""
        key = tuple(periodic)
        if key in self._pure_cache:
            return self._pure_cache[key]
        out = []
        for run, y in zip(self.data.runs, self._y, strict=True):
            B, Bp = run.pure_projector
            e = y - B @ (Bp @ y)
            if periodic:
                P = np.column_stack(
                    [np.cos(2 * np.pi * f * run.t) for f in periodic]
                    + [np.sin(2 * np.pi * f * run.t) for f in periodic]
                )
                P = P - B @ (Bp @ P)
                c = lsq(P, e)
                e = e - P @ c
            out.append(e)
        if len(self._pure_cache) > 32:
            self._pure_cache.clear()
        self._pure_cache[key] = out
        return out

    # -- diagnosis ------------------------------------------------------------------------
    def _whitened_basis(self, nz: NoiseModel, ri: int) -> np.ndarray:
        key = (nz.w.tobytes(), ri)
        if key not in self._basis_cache:
            if len(self._basis_cache) > 256:
                self._basis_cache.clear()
            run = self.data.runs[ri]
            self._basis_cache[key] = nz.whiten(run.basis(K_IN, trend=True))
        return self._basis_cache[key]

    def psd_segment(self) -> int:
        """Welch segment: 1 Hz resolution, at most the typical run length."""
        lens = sorted(r.n for r in self.data.runs)
        return int(max(16, min(self.fs, lens[(3 * len(lens)) // 4])))

    def diagnose(self, fit: ChannelFit) -> Diagnosis:
        """Residual tests, one Holm family per channel at ALPHA: per run and harmonic a Wald
        test of the residual's sine/cosine amplitude (GLS on AR-prewhitened data, Newey-West
        on what is left), the same pooled per motion and harmonic, per-run mean and trend,
        Ljung-Box on the whitened residual, Ljung's residual-input cross-correlation test and
        peaks of the whitened model-free residual's PSD."""
        d = self.data
        nz = fit.noise
        s2 = fit.rss / max(fit.n, 1)
        tests: list[tuple[float, Finding]] = []
        pooled: dict[tuple[str, int], list] = {}
        frf = []
        harm_p, mean_p, trend_p = [], [], []
        ch = self.channel
        # the static parameters the model is built on are estimates: their uncertainty moves
        # the residual along fit.fixed_sens; every test below allows for it (covariance
        # A Sigma A' added to the noise covariance of the tested coefficients)
        Sig = fit.fixed_cov if fit.fixed_cov is not None else np.zeros((0, 0))
        sens = fit.split_white(fit.fixed_sens) if Sig.size else [None] * len(d.runs)
        for ri, (run, e) in enumerate(zip(d.runs, fit.residual, strict=True)):
            Bw = self._whitened_basis(nz, ri)
            ew = nz.whiten(e)
            Gi = gram_pinv(Bw)
            c = Gi @ (Bw.T @ ew)
            A = Gi @ (Bw.T @ sens[ri]) if Sig.size else np.zeros((c.size, 0))
            cov = s2 * Gi + A @ Sig @ A.T
            p = wald_p(c[1:2], cov[1:2, 1:2])
            trend_p.append(p)
            tests.append(
                (p, Finding("trend", ch, f"residual trend in run '{run.id}'", p, 0.0, run.id))
            )
            if run.static:
                continue
            p = wald_p(c[:1], cov[:1, :1])
            mean_p.append(p)
            tests.append(
                (p, Finding("mean", ch, f"residual mean in run '{run.id}'", p, 0.0, run.id))
            )
            for k in range(1, K_IN + 1):
                sl = slice(2 * k, 2 * k + 2)
                p = wald_p(c[sl], cov[sl, sl])
                harm_p.append(p)
                pooled.setdefault((run.motion, k), []).append((c[sl], s2 * Gi[sl, sl], A[sl]))
                desc = (
                    f"residual at harmonic {k} of the {run.f_hz:g} Hz {run.motion} run "
                    f"'{run.id}' (U = {run.U:g} m/s)"
                )
                tests.append(
                    (
                        p,
                        Finding(
                            "forcing",
                            ch,
                            desc,
                            p,
                            k * run.f_hz,
                            run.id,
                            (("motion", run.motion), ("k", k)),
                        ),
                    )
                )
            frf.append((run, c[2] - 1j * c[3], cov[2:4, 2:4]))
        for (motion, k), items in pooled.items():
            cc = np.concatenate([it[0] for it in items])
            cv = np.zeros((cc.size, cc.size))
            for j, it in enumerate(items):
                cv[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = it[1]
            if Sig.size:
                Aall = np.vstack([it[2] for it in items])
                cv = cv + Aall @ Sig @ Aall.T
            p = wald_p(cc, cv)
            desc = f"residual at harmonic {k} pooled over the {len(items)} {motion} runs"
            tests.append(
                (p, Finding("forcing", ch, desc, p, None, None, (("motion", motion), ("k", k))))
            )
        # whiteness of what the fixed-parameter uncertainty cannot explain
        white = fit.white
        if Sig.size and np.any(fit.fixed_sens):
            Sf = fit.fixed_sens
            rr = np.concatenate(white)
            rr = rr - Sf @ (gram_pinv(Sf) @ (Sf.T @ rr))
            white = fit.split_white(rr)
        lb_q, lb_p = ljung_box(white, lags=25, dof=nz.order)
        tests.append(
            (lb_p, Finding("whiteness", ch, "whitened residual not white (Ljung-Box)", lb_p))
        )
        dyn = [i for i, r in enumerate(d.runs) if not r.static]
        e_dyn = [fit.white[i] for i in dyn]
        u_dyn = [d.runs[i].q[MOTION_INPUT[d.runs[i].motion]][nz.lag :] for i in dyn]
        extra = None
        if Sig.size:
            en = np.sqrt(sum(float(w @ w) for w in e_dyn))
            cols = []
            for j in range(Sig.shape[0]):
                sj = [sens[i][:, j] for i in dyn]
                nj = np.sqrt(sum(float(x @ x) for x in sj))
                cols.append(pooled_ccf(sj, u_dyn, 25) * nj / max(en, 1e-300))
            Acc = np.column_stack(cols)
            extra = Acc @ Sig @ Acc.T
        ccf, bound, ccf_p = ccf_test(e_dyn, u_dyn, maxlag=25, extra_cov=extra)
        tests.append((ccf_p, Finding("forcing", ch, "residual-input cross-correlation", ccf_p)))
        # peaks of the whitened model-free residual (forcing harmonics removed per run)
        pe = []
        for run, e in zip(d.runs, fit.residual, strict=True):
            B, M = run.pure_projector
            pe.append(nz.whiten(e - B @ (M @ e)))
        nper = self.psd_segment()
        peaks, f_psd, psd = psd_peaks(pe, self.fs, nper, alpha=ALPHA, fmin=0.5, smooth_bins=31)
        df = self.fs / nper
        for pk in peaks:
            if pk.ratio < PEAK_RATIO:
                continue
            desc = (
                f"residual PSD peak at {pk.f_hz:.1f} Hz ({pk.ratio:.1f}x the whitened "
                f"background, width {pk.width_hz:.1f} Hz)"
            )
            extra = (("width_hz", pk.width_hz), ("ratio", pk.ratio), ("df", df))
            tests.append(
                (pk.p_value, Finding("spectral", ch, desc, pk.p_value, pk.f_hz, None, extra))
            )
        hyp = self.lag_hypothesis(fit)
        if hyp is not None and hyp["delta_bic"] < DBIC_MAX:
            desc = (
                "whole-hypothesis check: the added mass together with a first-order lag of the "
                f"measurement chain lowers the BIC by {-hyp['delta_bic']:.1f} (tau "
                f"{1e3 * hyp['tau_s']:.2g} ms): the residual tests alone cannot see a lag "
                "that the added mass has partly absorbed"
            )
            tests.append((hyp["p"], Finding("forcing", ch, desc, hyp["p"])))
        adj = holm([p for p, _ in tests])
        findings = [
            replace(f, p_value=float(q)) for (p, f), q in zip(tests, adj, strict=True) if q < ALPHA
        ]
        summary = {
            "ljung_box_p": float(lb_p),
            "harmonic_p": float(min(holm(harm_p))) if harm_p else 1.0,
            "mean_p": float(min(holm(mean_p))) if mean_p else 1.0,
            "trend_p": float(min(holm(trend_p))) if trend_p else 1.0,
            "ccf_p": float(ccf_p),
            "psd_peak_p": float(min((pk.p_value for pk in peaks), default=1.0)),
        }
        arrays = {
            "ccf": ccf,
            "ccf_bound": bound,
            "psd_f": f_psd,
            "psd": psd,
            "peaks": peaks,
            "frf_residual": frf,
        }
        return Diagnosis(ch, findings, summary, arrays)

    def lag_hypothesis(self, fit: ChannelFit) -> dict | None:
        """Whole-hypothesis comparison of 'added mass' against 'added mass and a first-order
        lag' (the lag's in-phase part on the damping term, -G1 w^2 tau L/U, is an s^2 term in
        heave, so an added mass fitted alone absorbs it and comes out low with a tight
        interval; its quadrature part, w tau x the whole response, is left in heave AND pitch
        runs). For a fit holding an added mass and no measurement-chain term: the joint fit's
        dBIC, tau, its likelihood-ratio p and the added mass's interval in the joint fit (so
        an undecided comparison can widen the reported interval). Cached per fit."""
        key = id(fit)
        if key in self._hyp:
            return self._hyp[key][1]
        have = {t.effect for t in fit.terms}
        out = None
        ti_am = fit.term_index("added_mass")
        if (
            ti_am is not None
            and not have & set(CHAIN)
            and any(r.static is False for r in self.data.runs)
        ):
            out = self._lag_score(fit, ti_am)
        self._hyp[key] = (fit, out)
        return out

    def _lag_score(self, fit: ChannelFit, ti_am: int) -> dict | None:
        """Score (Lagrange-multiplier) form of the joint fit: the lag enters at tau = 0 as
        the column d(prediction)/d tau = -s x the whole chain-passing response; regressed
        jointly with the fit's linear columns on the whitened residual, it gives the RSS
        drop (-> dBIC and a likelihood-ratio p), tau and the added mass's shift and variance
        inflation, from one linear least squares instead of a nonlinear fit."""
        from scipy import stats as _st

        nl, lin = {}, []
        for j, (i, n) in enumerate(fit.names):
            prm = next(p for p in fit.terms[i].params if p.name == n)
            if prm.linear:
                lin.append(j)
            else:
                nl[(i, n)] = float(fit.theta[j])
        beta = fit.theta[lin]
        h = 1e-5  # s
        lag = Term("first_order_lag", self.channel, "", (Param("tau_s", h, linear=False),))
        terms = fit.terms + (lag,)
        nl_h = dict(nl)
        nl_h[(len(terms) - 1, "tau_s")] = h
        y0h, Xh = self.design(terms, nl_h, None)
        col = [
            (a + (b @ beta if beta.size else 0.0) - p) / h
            for a, b, p in zip(y0h, Xh, fit.prediction, strict=True)
        ]
        _, X = self.design(fit.terms, nl, None)
        nz = fit.noise
        cw = np.concatenate(nz.whiten_all(col))
        Xw = np.vstack(nz.whiten_all(X)) if beta.size else np.zeros((cw.size, 0))
        r = np.concatenate(fit.white)
        A = np.column_stack([Xw, cw])
        G = gram_pinv(A)
        coef = G @ (A.T @ r)
        rss1 = float(np.sum((r - A @ coef) ** 2))
        rss0 = float(r @ r)
        n_all = int(sum(a.size for a in fit.residual))
        dbic = n_all * float(np.log(max(rss1, 1e-300) / max(rss0, 1e-300))) + float(np.log(n_all))
        name = fit.terms[ti_am].params[0].name
        j_am = fit.names.index((ti_am, name))
        k_am = lin.index(j_am) if j_am in lin else None
        if k_am is None:
            return None
        G0 = gram_pinv(Xw)
        infl = float(np.sqrt(max(G[k_am, k_am], 0.0) / max(G0[k_am, k_am], 1e-300)))
        v_joint = float(fit.theta[j_am] + coef[k_am])
        half = Z95 * fit.std(ti_am, name) * infl
        lr = max(fit.n * float(np.log(rss0 / max(rss1, 1e-300))), 0.0)
        return {
            "delta_bic": dbic,
            "tau_s": float(coef[-1]),
            "p": float(_st.chi2.sf(lr, 1)),
            "param": name,
            "joint_value": v_joint,
            "joint_ci95": [v_joint - half, v_joint + half],
            "alone_value": float(fit.theta[j_am]),
            "alone_ci95": list(fit.ci95(ti_am, name)),
        }

    # -- candidates -----------------------------------------------------------------------
    def candidates(self, fit: ChannelFit, diag: Diagnosis) -> list[Term]:
        """Terms of every registry effect the diagnosis calls for, not yet in the model."""
        self._cur_bic = fit.bic  # the model the candidates are judged against (priors)
        have = {(t.effect, t.target) for t in fit.terms}
        out: list[Term] = []
        for spec in effects_for("forced_oscillation", diag.families()):
            for term in self.make_terms(spec.name, fit, diag):
                if (term.effect, term.target) not in have:
                    out.append(term)
        return out

    def make_terms(self, effect: str, fit: ChannelFit, diag: Diagnosis) -> list[Term]:
        d = self.data
        ch = self.channel
        have_eff = {t.effect for t in fit.terms}
        dyn_inputs = [
            MOTION_INPUT[m]
            for m in ("heave", "pitch")
            if any(r.motion == m for r in d.dynamic_runs)
        ]
        tmax = 0.25 / max(d.f_max, 1e-9)
        taus = tuple(x for x in (0.0005, 0.002, 0.005, 0.01, 0.02) if x < min(0.05, tmax))
        fn_lo, fn_hi = 1.2 * d.f_max, 0.45 * self.fs
        peaks = [f for f in diag.findings if f.family == "spectral"]
        peak_f = [f.frequency_hz for f in peaks]
        chain = {"time_delay", "first_order_lag", "sensor_resonance"} & have_eff
        if effect == "added_mass":
            tgt = "z" if ch == "CZ" else "theta"
            return (
                [self.added_mass_term()]
                if "added_mass" not in have_eff and tgt in dyn_inputs
                else []
            )
        if effect == "aero_stiffness":
            return [Term(effect, ch, i, (Param("dG0", 0.0),), primary="dG0") for i in dyn_inputs]
        if effect == "aero_damping":
            return (
                [Term(effect, ch, "z", (Param("dG1", 0.0),), primary="dG1")]
                if "z" in dyn_inputs
                else []
            )
        if effect == "nonlinear_stiffness":
            out = []
            for i in dyn_inputs:
                out.append(Term(effect, ch, i, (Param("k2", 0.0),), primary="k2"))
                out.append(Term(effect, ch, i + ":cubic", (Param("k3", 0.0),), primary="k3"))
            return out
        if effect in ("time_delay", "first_order_lag"):
            if chain or not taus:
                return []
            par = Param("tau_s", taus[min(1, len(taus) - 1)], 0.0, 0.05, False, taus, "s")
            return [Term(effect, ch, "", (par,), primary="tau_s")]
        if effect == "sensor_resonance":
            if have_eff & set(NOISE_SHAPE) or fn_lo >= fn_hi:
                return []
            hints = [f for f in peak_f + self.resonance_hints(fit) if fn_lo < f < fn_hi]
            grid = tuple(dict.fromkeys(round(f, 2) for f in hints)) or tuple(
                f for f in (20.0, 40.0, 80.0, 150.0) if fn_lo < f < fn_hi
            )
            # a balance / mount mode: above the forcing, damping up to 0.7. Where the mode
            # shows as a peak of the residual PSD in the band (it rings with the turbulence),
            # the noise around it decides fn and zeta, and the noise factor gets its floor
            # (noise added after the balance; see resonance_term)
            floor = any(fn_lo < f < fn_hi for f in peak_f)
            return (
                [
                    resonance_term(
                        ch, grid[:3], (fn_lo, fn_hi), (0.005, 0.7), (0.03, 0.12), floor=floor
                    )
                ]
                if grid
                else []
            )
        if effect == "coupling":
            if all(self.other in r.Y for r in d.dynamic_runs):
                return [coupling_term(ch, self.other)]
            return []
        if effect == "offset":
            return [Term(effect, ch, "", (Param("offset", 0.0),), primary="offset")]
        if effect == "drift":
            return [drift_term(ch)]
        if effect == "periodic_disturbance":
            line = None if "periodic_disturbance" in have_eff else narrow_line(peaks)
            if line is None:
                return []
            # the frequency is searched (fine grid, see _line_search) and then held; the
            # noise model is fitted with the line removed, so the term is a noise term
            f0 = self._line_search(fit, *line)
            return [periodic_term(ch, f0, len(d.runs), noise=True)]
        if effect == "coloured_disturbance":
            # a noise-shape candidate only once the input-driven structure is explained: a
            # band factor in the noise model can soak up a deterministic misfit
            if have_eff & set(NOISE_SHAPE) or any(f.family == "forcing" for f in diag.findings):
                return []
            hints = [f for f in peak_f + self.resonance_hints(fit) if 0.5 < f < 0.45 * self.fs]
            grid = tuple(dict.fromkeys(round(f, 2) for f in hints))[:2] or (10.0, 30.0, 60.0)
            centre = Param("fn_hz", grid[0], 0.5, 0.45 * self.fs, False, grid, "Hz")
            return [band_term(ch, centre, (0.03, 0.1))]
        return []

    def resonance_hints(self, fit: ChannelFit) -> list[float]:
        """Candidate resonance frequencies: peaks of the raw model-free residual PSD and of
        the base AR noise spectrum (a resonance colours the noise as much as the response)."""
        pe = []
        for run, e in zip(self.data.runs, fit.residual, strict=True):
            B, M = run.pure_projector
            pe.append(e - B @ (M @ e))
        peaks, _, _ = psd_peaks(
            pe, self.fs, self.psd_segment(), alpha=ALPHA, fmin=0.5, smooth_bins=15
        )
        out = [pk.f_hz for pk in sorted(peaks, key=lambda q: -q.ratio) if pk.ratio >= PEAK_RATIO]
        f = np.linspace(0.5, 0.49 * self.fs, 2000)
        ps = fit.noise.psd(f)
        loc = np.flatnonzero((ps[1:-1] > ps[:-2]) & (ps[1:-1] > ps[2:])) + 1
        out += [float(f[i]) for i in loc[np.argsort(-ps[loc])]]
        return out

    def _line_search(self, fit: ChannelFit, f0: float, df: float) -> float:
        """:func:`~.effects.line_search` on the model-free residual (each run without its
        constant, trend and forcing harmonics: the forcing must not pull the line)."""
        pe = []
        for run, e in zip(self.data.runs, fit.residual, strict=True):
            B, M = run.pure_projector
            pe.append((run.t, e - B @ (M @ e)))
        return line_search(pe, f0, df)

    def identifiability(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        """Beyond the rank of the fitted design: a term must also be distinguishable from
        its confounders the model does not hold (an s^2 term from a dynamic stiffness
        change, which needs at least two distinct f* of that motion)."""
        t = fit.terms[ti]
        if t.effect == "added_mass":
            motion = "heave" if t.target == "z" else "pitch"
            fst = {
                round(r.f_hz * self.data.L / r.U, 9)
                for r in self.data.dynamic_runs
                if r.motion == motion
            }
            if len(fst) < 2:
                return False, (
                    f"an s^2 term from {len(fst)} {motion} frequency cannot be told from a "
                    "dynamic stiffness change (needs at least two f*)"
                )
        if t.effect == "nonlinear_stiffness":
            # only where it matters: a candidate the BIC rejects anyway is not called
            # unidentifiable (the report lists those separately)
            if self._cur_bic is not None and not fit.bic - self._cur_bic < DBIC_MAX:
                return True, ""
            return self._nonlinear_signature(fit, ti)
        return True, ""

    def _nonlinear_signature(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        """A nonlinear stiffness k q^2 (q^3) on input q must show in the dynamic runs of its
        own motion as what only it makes there: the second (q^2) or third (q^3) harmonic of
        that motion. The full estimate also draws on the run means and,
        through the static adjustment, on the static fit (Cbar): another input's
        nonlinearity biases the static fit and every dynamic run's mean, and a q^2 column of
        the wrong input then explains that bias (a spurious pitch-input nonlinearity when the
        heave one is missing). The estimate from the oscillating part alone, with the
        candidate's own residual, must be significant (|t| > 3) and of the same sign (the
        sign only where the harmonic estimate is significant)."""
        t = fit.terms[ti]
        inp = t.target.split(":")[0]
        motion = "heave" if inp == "z" else "pitch"
        pname = t.params[0].name
        k = fit.value(ti, pname)
        cols = []
        for run in self.data.runs:
            if run.static or run.motion != motion:
                cols.append(np.zeros(run.n))
                continue
            q = run.input_series[inp]
            c = q**2 if pname == "k2" else q**3
            # its distinctive harmonic: 2 w (q^2) or 3 w (q^3); the first harmonic of q^3
            # and the mean of q^2 are what linear terms and offsets also make
            kh = 2 if pname == "k2" else 3
            w = kh * 2 * np.pi * run.f_hz * run.t
            B = np.column_stack([np.cos(w), np.sin(w)])
            cols.append(B @ lsq(B, c))
        cw = np.concatenate(fit.noise.whiten_all(cols))
        e = np.concatenate(fit.white) + k * cw
        cc = float(cw @ cw)
        if cc <= 0:
            return False, f"no oscillating {pname} part in the {motion} runs"
        kh = float(cw @ e) / cc
        se = float(np.sqrt(fit.rss / max(fit.n, 1) / cc))
        if not (abs(kh) > 3 * se and np.sign(kh) == np.sign(k)):
            return False, (
                f"its harmonic signature in the {motion} runs is not significant or of the other "
                f"sign ({pname} from it {kh:.3g} +- {se:.2g}, full estimate {k:.3g}): the "
                "estimate rests on run means / the static fit (a bias another input's "
                "nonlinearity leaves there)"
            )
        return True, ""

    def prior_values(self, fit: ChannelFit, ti: int) -> dict[str, float]:
        """The quantities of term ``ti`` that carry a prior (:mod:`.priors`), by key."""
        t = fit.terms[ti]
        v = fit.term_values(ti)
        d = self.data
        g0 = d.static[self.channel][0][1:]
        e = t.effect
        if e == "added_mass":
            return {f"added_mass.{k}": x for k, x in v.items()}
        if e == "aero_stiffness":
            ref = max(abs(g0[COL[t.target]]), 0.1)
            return {"aero_stiffness.rel_dG0": v["dG0"] / ref}
        if e == "nonlinear_stiffness":
            inp = t.target.split(":")[0]
            qmax = max(float(np.max(np.abs(r.q[inp]))) for r in d.runs)
            lin = max(abs(g0[COL[inp]]) * qmax, 1e-12)
            nlv = abs(v.get("k2", 0.0)) * qmax**2 + abs(v.get("k3", 0.0)) * qmax**3
            return {"nonlinear_stiffness.ratio": nlv / lin}
        if e in ("aero_damping", "time_delay", "first_order_lag", "coupling", "offset"):
            return {f"{e}.{k}": x for k, x in v.items()}
        return {}

    def candidates_prior_check(self, fit: ChannelFit, ti: int) -> priors.PriorCheck:
        dbic = fit.bic - self._cur_bic if self._cur_bic is not None else -np.inf
        return priors.check(self.prior_values(fit, ti), dbic, DBIC_MAX)

    def plausible(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        """Checks of shape (a resonance bounded below Nyquist and distinctly resonant, a band
        wider than the records resolve, a line's joint Wald test) and the stated priors on
        size (:mod:`.priors`; no hard caps): outside its prior a candidate needs the prior's
        penalty more BIC evidence."""
        t = fit.terms[ti]
        v = fit.term_values(ti)
        d = self.data
        if t.effect == "sensor_resonance":
            lo, hi = fit.ci95(ti, "fn_hz")
            if not hi < 0.5 * self.fs:
                return False, "resonance frequency not bounded below Nyquist"
            if not resonant(fit, ti):
                return False, "damping not distinctly resonant"
            if damping_at_lower_bound(fit, ti):
                return False, (
                    f"damping zeta = {v['zeta']:.3g} at the lower bound of its range: a line "
                    "(periodic_disturbance), not a resonance"
                )
        elif t.effect == "coloured_disturbance":
            lo, hi = fit.ci95(ti, "fn_hz")
            if not (lo > 0 and hi < 0.5 * self.fs):
                return False, "band frequency not bounded inside (0, Nyquist)"
            width = 2 * v["zeta"] * v["fn_hz"]
            res = 1.0 / float(np.median([r.t[-1] for r in d.dynamic_runs]))
            if width < res:
                return False, (
                    f"band {width:.2g} Hz wide, narrower than the records resolve ({res:.2g} Hz): "
                    "a line (periodic_disturbance), not a band"
                )
        elif t.effect == "periodic_disturbance":
            p = joint_wald_p(fit, ti)
            if not p < ALPHA:
                return False, f"joint Wald p = {p:.3g} of the amplitudes"
        chk = self.candidates_prior_check(fit, ti)
        self.prior_checks[id(t)] = (t, chk)
        if not chk.passes:
            return False, chk.reason()
        return True, ""


def make_problems(data: ForcedOscillationData, base: str) -> list[ForcedChannel]:
    val = data.validation_data()
    return [ForcedChannel(data, c, base, val) for c in CHANNELS]


# ----------------------------------------------------------------------------- session


def motion_runs(data: ForcedOscillationData, motion: str | None = None) -> list[int]:
    return [
        i
        for i, r in enumerate(data.runs)
        if not r.static and (motion is None or r.motion == motion)
    ]


def frf(run: FORun, y: np.ndarray) -> complex:
    """Complex gain at the forcing frequency, output over the run's motion input (z/L or
    theta), by least-squares sine fits of both."""
    inp = MOTION_INPUT[run.motion]
    _, Y = harmonic_fit(run, y, K_IN)
    return complex(Y[0] / run.X[inp][1])


def phase_average(run: FORun, y: np.ndarray, bins: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Phase-averaged cycle of y: (phase bin centres (rad), mean of y per bin)."""
    ph = np.mod(2 * np.pi * run.f_hz * run.t, 2 * np.pi)
    k = np.minimum((ph / (2 * np.pi) * bins).astype(int), bins - 1)
    cnt = np.bincount(k, minlength=bins)
    s = np.bincount(k, weights=y, minlength=bins)
    return (np.arange(bins) + 0.5) * 2 * np.pi / bins, s / np.maximum(cnt, 1)


class ForcedSession:
    """Forced-oscillation identification: data, channel problems and what the report needs
    (a :class:`~.protocols.Session`)."""

    kind = "forced_oscillation"

    def __init__(self, bundle: Bundle, model: str):
        self.bundle = bundle
        self.model = model
        self.data = ForcedOscillationData(bundle)
        self.problems = make_problems(self.data, model)
        self.channels = [p.channel for p in self.problems]

    def run_loop(self, max_steps: int, log: Log = None) -> LoopResult:
        """The loop over CZ and CMY together (the best candidate of either is applied) on
        the estimation part, each candidate judged on the held-out blocks too; then every
        model of the loop refitted on all the data (:func:`refit_result`): the held-out
        blocks judged the structure, every sample informs its parameters. The loop's own
        session and result stay as ``est_session`` / ``est_result`` (validation section)."""
        res = close_loop(self.problems, max_steps=max_steps, log=log)
        self.near_ties = near_ties(res)
        if not self.data.val_runs:
            return res
        self.est_session = copy.copy(self)
        self.est_result = res
        self.data = ForcedOscillationData(self.bundle, holdout=0.0)
        self.problems = [ForcedChannel(self.data, c, self.model) for c in CHANNELS]
        out = refit_result(res, self.problems)
        self._final_ids = {id(f) for f in out.final.values()}
        return out

    # -- error measures -------------------------------------------------------------------
    validation_measure = (
        "NRMSE of the free-run prediction (the model synthesised from the measured inputs) on "
        "the held-out blocks, which no fit saw"
    )

    def held_out_text(self) -> str:
        n = len(self.data.val_runs)
        return (
            f"the last {100 * self.data.holdout:g} % of each of {n} dynamic runs (every "
            "motion and frequency keeps its first part for estimation); static runs not held out"
        )

    def nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        """NRMSE per channel over all dynamic runs (the static runs are the static fit)."""
        idx = motion_runs(self.data)
        out = {}
        for p in self.problems:
            y = p.observations()
            f = fits[p.channel]
            out[p.channel] = nrmse([y[i] for i in idx], [f.prediction[i] for i in idx])
        return out

    def nrmse_groups(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        out = {}
        for p in self.problems:
            y = p.observations()
            f = fits[p.channel]
            for m in ("heave", "pitch"):
                idx = motion_runs(self.data, m)
                if idx:
                    out[f"{p.channel}/{m}"] = nrmse(
                        [y[i] for i in idx], [f.prediction[i] for i in idx]
                    )
        return out

    # -- parameters -----------------------------------------------------------------------
    def static_parameters(self) -> dict:
        """Static fits with 95 % intervals: per channel mean, dC/d(z/L), dC/dtheta (1/rad);
        CX mean."""
        d = self.data
        out = {}
        names = ("mean", "dC_dzL", "dC_dtheta")
        for c in CHANNELS:
            beta, cov = d.static[c]
            sd = np.sqrt(np.diag(cov))
            out[c] = {
                n: {"value": float(b), "ci95": [float(b - 1.96 * s), float(b + 1.96 * s)]}
                for n, b, s in zip(names, beta, sd, strict=True)
            }
        s = np.sqrt(d.CX_var)
        out["CX"] = {"mean": {"value": d.CX, "ci95": [d.CX - 1.96 * s, d.CX + 1.96 * s]}}
        return out

    def report_term(self, fit: ChannelFit, ti: int) -> tuple[ParamValues, ParamIntervals]:
        t = fit.terms[ti]
        vals = fit.term_values(ti)
        if t.effect == "periodic_disturbance":
            times = [r.t for r in self.data.runs]
            return periodic_report(fit, ti, times), periodic_intervals(fit, ti, times)
        cis = {n: list(fit.ci95(ti, n)) for n in vals}
        if t.effect == "added_mass" and id(fit) in getattr(self, "_final_ids", ()):
            # near-tie alternatives of a step on this channel: the final interval spans the
            # added mass each alternative model gave (near_ties)
            for nt in getattr(self, "near_ties", []):
                if nt["channel"] == t.channel and nt["param"] in cis:
                    n = nt["param"]
                    lo, hi = nt["span_ci95"]
                    cis[n] = [min(cis[n][0], lo), max(cis[n][1], hi)]
        if t.effect == "added_mass":
            # an undecided whole-hypothesis comparison (the lag lowers the BIC, but by less
            # than the acceptance margin): the interval covers both hypotheses' values
            pools = [self.problems] + [getattr(self, "est_session", self).problems]
            p = next(
                (
                    q
                    for ps in pools
                    for q in ps
                    if q.channel == t.channel
                    and [a.size for a in q.observations()] == [a.size for a in fit.residual]
                ),
                None,
            )
            h = p.lag_hypothesis(fit) if p is not None else None
            if h is not None and DBIC_MAX <= h["delta_bic"] < 0:
                n = h["param"]
                cis[n] = [min(cis[n][0], h["joint_ci95"][0]), max(cis[n][1], h["joint_ci95"][1])]
        return vals, cis

    # -- evidence -------------------------------------------------------------------------
    def residual_shape(self, diag: Diagnosis, motion: str) -> str:
        """Shape of the residual at the forcing frequency against f*, from the significant
        runs of one motion: in-phase and quadrature parts relative to the input."""
        pts = []
        sig_runs = set()
        for run, amp, cov in diag.arrays.get("frf_residual", []):
            if run.motion != motion:
                continue
            v = np.array([amp.real, -amp.imag])
            if float(v @ np.linalg.solve(cov, v)) < 9.0:  # below 3 standard errors
                continue
            sig_runs.add(run.id)
            dh = amp / run.X[MOTION_INPUT[motion]][1]
            pts.append((run.f_hz * self.data.L / run.U, dh))
        if len(pts) < 3:
            return ""
        fs_ = np.array([p[0] for p in pts])
        dh = np.array([p[1] for p in pts])
        parts = []
        for name, v in (("in-phase", dh.real), ("quadrature", dh.imag)):
            if np.all(np.abs(v) > 0) and (np.all(v > 0) or np.all(v < 0)):
                b = np.polyfit(np.log(fs_), np.log(np.abs(v)), 1)[0]
                parts.append(f"{name} part {'+' if v[0] > 0 else '-'}, grows as f*^{b:.1f}")
            else:
                parts.append(f"{name} part changes sign")
        text = (
            f"residual/input at the forcing frequency over {len(pts)} {motion} runs: "
            + "; ".join(parts)
        )
        if len(self.data.speeds) > 1:
            text += "; " + self.collapse(
                pts_runs=[
                    (run, amp / run.X[MOTION_INPUT[motion]][1])
                    for run, amp, _ in diag.arrays.get("frf_residual", [])
                    if run.motion == motion and run.id in sig_runs
                ]
            )
        return text

    def collapse(self, pts_runs) -> str:
        """Does the residual FRF collapse on f* (aerodynamic) or on f (measurement chain)?"""
        if len({r.U for r, _ in pts_runs}) < 2:
            return ""
        dh = np.array([v for _, v in pts_runs])
        rss = {}
        for name, x in (
            ("f*", np.array([r.f_hz * self.data.L / r.U for r, _ in pts_runs])),
            ("f", np.array([r.f_hz for r, _ in pts_runs])),
        ):
            x = x / x.max()
            A = np.column_stack([x, x**2]).astype(complex)
            c, *_ = np.linalg.lstsq(A, dh, rcond=None)
            rss[name] = float(np.sum(np.abs(dh - A @ c) ** 2))
        better = "f*" if rss["f*"] < rss["f"] else "f"
        ratio = max(rss.values()) / max(min(rss.values()), 1e-300)
        return (
            f"collapses better on {better} across speeds {self.data.speeds} (RSS ratio {ratio:.2g})"
        )

    def evidence(self, step: Step) -> str:
        t = step.term
        dg = step.diag_before
        fam: dict[str, list] = {}
        for f in dg.findings:
            fam.setdefault(f.family, []).append(f)
        bits = []
        forcing = [f for f in fam.get("forcing", []) if f.run]
        if forcing:
            by_m: dict[str, set] = {}
            for f in forcing:
                by_m.setdefault(dict(f.extra).get("motion", "?"), set()).add(f.run)
            ndyn = {m: len(motion_runs(self.data, m)) for m in by_m}
            p_min = min(f.p_value for f in forcing)
            # a p-value the float rounded to 0 is below 1e-16, not 0
            p_txt = f"{p_min:.1e}" if p_min >= P_FLOOR else f"< {P_FLOOR:.0e}"
            bits.append(
                "harmonic Wald tests (HAC, Holm) reject in "
                + ", ".join(f"{len(v)}/{ndyn[m]} {m} runs" for m, v in sorted(by_m.items()))
                + f" (smallest p {p_txt})"
            )
        motion = {"z": "heave", "theta": "pitch"}.get(t.target.split(":")[0])
        if (
            t.effect in ("added_mass", "aero_stiffness", "aero_damping", "nonlinear_stiffness")
            and motion
        ):
            sh = self.residual_shape(dg, motion)
            if sh:
                bits.append(sh)
        elif t.effect in CHAIN + ("coupling",):
            for m in ("heave", "pitch"):
                sh = self.residual_shape(dg, m)
                if sh:
                    bits.append(sh)
        for key in ("mean", "trend", "spectral", "whiteness"):
            if (
                key in fam
                and t.effect
                in {
                    "mean": ("offset", "nonlinear_stiffness"),
                    "trend": ("drift",),
                    "spectral": (
                        "periodic_disturbance",
                        "coloured_disturbance",
                        "sensor_resonance",
                    ),
                    "whiteness": (
                        "coloured_disturbance",
                        "sensor_resonance",
                        "periodic_disturbance",
                    ),
                }[key]
            ):
                bits.append("; ".join(f.description for f in fam[key][:3]))
        return "; ".join(bits)

    def free_fit_reference(self) -> dict:
        """Reference only: the QUM heave row refitted freely (Cbar, stiffness and damping) to
        the heave runs. It reaches a lower NRMSE than the predictive QUM by biasing the
        coefficients: what the seed's predictive structure avoids."""
        out = {}
        d = self.data
        idx = motion_runs(d, "heave")
        if not idx:
            return out
        for c in CHANNELS:
            rows, ys = [], []
            for i in idx:
                r = d.runs[i]
                q = r.input_series["z"]
                qd = r.synth(r.p(d.L) * r.X["z"][1:])
                rows.append(np.column_stack([np.ones(r.n), q, qd]))
                ys.append(r.y[c])
            A = np.vstack(rows)
            y = np.concatenate(ys)
            b = lsq(A, y)
            out[f"{c}/heave"] = {
                "nrmse": nrmse([y], [A @ b]),
                "dC_dzL": float(b[1]),
                "damping_G1": float(b[2]),
                "static_dC_dzL": float(d.static[c][0][1]),
            }
        return out

    def notes(self, result: LoopResult) -> list[str]:
        d = self.data
        notes = []
        if d.V is None or d.IV is None:
            notes.append(
                "body.V_m3 / body.IV_m5 missing: c_m refers to V = A L, c_j to IV = A L^3 / 12"
            )
        for p in self.problems:
            f = result.final[p.channel]
            for i, t in enumerate(f.terms):
                if t.effect == "added_mass":
                    lo, hi = f.ci95(i, t.params[0].name)
                    v = f.value(i, t.params[0].name)
                    hac = np.sqrt(
                        f.cov_hac[f.names.index((i, t.params[0].name))][
                            f.names.index((i, t.params[0].name))
                        ]
                    )
                    tot = f.std(i, t.params[0].name)
                    notes.append(
                        f"{t.params[0].name} = {v:.4g}, 95 % interval [{lo:.4g}, {hi:.4g}] "
                        f"(+-{100 * 1.96 * tot / abs(v):.1f} %); noise alone gives "
                        f"+-{100 * 1.96 * hac / abs(v):.1f} %, the rest is the uncertainty of the "
                        "static derivatives it is measured against"
                    )
        return notes

    def figures(self, result: LoopResult) -> list[Figure]:
        return _fig_forced(self, result)

    def validation_nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float | None]:
        """Held-out free-run NRMSE per channel (None: nothing held out)."""
        return {p.channel: p.validation_error(fits[p.channel]) for p in self.problems}

    def extra_sections(self, result: LoopResult) -> dict:
        est = getattr(self, "est_session", self)
        res = getattr(self, "est_result", result)
        return {
            "validation": validation_section(est, res),
            "priors": prior_section(est.problems, res),
            "hypotheses": self.hypotheses(result),
            "near_ties": getattr(self, "near_ties", []),
        }

    def hypotheses(self, result: LoopResult) -> list[dict]:
        """Whole-hypothesis comparison per channel of the final model holding an added mass
        and no measurement-chain term: added mass alone against added mass + first-order
        lag (:meth:`ForcedChannel.lag_hypothesis`), with the verdict: 'lag' (the joint
        hypothesis wins by more than the acceptance margin: the loop then tries the lag),
        'near-tie' (it lowers the BIC by less: the reported interval of the added mass spans
        both) or 'added mass' (the lag adds nothing)."""
        out = []
        for p in self.problems:
            f = result.final[p.channel]
            h = p.lag_hypothesis(f)
            if h is None:
                continue
            d = h["delta_bic"]
            verdict = "lag" if d < DBIC_MAX else ("near-tie" if d < 0 else "added mass")
            out.append({"channel": p.channel, "verdict": verdict, **h})
        return out


def near_ties(res: LoopResult) -> list[dict]:
    """For every step with near-tie alternatives (accepted rivals of the same round and
    channel within ``AMBIGUOUS`` BIC units): the added-mass parameter under the chosen model
    and under each alternative, and the span of their 95 % intervals (what the data cannot
    decide between, the reported final interval includes)."""
    out = []
    for st in res.steps:
        if not st.alternatives:
            continue
        rnd = next((a.round for a in res.attempts if a.term is st.term), None)
        alts = {(e, t) for e, t, _ in st.alternatives}
        rivals = [
            a
            for a in res.attempts
            if a.round == rnd
            and a.accepted
            and a.fit is not None
            and a.term.channel == st.term.channel
            and (a.term.effect, a.term.target) in alts
        ]
        ti = st.fit_after.term_index("added_mass")
        if ti is None:
            continue
        name = st.fit_after.terms[ti].params[0].name
        models = [(st.term.label, st.fit_after, st.delta_bic, st.validation_after)] + [
            (a.term.label, a.fit, a.delta_bic, a.validation_after) for a in rivals
        ]
        rows = []
        for label, f, dbic, val in models:
            j = f.term_index("added_mass")
            rows.append(
                {
                    "model": label,
                    "delta_bic": dbic,
                    "validation_nrmse": val,
                    "value": f.value(j, name),
                    "ci95": list(f.ci95(j, name)),
                }
            )
        out.append(
            {
                "channel": st.term.channel,
                "step": st.term.label,
                "alternatives": [a.term.label for a in rivals],
                "param": name,
                "under_each": rows,
                "span_ci95": [min(r["ci95"][0] for r in rows), max(r["ci95"][1] for r in rows)],
            }
        )
    return out


def refit_result(res: LoopResult, problems: Sequence[ChannelProblem]) -> LoopResult:
    """``res`` with every fit (base, after each step, final) refitted with the same
    structure on ``problems`` (the same channels on all the data), started from the loop's
    values; the diagnoses (residual tests) stay the loop's, on the estimation part (a
    rediagnosis on all data would cost 0.6 s of the example's 10 s budget and test the same
    structure); steps keep their dBIC, alternatives and validation errors from the loop; the
    attempts are the loop's."""
    from .core import fit_channel

    by_ch = {p.channel: p for p in problems}
    fits: dict[int, ChannelFit] = {}

    def refit(f: ChannelFit) -> ChannelFit:
        if id(f) not in fits:
            start = {(i, n): f.theta[j] for j, (i, n) in enumerate(f.names)}
            fits[id(f)] = fit_channel(by_ch[f.channel], f.terms, start=start)
        return fits[id(f)]

    steps = []
    for st in res.steps:
        fa = refit(st.fit_after)
        ti = len(fa.terms) - 1
        vals = fa.term_values(ti)
        steps.append(
            replace(
                st,
                fit_before=refit(st.fit_before),
                fit_after=fa,
                params=vals,
                ci95={n: fa.ci95(ti, n) for n in vals},
            )
        )
    return LoopResult(
        {c: refit(f) for c, f in res.base.items()},
        dict(res.base_diag),
        {c: refit(f) for c, f in res.final.items()},
        dict(res.final_diag),
        steps,
        res.attempts,
    )


def validation_section(session, result: LoopResult) -> dict:
    """Estimation and held-out (validation) NRMSE of the baseline, after every step and of
    the final model, on every channel, and what is held out."""
    fits = dict(result.base)
    rows = [{"stage": "baseline", **_nrmse_pair(session, fits)}]
    for s in result.steps:
        fits = dict(fits)
        fits[s.term.channel] = s.fit_after
        rows.append({"stage": f"+{s.term.label}", **_nrmse_pair(session, fits)})
    return {
        "held_out": session.held_out_text(),
        "measure": session.validation_measure,
        "stages": rows,
        "final": _nrmse_pair(session, result.final),
    }


def _nrmse_pair(session, fits) -> dict:
    return {"estimation": session.nrmse(fits), "validation": session.validation_nrmse(fits)}


def prior_section(problems, result: LoopResult) -> list[dict]:
    """Per judged candidate: its priors, their penalties and whether a prior decided."""
    out = []
    for a in result.attempts:
        for p in problems:
            hit = getattr(p, "prior_checks", {}).get(id(a.term))
            if hit is not None and hit[0] is a.term:
                out.append(
                    {
                        "round": a.round,
                        "effect": a.term.effect,
                        "channel": a.term.channel,
                        "target": a.term.target,
                        "accepted": a.accepted,
                        **hit[1].as_dict(),
                    }
                )
    return out


def _runs_for_figures(data: ForcedOscillationData, motion: str, n: int = 3) -> list[int]:
    idx = motion_runs(data, motion)
    if len(idx) <= n:
        return idx
    pick = np.linspace(0, len(idx) - 1, n).round().astype(int)
    return [idx[i] for i in sorted(set(pick))]


INPUT_LABEL = {"z": ("z/L", "[-]"), "theta": ("theta", "[rad]")}  # the model's inputs


def _fig_forced(session: ForcedSession, result: LoopResult) -> list[Figure]:
    from aerohandling.core.report import figure, grid_figure

    from .report import plot_residual_acf, plot_residual_ccf
    from .stats import pooled_psd

    d = session.data
    figs: list[Figure] = []
    stages = [("baseline", result.base)]
    fits = dict(result.base)
    for s in result.steps:
        fits = dict(fits)
        fits[s.term.channel] = s.fit_after
        stages.append((f"+{s.term.effect}[{s.term.channel}]", fits))
    final = result.final
    colors = ["tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"]
    chans = ", ".join(p.channel for p in session.problems)

    # 1. fits: a few cycles of the highest-frequency run of each motion
    fig, axes = grid_figure(10, 6.4, 2, 2)
    for col, motion in enumerate(("heave", "pitch")):
        idx = motion_runs(d, motion)
        if not idx:
            continue
        ri = idx[-1]
        run = d.runs[ri]
        n = min(run.n, int(3 * d.fs / run.f_hz))
        for row, p in enumerate(session.problems):
            ax = axes[row][col]
            ax.plot(run.t[:n], p.observations()[ri][:n], color="0.6", lw=0.8, label="measured")
            ax.plot(
                run.t[:n], result.base[p.channel].prediction[ri][:n], "r--", label=session.model
            )
            ax.plot(run.t[:n], final[p.channel].prediction[ri][:n], "b-", lw=1.2, label="final")
            ax.set_title(f"{p.channel}, {motion} {run.f_hz:g} Hz, U = {run.U:g} m/s", fontsize=10)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"{p.channel} [-]")
            ax.legend(fontsize=7)
    figs.append((
        "Fits",
        figure(fig, f"Measured and modelled {chans} (dimensionless) against time in s, "
               "highest-frequency heave and pitch runs",
               "Three cycles of the highest-frequency run of each motion."),
    ))  # fmt: skip

    # 2. per-frequency gain and phase against f*, one figure per channel
    for p in session.problems:
        fig, axes = grid_figure(10, 6.4, 2, 2)
        y = p.observations()
        for mi, motion in enumerate(("heave", "pitch")):
            idx = motion_runs(d, motion)
            if not idx:
                continue
            fst = np.array([d.runs[i].f_hz * d.L / d.runs[i].U for i in idx])
            h = np.array([frf(d.runs[i], y[i]) for i in idx])
            axg, axp = axes[0][mi], axes[1][mi]
            axg.plot(fst, np.abs(h), "ko", ms=4, label="data")
            axp.plot(fst, np.degrees(np.angle(h)), "ko", ms=4)
            for si, (name, fs_) in enumerate(stages):
                hm = np.array([frf(d.runs[i], fs_[p.channel].prediction[i]) for i in idx])
                o = np.argsort(fst)
                axg.plot(fst[o], np.abs(hm)[o], "-", color=colors[si % len(colors)], label=name)
                axp.plot(fst[o], np.degrees(np.angle(hm))[o], "-", color=colors[si % len(colors)])
            inp, unit = INPUT_LABEL[MOTION_INPUT[motion]]
            per = "[-]" if unit == "[-]" else "[1/rad]"
            axg.set_title(f"{p.channel} / {inp} ({motion})", fontsize=10)
            axp.set_xlabel("f* = f L / U [-]")
            axg.set_xlabel("f* = f L / U [-]")
            axg.set_ylabel(f"gain |{p.channel} / {inp}| {per}")
            axp.set_ylabel("phase [deg]")
            axg.legend(fontsize=7)
        figs.append((
            f"Per-frequency gain and phase: {p.channel}",
            figure(fig, f"Gain and phase in deg of {p.channel} over z/L (heave) and theta in rad "
                   "(pitch) against the reduced frequency f* = f L / U, data and each model of "
                   "the loop",
                   "Least-squares sine fits (with harmonics) of each run; lines: each model of "
                   "the loop."),
        ))  # fmt: skip

    # 3. residual autocorrelation and residual-input cross-correlation
    ms_per = 1000.0 / d.fs
    fig, axes = grid_figure(10, 6.4, 2, len(session.problems))
    for pi, p in enumerate(session.problems):
        plot_residual_acf(axes[0][pi], p.channel, result, ms_per, "ms")
        plot_residual_ccf(axes[1][pi], p.channel, result, ms_per, "ms", "input")
    figs.append((
        "Residual autocorrelation and residual-input cross-correlation",
        figure(fig, "Autocorrelation of the whitened residuals and cross-correlation of the "
               "residuals with the input against lag in ms, baseline and final model, "
               "with 99 % bounds"),
    ))  # fmt: skip

    # 4. residual PSD
    fig, axes = grid_figure(10, 3.8, 1, len(session.problems))
    nper = max(16, 2 ** int(np.floor(np.log2(min(d.fs, min(r.n for r in d.runs))))))
    for pi, p in enumerate(session.problems):
        ax = axes[0][pi]
        for name, f_, c in (
            ("baseline", result.base[p.channel], "r"),
            ("final", final[p.channel], "b"),
        ):
            fq, ps, _ = pooled_psd(f_.residual, d.fs, nper)
            ax.semilogy(fq, ps, c, lw=0.8, label=name + " residual")
        ax.semilogy(fq, final[p.channel].noise.psd(fq), "k--", lw=1, label="noise model")
        ax.set_title(f"{p.channel}: residual PSD", fontsize=10)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"PSD of the {p.channel} residual [1/Hz]")
        ax.legend(fontsize=7)
    figs.append((
        "Residual PSD",
        figure(fig, "Power spectral density in 1/Hz of the residuals of the baseline and final "
               "model and of the noise model against frequency in Hz",
               "Welch, pooled over runs."),
    ))  # fmt: skip

    # 5. Lissajous curves (phase-averaged cycles)
    from matplotlib.ticker import MaxNLocator

    fig, axes = grid_figure(10, 6.8, 2, 3)
    for row, (motion, ch) in enumerate((("heave", "CZ"), ("pitch", "CMY"))):
        p = next((q for q in session.problems if q.channel == ch), None)
        if p is None:
            continue
        for col, ri in enumerate(_runs_for_figures(d, motion, 3)):
            run = d.runs[ri]
            inp = MOTION_INPUT[motion]
            _, u = phase_average(run, run.q[inp])
            ax = axes[row][col]
            for name, series, style in (
                ("data", p.observations()[ri], "k-"),
                (session.model, result.base[ch].prediction[ri], "r--"),
                ("final", final[ch].prediction[ri], "b-"),
            ):
                _, v = phase_average(run, series)
                ax.plot(np.r_[u, u[:1]], np.r_[v, v[:1]], style, lw=1, label=name)
            label, unit = INPUT_LABEL[inp]
            ax.set_title(
                f"{ch} vs {label}, {run.f_hz:g} Hz (f* = {run.f_hz * d.L / run.U:.3f})",
                fontsize=10,
            )
            ax.set_xlabel(f"{label} {unit}")
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.set_ylabel(f"{ch} [-]")
            ax.legend(fontsize=7)
    figs.append((
        "Lissajous curves",
        figure(fig, "Phase-averaged cycles of CZ against z/L (heave) and CMY against theta in "
               "rad (pitch), data, base and final model, three frequencies each",
               "Phase-averaged over all cycles of each run."),
    ))  # fmt: skip
    return figs
