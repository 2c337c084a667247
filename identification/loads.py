"""Load time series (aerodynamic load fluctuations, FORMAT.md §1 ``load_time_series``) under a
smooth spectral model.

Base model per channel: a common mean and a low-order AR spectrum (order <= ``P_LOAD``, the
smallest that whitens by Ljung-Box or the BIC choice), fitted per speed, so the same shape in
Strouhal number St = f sqrt(A) / U is not assumed but can be checked. What it lacks:

* ``periodic_disturbance``: a line (deterministic sinusoid, per-run amplitude and phase);
* ``sensor_resonance``: a second-order mode of the balance in cascade (a pole pair of the noise
  model), fixed in Hz across speeds (the seed's 11.7 Hz balance mode);
* ``coloured_disturbance``: an additive band (peak factor of the noise model) at a Strouhal
  number fixed across speeds (a wake mode); with one speed it cannot be told from a resonance
  by scaling, only by shape, and the report says so;
* ``offset`` (per-run mean shifts, balance zero), ``drift`` (trend within runs), ``coupling``
  (instantaneous regression on another load channel: a shared wake mode).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from aerohandling.measurements.bundle import Bundle, BundleError

from . import priors
from .core import (
    ALPHA,
    DBIC_MAX,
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
    nrmse,
    pooled_psd,
    psd_peaks,
    wald_p,
)

P_LOAD = 8
PEAK_RATIO = 1.5
LOAD_CHANNELS = ("CY", "CMZ", "CMX")


@dataclass
class GroupedNoise:
    """One AR noise model per speed group; segments are whitened with their run's model."""

    models: dict[float, NoiseModel]
    run_speed: list[float]
    fs: float
    factors: tuple = ()
    _i: list[int] = field(default_factory=lambda: [0])

    @property
    def order(self) -> int:
        return sum(m.order for m in self.models.values())

    @property
    def lag(self) -> int:
        return max(m.lag for m in self.models.values())

    @property
    def sigma(self) -> float:
        return float(np.sqrt(np.mean([m.sigma**2 for m in self.models.values()])))

    def whiten_all(self, segs):
        out = []
        for s, U in zip(segs, self.run_speed, strict=True):
            m = self.models[U]
            w = m.whiten(s)
            out.append(w[self.lag - m.lag :])
        return out

    def whiten(self, x):  # single segment: the first speed's model (for plots only)
        return next(iter(self.models.values())).whiten(x)

    def psd(self, f):
        return next(iter(self.models.values())).psd(f)

    def describe(self) -> dict:
        return {f"U={U:g}": m.describe() for U, m in self.models.items()}


#: fraction of every run held out at its end for validation [est] (at most so much that the
#: estimation part keeps 512 samples; a run whose held-out block would be under
#: ``HOLDOUT_MIN`` samples is not held out)
HOLDOUT = 0.2
HOLDOUT_MIN = 128


@dataclass
class LRun:
    id: str
    t: np.ndarray
    U: float
    y: dict[str, np.ndarray]
    t_ref: float | None = None  # drift reference: the estimation part's mean time (s)


class LoadData:
    def __init__(self, bundle: Bundle, holdout: float = HOLDOUT):
        self.bundle = bundle
        body = bundle.body
        self.L = float(body["L_m"])
        self.A = float(body["A_m2"])
        self.fs = bundle.sample_rate_hz
        self.runs = []
        self.val_runs: dict[int, LRun] = {}  # held-out end blocks by run index
        for rid, r in bundle.runs.items():
            U = float(r.meta.get("U_mps", body.get("U_mps")))
            if r.t.size < 512:
                raise BundleError(
                    f"{bundle.path.name}: run '{rid}' has {r.t.size} samples; a spectral model "
                    "needs at least 512"
                )
            n = r.t.size
            m = n - min(int(round(holdout * n)), n - 512)
            if holdout > 0 and n - m >= HOLDOUT_MIN:
                est = LRun(rid, r.t[:m], U, {k: v[:m] for k, v in r.signals.items()})
                est.t_ref = float(est.t.mean())
                self.val_runs[len(self.runs)] = LRun(
                    rid, r.t[m:], U, {k: v[m:] for k, v in r.signals.items()}, est.t_ref
                )
                self.runs.append(est)
            else:
                self.runs.append(LRun(rid, r.t, U, dict(r.signals)))
        self.speeds = sorted({r.U for r in self.runs})
        self.channels = [c for c in bundle.signal_names if c in LOAD_CHANNELS]

    def st(self, f: float, U: float) -> float:
        return f * np.sqrt(self.A) / U


class LoadChannel(ChannelProblem):
    def __init__(self, data: LoadData, channel: str):
        self.data = data
        self.channel = channel
        self.fs = data.fs
        self._y = [r.y[channel] for r in data.runs]
        self._cache: dict = {}
        self._cur_bic: float | None = None
        self.prior_checks: dict = {}

    def observations(self):
        return self._y

    def _mean(self, ri: int, channel: str) -> float:
        """Mean of ``channel`` in the estimation part of run ``ri`` (a held-out block is
        demeaned with it, as the model would be used)."""
        return float(np.mean(self.data.runs[ri].y[channel]))

    def validation_runs(self) -> list:
        """Runs with their held-out end blocks in place (runs not held out as they are)."""
        d = self.data
        return [d.val_runs.get(i, r) for i, r in enumerate(d.runs)]

    def validation_error(self, fit: ChannelFit) -> float | None:
        """One-step-ahead (innovation) error of the fitted spectral model on the held-out end
        blocks: the deterministic part (mean, offsets, drift, coupling, line) predicted from
        the fit, the rest whitened by the fitted noise model (the one-step predictor of a
        stationary AR process), rms over the held-out signal's standard deviation: the same
        measure as the estimation NRMSE of :meth:`LoadSession.nrmse`."""
        d = self.data
        if not d.val_runs:
            return None
        runs = self.validation_runs()
        nl = {}
        nlin = 0
        for j, (i, name) in enumerate(fit.names):
            prm = next(p for p in fit.terms[i].params if p.name == name)
            if prm.linear:
                nlin = j + 1
            else:
                nl[(i, name)] = float(fit.theta[j])
        _, X = self.design(fit.terms, nl, None, runs)
        beta = fit.theta[:nlin]
        idx = sorted(d.val_runs)
        ys = [r.y[self.channel] for r in runs]
        e = [y - (x @ beta if beta.size else 0.0) for y, x in zip(ys, X, strict=True)]
        w = fit.noise.whiten_all(e)
        wv = np.concatenate([w[i] for i in idx])
        yv = np.concatenate([runs[i].y[self.channel] for i in idx])
        return float(np.sqrt(np.mean(wv**2)) / max(np.std(yv), 1e-300))

    def base_terms(self):
        return (Term("base", self.channel, "spectral", (Param("mean", 0.0),)),)

    def design(self, terms, nl, fixed, runs=None):
        d = self.data
        cols = [(i, p.name) for i, t in enumerate(terms) for p in t.params if p.linear]
        y0s, Xs = [], []
        for ri, run in enumerate(d.runs if runs is None else runs):
            n = run.t.size
            X = np.zeros((n, len(cols)))
            for j, (i, pname) in enumerate(cols):
                t = terms[i]
                if t.effect == "base":
                    X[:, j] = 1.0
                elif t.effect == "offset":
                    X[:, j] = 1.0 if int(pname.split("_")[1]) == ri else 0.0
                elif t.effect == "drift":
                    X[:, j] = drift_column(run.t, run.t_ref)
                elif t.effect == "coupling":
                    X[:, j] = run.y[t.target] - self._mean(ri, t.target)
                elif t.effect == "periodic_disturbance":
                    X[:, j] = periodic_column(run.t, t, pname, ri)
            y0s.append(np.zeros(n))
            Xs.append(X)
        return y0s, Xs

    def noise(self, terms, nl, residual, base):
        """Per-speed AR models of the current residual (deterministic parts removed) with the
        structure's resonance / band factors removed first."""
        d = self.data
        if residual is None:
            y0, X = self.design(terms, nl, None)
            beta = None
            Xa = np.vstack(X)
            ya = np.concatenate(self._y)
            beta = gram_pinv(Xa) @ (Xa.T @ ya)
            residual = [a - b @ beta for a, b in zip(self._y, X, strict=True)]
        # the band is centred at a Strouhal number (converted to Hz per speed below), a
        # resonance in Hz (the same at every speed)
        fac = noise_factors(terms, nl, band_centre="st")
        key = (
            tuple(np.round([float(np.sum(r[:50])) for r in residual], 12)),
            tuple((k, round(a, 9), round(b, 9), round(c, 9)) for k, a, b, c in fac),
        )
        if key in self._cache:
            return self._cache[key]
        models = {}
        for U in d.speeds:
            segs = [e for e, r in zip(residual, d.runs, strict=True) if r.U == U]
            f_u = [(k, fn * U / np.sqrt(d.A) if k == "band" else fn, z, zd) for k, fn, z, zd in fac]
            order = None
            if fac and base is not None and isinstance(base, GroupedNoise):
                order = base.models[U].order
            models[U] = fit_noise(segs, self.fs, p_max=P_LOAD, order=order, factors=f_u)
        nz = GroupedNoise(models, [r.U for r in d.runs], self.fs, tuple(fac))
        if len(self._cache) > 128:
            self._cache.clear()
        self._cache[key] = nz
        return nz

    noise_refinements = 1

    def diagnose(self, fit: ChannelFit) -> Diagnosis:
        d = self.data
        ch = self.channel
        nz = fit.noise
        tests: list[tuple[float, Finding]] = []
        s2 = fit.rss / max(fit.n, 1)
        for run, w in zip(d.runs, fit.white, strict=True):
            B = np.column_stack([np.ones(run.t.size), run.t - run.t.mean()])
            m = nz.models[run.U]
            Bw = m.whiten(B)[nz.lag - m.lag :]
            Gi = gram_pinv(Bw)
            c = Gi @ (Bw.T @ w)
            cov = s2 * Gi
            p = wald_p(c[:1], cov[:1, :1])
            tests.append(
                (p, Finding("mean", ch, f"residual mean in run '{run.id}'", p, 0.0, run.id))
            )
            p = wald_p(c[1:], cov[1:, 1:])
            tests.append(
                (p, Finding("trend", ch, f"residual trend in run '{run.id}'", p, 0.0, run.id))
            )
        lb_q, lb_p = ljung_box(fit.white, lags=25, dof=max(m.order for m in nz.models.values()))
        tests.append(
            (lb_p, Finding("whiteness", ch, "whitened residual not white (Ljung-Box)", lb_p))
        )
        nper = int(min(1024, min(w.size for w in fit.white) // 2))
        peaks, f_psd, psd = psd_peaks(
            fit.white, self.fs, nper, alpha=ALPHA, fmin=0.2, smooth_bins=31
        )
        df = self.fs / nper
        for pk in peaks:
            if pk.ratio >= PEAK_RATIO:
                desc = (
                    f"whitened residual PSD peak at {pk.f_hz:.2f} Hz ({pk.ratio:.1f}x, "
                    f"width {pk.width_hz:.2f} Hz)"
                )
                tests.append(
                    (
                        pk.p_value,
                        Finding(
                            "spectral",
                            ch,
                            desc,
                            pk.p_value,
                            pk.f_hz,
                            None,
                            (("width_hz", pk.width_hz), ("df", df)),
                        ),
                    )
                )
        for other in d.channels:
            if other == ch:
                continue
            u = [r.y[other] - r.y[other].mean() for r in d.runs]
            uw = nz.whiten_all(u)
            _, _, p = ccf_test(fit.white, uw, maxlag=0)
            tests.append(
                (
                    p,
                    Finding(
                        "mean",
                        ch,
                        f"residual correlated with {other}",
                        p,
                        None,
                        None,
                        (("other", other),),
                    ),
                )
            )
        adj = holm([p for p, _ in tests])
        findings = [
            replace(f, p_value=float(q)) for (p, f), q in zip(tests, adj, strict=True) if q < ALPHA
        ]
        summary = {
            "ljung_box_p": float(lb_p),
            "psd_peak_p": float(min((pk.p_value for pk in peaks), default=1.0)),
            "mean_p": float(min(p for p, f in tests if f.family == "mean")),
            "trend_p": float(min(p for p, f in tests if f.family == "trend")),
        }
        # raw residual spectrum peaks (hints for resonance / band frequencies)
        rp, _, _ = psd_peaks(fit.residual, self.fs, nper, alpha=ALPHA, fmin=0.2, smooth_bins=15)
        return Diagnosis(ch, findings, summary, {"psd_f": f_psd, "psd": psd, "raw_peaks": rp})

    def candidates(self, fit: ChannelFit, diag: Diagnosis) -> list[Term]:
        self._cur_bic = fit.bic  # the model the candidates are judged against (priors)
        have = {(t.effect, t.target) for t in fit.terms}
        eff = {t.effect for t in fit.terms}
        d = self.data
        ch = self.channel
        out: list[Term] = []
        peaks = [f for f in diag.findings if f.family == "spectral"]
        hints = [f.frequency_hz for f in peaks] + [
            p.f_hz
            for p in sorted(diag.arrays["raw_peaks"], key=lambda q: -q.ratio)
            if p.ratio >= PEAK_RATIO
        ]
        hints = list(dict.fromkeys(round(h, 2) for h in hints))[:3]
        U0 = d.speeds[len(d.speeds) // 2]
        for spec in effects_for("load_time_series", diag.families()):
            name = spec.name
            if name == "periodic_disturbance" and name not in eff:
                line = narrow_line(peaks)
                if line is not None:
                    # searched on the residual itself (no forcing to remove); the noise model
                    # is re-estimated from the candidate's residual, so not a noise term
                    pe = [(r.t, e) for r, e in zip(d.runs, fit.residual, strict=True)]
                    f0 = line_search(pe, *line)
                    out.append(periodic_term(ch, f0, len(d.runs), noise=False))
            elif name in NOISE_SHAPE and not eff & set(NOISE_SHAPE):
                grid = tuple(h for h in hints if 0.2 < h < 0.45 * self.fs) or (5.0, 15.0)
                if name == "sensor_resonance":
                    fn_bounds = (0.2, 0.45 * self.fs)
                    out.append(resonance_term(ch, grid, fn_bounds, (0.003, 0.5), (0.02, 0.06, 0.2)))
                else:
                    # a wake band: centred at a Strouhal number, the same at every speed
                    sts = tuple(d.st(g, U0) for g in grid)
                    st_max = d.st(0.45 * self.fs, max(d.speeds))
                    centre = Param("st", sts[0], d.st(0.2, U0), st_max, False, sts)
                    out.append(band_term(ch, centre, (0.03, 0.1, 0.3)))
            elif name == "offset" and len(d.runs) > 1 and ("offset", "") not in have:
                params = tuple(Param(f"o_{ri}", 0.0) for ri in range(1, len(d.runs)))
                out.append(Term(name, ch, "", params))
            elif name == "drift" and ("drift", "") not in have:
                out.append(drift_term(ch))
            elif name == "coupling":
                for f in diag.findings:
                    o = dict(f.extra).get("other")
                    if o and ("coupling", o) not in have:
                        out.append(coupling_term(ch, o))
        return out

    def plausible(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        t = fit.terms[ti]
        v = fit.term_values(ti)
        if t.effect == "periodic_disturbance":
            p = joint_wald_p(fit, ti)
            if not p < ALPHA:
                return False, f"joint Wald p = {p:.3g}"
        if t.effect == "coloured_disturbance":
            U = self.data.speeds[0]
            fn = v["st"] * U / np.sqrt(self.data.A)
            width = 2 * v["zeta"] * fn
            res = 1.0 / float(np.median([r.t[-1] for r in self.data.runs]))
            if width < 3 * res:
                return False, "band narrower than the records resolve: a line, not a band"
        if t.effect == "sensor_resonance" and not resonant(fit, ti):
            return False, "damping not distinctly resonant"
        if t.effect == "sensor_resonance" and damping_at_lower_bound(fit, ti):
            return False, (
                f"damping zeta = {v['zeta']:.3g} at the lower bound of its range: a line "
                "(periodic_disturbance), not a resonance"
            )
        if t.effect == "offset":
            p = joint_wald_p(fit, ti)
            if not p < ALPHA:
                return False, f"joint Wald p = {p:.3g}"
        # sizes: stated priors (:mod:`.priors`), no hard caps
        vals = {}
        if t.effect == "coupling":
            vals["load_coupling.kappa"] = v["kappa"]
        dbic = fit.bic - self._cur_bic if self._cur_bic is not None else -np.inf
        chk = priors.check(vals, dbic, DBIC_MAX)
        self.prior_checks[id(t)] = (t, chk)
        if not chk.passes:
            return False, chk.reason()
        return True, ""


class LoadSession:
    """Load-series identification (a :class:`~.protocols.Session`) under ``spectral``."""

    kind = "load_time_series"

    def __init__(self, bundle: Bundle, model: str):
        if model != "spectral":
            raise ValueError(f"load time series are identified with 'spectral', not {model!r}")
        self.bundle = bundle
        self.model = model
        self.data = LoadData(bundle)
        if not self.data.channels:
            raise BundleError(f"{bundle.path.name}: no load channel ({', '.join(LOAD_CHANNELS)})")
        self.problems = [LoadChannel(self.data, c) for c in self.data.channels]

    def run_loop(self, max_steps: int, log: Log = None) -> LoopResult:
        """The loop on the estimation part (candidates judged on the held-out blocks too),
        then every model refitted on all the data (as :meth:`.forced.ForcedSession.run_loop`)."""
        from .forced import refit_result

        res = close_loop(self.problems, max_steps=max_steps, log=log)
        if not self.data.val_runs:
            return res
        self.est_session = copy.copy(self)
        self.est_result = res
        self.data = LoadData(self.bundle, holdout=0.0)
        self.problems = [LoadChannel(self.data, c) for c in self.data.channels]
        return refit_result(res, self.problems)

    def nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        """One-step-ahead prediction error of the spectral model (innovation over signal rms)."""
        out = {}
        for p in self.problems:
            f = fits[p.channel]
            y = np.concatenate([w for w in p.observations()])
            out[p.channel] = float(np.sqrt(f.rss / f.n) / np.std(y))
        return out

    def nrmse_groups(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        return {
            f"{p.channel}/deterministic": nrmse(p.observations(), fits[p.channel].prediction)
            for p in self.problems
        }

    def report_term(self, fit: ChannelFit, ti: int) -> tuple[ParamValues, ParamIntervals]:
        t = fit.terms[ti]
        vals = fit.term_values(ti)
        if t.effect == "periodic_disturbance":
            times = [r.t for r in self.data.runs]
            return periodic_report(fit, ti, times), periodic_intervals(fit, ti, times)
        if t.effect == "offset":
            # the largest shift, with the interval of that run's shift (sign folded)
            names = list(vals)
            o = np.array([vals[n] for n in names])
            j = int(np.argmax(np.abs(o)))
            lo, hi = fit.ci95(ti, names[j])
            ci = [lo, hi] if o[j] >= 0 else [-hi, -lo]
            return {"max_abs_offset": float(abs(o[j]))}, {"max_abs_offset": ci}
        cis = {n: list(fit.ci95(ti, n)) for n in vals}
        if t.effect == "coloured_disturbance":
            d = self.data
            vals = dict(vals)
            vals["f_hz_at_" + f"{d.speeds[0]:g}mps"] = vals["st"] * d.speeds[0] / np.sqrt(d.A)
        return vals, cis

    def evidence(self, step: Step) -> str:
        bits = [f.description for f in step.diag_before.findings[:3]]
        t = step.term
        if t.effect in ("sensor_resonance", "coloured_disturbance"):
            if len(self.data.speeds) > 1:
                bits.append(
                    "fixed in Hz across speeds"
                    if t.effect == "sensor_resonance"
                    else "fixed in St across speeds"
                )
            else:
                bits.append(
                    "one speed only: a resonance and a wake band are told apart by shape, "
                    "not by scaling"
                )
        return "; ".join(bits)

    def notes(self, result: LoopResult) -> list[str]:
        return [
            "NRMSE for load series: innovation rms of the spectral model over the signal rms "
            "(one-step-ahead prediction error); 'deterministic' groups: mean/lines only"
        ]

    def figures(self, result: LoopResult) -> list[Figure]:
        from aerohandling.core.report import figure, grid_figure

        from .report import plot_residual_acf

        figs: list[Figure] = []
        d = self.data
        n_ch = len(self.problems)
        fig, axes = grid_figure(10.5, 3.8, 1, n_ch)
        for k, p in enumerate(self.problems):
            ax = axes[0][k]
            f, ps, _ = pooled_psd([y - y.mean() for y in p.observations()], d.fs, 1024)
            ax.semilogy(f, ps, color="0.5", lw=0.8, label="data")
            for name, fit_, c in (
                ("baseline", result.base[p.channel], "r--"),
                ("final", result.final[p.channel], "b-"),
            ):
                ax.semilogy(f, fit_.noise.psd(f), c, lw=1, label=name + " model")
            ax.set_title(p.channel)
            ax.set_xlabel("f [Hz]")
            ax.set_ylabel(f"PSD of {p.channel} [1/Hz]")
            ax.legend(fontsize=7)
        figs.append((
            "Spectra (fits)",
            figure(fig, "Power spectral density in 1/Hz of each load coefficient against "
                   "frequency in Hz: data, baseline and final spectral model",
                   "Model spectra of the first speed."),
        ))  # fmt: skip
        ms_per = 1000.0 / d.fs
        fig, axes = grid_figure(10.5, 3.8, 1, n_ch)
        for k, p in enumerate(self.problems):
            plot_residual_acf(axes[0][k], p.channel, result, ms_per, "ms")
        figs.append((
            "Residual autocorrelation",
            figure(fig, "Autocorrelation of the whitened residuals against lag in ms, baseline "
                   "and final model, with 99 % bounds"),
        ))  # fmt: skip
        fig, axes = grid_figure(10.5, 3.8, 1, n_ch)
        for k, p in enumerate(self.problems):
            ax = axes[0][k]
            for name, fit_, c in (
                ("baseline", result.base[p.channel], "r"),
                ("final", result.final[p.channel], "b"),
            ):
                f, ps, _ = pooled_psd(fit_.white, d.fs, 1024)
                ax.semilogy(f, ps, c, lw=0.8, label=name)
            ax.set_title(f"{p.channel}: whitened residual PSD", fontsize=10)
            ax.set_xlabel("f [Hz]")
            ax.set_ylabel("PSD of the whitened residual [1/Hz]")
            ax.legend(fontsize=7)
        figs.append((
            "Residual PSD",
            figure(fig, "Power spectral density in 1/Hz of the whitened residuals against "
                   "frequency in Hz, baseline and final model"),
        ))  # fmt: skip
        return figs

    def static_parameters(self) -> None:
        return None

    def free_fit_reference(self) -> None:
        return None

    validation_measure = (
        "one-step-ahead (innovation) error of the fitted spectral model on the held-out "
        "blocks over their standard deviation (a spectral model predicts one step, not a "
        "free run)"
    )

    def held_out_text(self) -> str:
        n = len(self.data.val_runs)
        return (
            f"the last {100 * HOLDOUT:g} % of each of {n} runs (at most down to 512 estimation "
            "samples)"
        )

    def validation_nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float | None]:
        return {p.channel: p.validation_error(fits[p.channel]) for p in self.problems}

    def extra_sections(self, result: LoopResult) -> dict:
        from .forced import prior_section, validation_section

        est = getattr(self, "est_session", self)
        res = getattr(self, "est_result", result)
        return {
            "validation": validation_section(est, res),
            "priors": prior_section(est.problems, res),
        }
