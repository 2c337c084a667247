"""Vehicle-test bundles (road or track logs) under a speed-varying linear single-track model.

Model (per unit mass; states sideslip beta and yaw rate r; speed v(t) from the log)::

    delta   = (delta_sw - delta_0) / i_s                    road-wheel angle
    alpha_f = delta - beta - a r / v,   alpha_r = -beta + b r / v
    beta'   = (c_f alpha_f + c_r alpha_r) / v - r
    r'      = (a c_f alpha_f - b c_r alpha_r) / k^2
    ay      = c_f alpha_f + c_r alpha_r

with c_f, c_r the axle cornering stiffnesses over the mass (N/rad/kg = m/s^2/rad), a + b the
wheelbase from the sidecar (``vehicle.wheelbase_m``), a/b and k^2 = Iz/m from the sidecar
when given, else the documented defaults below (estimates). The base model fits the steering
ratio i_s and c_f, c_r to the yaw rate; the lateral acceleration is then predicted with those
values (nothing free), so what ay lacks (sensor bias, frame misalignment) stays visible.

Effects (FORMAT.md §2): ``sensor_bias`` (r, ay, or the steering angle), ``time_delay`` (skew
of the CAN steering angle against the IMU, either sign), ``first_order_lag`` (sensor filter),
``tire_relaxation`` (slip-angle lag sigma / v), ``steering_compliance`` (road-wheel angle
reduced by the steering torque ``T_sw`` / stiffness, or without ``T_sw`` by the front force:
then it is indistinguishable from c_f and reported as not identifiable), ``coupling`` (ax
in ay: phone-frame yaw misalignment), ``drift``.

The logs are low-pass filtered (zero phase, 4th-order Butterworth at 0.4 x the target rate)
and decimated to ``FS_ID`` Hz before fitting: the handling dynamics live below ~3 Hz, the
phone IMU's vibration above it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numba
import numpy as np
from scipy import signal

import aerohandling.core.numba_setup  # noqa: F401  (cache dir before the kernels below)
from aerohandling.measurements.bundle import Bundle, BundleError

from .core import (
    ALPHA,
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
from .effects import coupling_term, drift_column, drift_term, effects_for
from .protocols import Figure, Log, ParamIntervals, ParamValues
from .stats import (
    NoiseModel,
    ccf_test,
    fit_noise,
    gram_pinv,
    holm,
    ljung_box,
    nrmse,
    psd_peaks,
    wald_p,
)

FS_ID = 20.0  # Hz, identification rate
FRONT_SHARE_DEFAULT = 0.42  # a / L [est]: mid-size SUV/crossover, ~58 % of the weight in front
K2_FACTOR_DEFAULT = 1.0  # k^2 = Iz / m = factor x a b [est]: the usual "dynamic index" of 1
P_VEH = 10  # AR order cap of the noise model at FS_ID (the anti-alias roll-off needs some)
VEHICLE_EFFECTS = (
    "sensor_bias",
    "time_delay",
    "first_order_lag",
    "tire_relaxation",
    "steering_compliance",
    "coupling",
    "drift",
)


@numba.njit(cache=True)
def _simulate(delta, v, dt, n_sub, cf, cr, a, b, k2, sigma, r_out, ay_out):  # pragma: no cover
    """RK4 of the single track with optional slip-angle lag (sigma > 0); inputs linear
    between samples. Starts from the steady state of the first sample."""
    n = delta.size
    v0 = max(v[0], 1.0)
    # steady state: beta' = 0, r' = 0 for alpha = kinematic
    # solve [[-(cf+cr)/v, (cr b - cf a)/v^2 - 1], [(cr b - cf a)/k2, -(cf a^2 + cr b^2)/(k2 v)]]
    a11 = -(cf + cr) / v0
    a12 = (cr * b - cf * a) / v0**2 - 1.0
    a21 = (cr * b - cf * a) / k2
    a22 = -(cf * a * a + cr * b * b) / (k2 * v0)
    b1 = cf / v0 * delta[0]
    b2 = cf * a / k2 * delta[0]
    det = a11 * a22 - a12 * a21
    beta = -(b1 * a22 - a12 * b2) / det
    r = -(a11 * b2 - a21 * b1) / det
    af = delta[0] - beta - a * r / v0
    ar = -beta + b * r / v0
    h = dt / n_sub
    x = np.array([beta, r, af, ar])
    k1 = np.empty(4)
    k2_ = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    xt = np.empty(4)
    for i in range(n):
        vv = max(v[i], 1.0)
        d = delta[i]
        if sigma > 0:
            fa, fr = cf * x[2], cr * x[3]
        else:
            fa = cf * (d - x[0] - a * x[1] / vv)
            fr = cr * (-x[0] + b * x[1] / vv)
        r_out[i] = x[1]
        ay_out[i] = fa + fr
        if i == n - 1:
            break
        for s in range(n_sub):
            for stage in range(4):
                if stage == 0:
                    tau = s / n_sub
                    for j in range(4):
                        xt[j] = x[j]
                elif stage == 1 or stage == 2:
                    tau = (s + 0.5) / n_sub
                    kk = k1 if stage == 1 else k2_
                    for j in range(4):
                        xt[j] = x[j] + 0.5 * h * kk[j]
                else:
                    tau = (s + 1.0) / n_sub
                    for j in range(4):
                        xt[j] = x[j] + h * k3[j]
                dd = delta[i] + tau * (delta[i + 1] - delta[i])
                vt = max(v[i] + tau * (v[i + 1] - v[i]), 1.0)
                afk = dd - xt[0] - a * xt[1] / vt
                ark = -xt[0] + b * xt[1] / vt
                if sigma > 0:
                    af_, ar_ = xt[2], xt[3]
                    d2 = vt / sigma * (afk - xt[2])
                    d3 = vt / sigma * (ark - xt[3])
                else:
                    af_, ar_ = afk, ark
                    d2 = 0.0
                    d3 = 0.0
                fy = cf * af_ + cr * ar_
                out = k1 if stage == 0 else (k2_ if stage == 1 else (k3 if stage == 2 else k4))
                out[0] = fy / vt - xt[1]
                out[1] = (a * cf * af_ - b * cr * ar_) / k2
                out[2] = d2
                out[3] = d3
            for j in range(4):
                x[j] += h / 6.0 * (k1[j] + 2 * k2_[j] + 2 * k3[j] + k4[j])


def simulate(delta, v, fs, cf, cr, a, b, k2, sigma=0.0, n_sub=4):
    """(r, ay) of the single track for road-wheel angle ``delta`` (rad) and speed ``v``.

    The RK4 sub-step is shortened as needed to stay well inside the stability limit of the
    fastest mode (the slip-angle lag v / sigma, the axle modes (c_f + c_r) / v)."""
    delta = np.ascontiguousarray(delta, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    vmax, vmin = float(np.max(v)), max(float(np.min(v)), 1.0)
    rate = (cf + cr) / vmin + (vmax / sigma if sigma > 0 else 0.0)
    n_sub = max(int(n_sub), int(np.ceil(rate / fs)))  # h * rate <= 1
    r = np.empty(delta.size)
    ay = np.empty(delta.size)
    _simulate(delta, v, 1.0 / fs, n_sub, cf, cr, a, b, k2, sigma, r, ay)
    return r, ay


@dataclass
class VRun:
    id: str
    t: np.ndarray  # identification-rate time
    fine_t: np.ndarray  # original time
    fine_dsw: np.ndarray  # filtered steering angle at the original rate (for shifts)
    sig: dict[str, np.ndarray]  # filtered, decimated signals


class VehicleData:
    """A validated vehicle-test bundle, filtered and decimated for identification."""

    def __init__(self, bundle: Bundle):
        self.bundle = bundle
        side = bundle.sidecar_path.name
        veh = bundle.vehicle or {}
        L = veh.get("wheelbase_m")
        if not (isinstance(L, (int, float)) and not isinstance(L, bool) and L > 0):
            raise BundleError(
                f"{side}: field 'vehicle.wheelbase_m' must be a number > 0 (m) for the "
                f"single-track model; {'it is missing' if L is None else f'got {L!r}'}"
            )
        self.L = float(L)
        share = veh.get("a_m")
        self.a = float(share) if isinstance(share, (int, float)) else FRONT_SHARE_DEFAULT * self.L
        if not 0 < self.a < self.L:
            raise BundleError(f"{side}: vehicle.a_m must lie between 0 and the wheelbase")
        self.b = self.L - self.a
        k2 = veh.get("yaw_radius_of_gyration_m")
        self.k2 = (
            float(k2) ** 2 if isinstance(k2, (int, float)) else K2_FACTOR_DEFAULT * self.a * self.b
        )
        self.ratio_hint = veh.get("steering_ratio")
        self.defaults_used = [
            n
            for n, key in (("a/L = 0.42", "a_m"), ("k^2 = a b", "yaw_radius_of_gyration_m"))
            if key not in veh
        ]
        fs = bundle.sample_rate_hz
        self.fs0 = fs
        q = max(1, int(round(fs / FS_ID)))
        self.fs = fs / q
        self.q = q
        self.runs: list[VRun] = []
        for rid, r in bundle.runs.items():
            n = r.t.size
            if n < 10 * q * 5:
                raise BundleError(f"{bundle.path.name}: run '{rid}' too short ({n} samples)")
            v = r.signals["v"]
            if np.median(v) < 3.0:
                raise BundleError(
                    f"{bundle.path.name}: run '{rid}': column 'v' median {np.median(v):.2g} m/s; "
                    "the single-track model needs driving speed (> 3 m/s)"
                )
            if q > 1:
                bb, aa = signal.butter(4, 0.4 * self.fs / (fs / 2))
                filt = {k: signal.filtfilt(bb, aa, x) for k, x in r.signals.items()}
            else:
                filt = dict(r.signals)
            sig = {k: x[::q].copy() for k, x in filt.items()}
            self.runs.append(VRun(rid, r.t[::q].copy(), r.t.copy(), filt["delta_sw"], sig))
        self.has_ax = all("ax" in r.sig for r in self.runs)
        self.has_tsw = all("T_sw" in r.sig for r in self.runs)
        self.speed_range = (
            float(min(r.sig["v"].min() for r in self.runs)),
            float(max(r.sig["v"].max() for r in self.runs)),
        )

    def shifted_dsw(self, run: VRun, tau: float) -> np.ndarray:
        """Steering angle at t - tau (input delayed by tau > 0), at the identification rate."""
        if tau == 0:
            return run.sig["delta_sw"]
        return np.interp(run.t - tau, run.fine_t, run.fine_dsw)


# ----------------------------------------------------------------------------- channels

CF_RANGE = (15.0, 250.0)  # m/s^2/rad: axle cornering stiffness over mass, cars and SUVs [est]
BASE_PARAMS = (
    Param("gain", 1 / 15.0),  # 1 / steering ratio (linear)
    Param("cf", 60.0, *CF_RANGE, False, (30.0, 60.0, 120.0), "m/s^2/rad"),
    Param("cr", 90.0, *CF_RANGE, False, (45.0, 90.0, 180.0), "m/s^2/rad"),
)


class VehicleChannel(ChannelProblem):
    """Yaw rate (base: steering ratio, c_f, c_r fitted) or lateral acceleration (predicted
    with the yaw-rate fit; ``fixed`` holds those values and their covariance)."""

    noise_refinements = 1

    def __init__(
        self,
        data: VehicleData,
        channel: str,
        fixed_fit: ChannelFit | None = None,
        steering_ratio: float | None = None,
    ):
        self.data = data
        #: known steering ratio (sidecar vehicle.steering_ratio, or a profile): not fitted
        self.ratio = steering_ratio
        self.channel = channel
        self.fs = data.fs
        self._y = [r.sig[channel] for r in data.runs]
        self.yaw_fit = fixed_fit
        self._sim_cache: dict = {}
        if channel == "ay":
            if fixed_fit is None:
                raise ValueError("the ay channel needs the yaw-rate fit")
            names = [
                (i, n)
                for i, n in fixed_fit.names
                if fixed_fit.terms[i].effect == "base" or carried(fixed_fit.terms[i])
            ]
            idx = [fixed_fit.names.index(nm) for nm in names]
            self._fx_names = names
            self._fx = fixed_fit.theta[idx].copy()
            self._fcov = fixed_fit.cov[np.ix_(idx, idx)].copy()
        else:
            self._fx_names = []
            self._fx = np.zeros(0)
            self._fcov = np.zeros((0, 0))

    def observations(self):
        return self._y

    def fixed(self):
        return self._fx, self._fcov

    def base_terms(self) -> tuple[Term, ...]:
        if self.channel == "r":
            params = BASE_PARAMS if self.ratio is None else BASE_PARAMS[1:]
            return (Term("base", "r", "single_track", params, primary=None),)
        return (Term("base", "ay", "single_track", (), primary=None),)

    # -- prediction ----------------------------------------------------------------------
    def _vehicle_values(self, terms, nl, fixed) -> tuple[dict, list[tuple[Term, dict]]]:
        """(base values, vehicle-level effects with values) for this channel's prediction."""
        if self.channel == "r":
            base = {"cf": nl[(0, "cf")], "cr": nl[(0, "cr")]}
            eff = [
                (t, {p.name: nl.get((i, p.name)) for p in t.params})
                for i, t in enumerate(terms)
                if t.effect in VEHICLE_LEVEL
            ]
            return base, eff
        fx = self._fx if fixed is None else fixed
        vals = {nm: float(v) for nm, v in zip(self._fx_names, fx, strict=True)}
        base = {"cf": vals[(0, "cf")], "cr": vals[(0, "cr")], "gain": vals[(0, "gain")]}
        eff = []
        for i, t in enumerate(self.yaw_fit.terms):
            if carried(t):
                eff.append((t, {p.name: vals[(i, p.name)] for p in t.params}))
        for i, t in enumerate(terms):
            if t.effect in VEHICLE_LEVEL:
                eff.append((t, {p.name: nl.get((i, p.name)) for p in t.params}))
        return base, eff

    def _sims(self, run: VRun, base: dict, eff: list) -> dict[str, np.ndarray]:
        """Unit responses (r and ay) to the steering angle and to a constant road-wheel
        angle, with the vehicle-level effects (skew, relaxation, compliance) applied."""
        d = self.data
        tau, sigma = 0.0, 0.0
        for t, v in eff:
            if t.effect == "time_delay":
                tau = v["tau_s"]
            elif t.effect == "tire_relaxation":
                sigma = v["sigma_m"]
        key = (
            run.id,
            round(base["cf"], 10),
            round(base["cr"], 10),
            round(tau, 10),
            round(sigma, 10),
        )
        if key in self._sim_cache:
            return self._sim_cache[key]
        dsw = d.shifted_dsw(run, tau)
        v = run.sig["v"]
        r1, ay1 = simulate(dsw, v, d.fs, base["cf"], base["cr"], d.a, d.b, d.k2, sigma)
        r0, ay0 = simulate(
            np.ones_like(dsw), v, d.fs, base["cf"], base["cr"], d.a, d.b, d.k2, sigma
        )
        out = {"r_dsw": r1, "ay_dsw": ay1, "r_one": r0, "ay_one": ay0}
        if d.has_tsw:
            tsw = np.interp(run.t - tau, run.t, run.sig["T_sw"]) if tau else run.sig["T_sw"]
            rt, ayt = simulate(tsw, v, d.fs, base["cf"], base["cr"], d.a, d.b, d.k2, sigma)
            out["r_tsw"], out["ay_tsw"] = rt, ayt
        if len(self._sim_cache) > 2000:
            self._sim_cache.clear()
        self._sim_cache[key] = out
        return out

    def design(self, terms, nl, fixed):
        d = self.data
        ch = self.channel
        base, eff = self._vehicle_values(terms, nl, fixed)
        cols = [(i, p.name) for i, t in enumerate(terms) for p in t.params if p.linear]
        lag_tau = None
        for i, t in enumerate(terms):
            if t.effect == "first_order_lag":
                lag_tau = nl[(i, "tau_s")]
        y0s, Xs = [], []
        for run in d.runs:
            sims = self._sims(run, base, eff)
            n = run.t.size
            X = np.zeros((n, len(cols)))
            if ch == "r":
                y0 = np.zeros(n) if self.ratio is None else sims["r_dsw"] / self.ratio
            else:
                g = base["gain"]
                y0 = g * sims["ay_dsw"]
                for t, v in eff:
                    if t.effect == "sensor_bias" and t.target == "delta_sw":
                        y0 = y0 + v["bias"] * sims["ay_one"]
                    if t.effect == "steering_compliance" and d.has_tsw:
                        y0 = y0 + v["k_c"] * sims["ay_tsw"]
            for j, (i, pname) in enumerate(cols):
                X[:, j] = self._column(run, terms[i], pname, sims, y0)
            if lag_tau:
                y0 = _lag(y0, lag_tau, d.fs)
                X = _lag(X, lag_tau, d.fs)
            y0s.append(y0)
            Xs.append(X)
        return y0s, Xs

    def _column(self, run: VRun, t: Term, pname: str, sims, y0=None) -> np.ndarray:
        ch = self.channel
        if t.effect == "coupling" and t.target == "roll":
            return y0  # body roll tilts the sensor: g phi, phi proportional to ay
        if t.effect == "base":
            return sims[f"{ch}_dsw"]
        if t.effect == "sensor_bias":
            if t.target == "delta_sw":
                return sims[f"{ch}_one"]  # x (gain * -delta_0): reported as delta_0
            return np.ones(run.t.size)
        if t.effect == "steering_compliance":
            return sims[f"{ch}_tsw"]
        if t.effect == "coupling":
            return run.sig[t.target]
        if t.effect == "drift":
            return drift_column(run.t)
        raise KeyError(f"no column for {t.effect}.{pname}")

    def noise(self, terms, nl, residual, base):
        if residual is None:
            return base if base is not None else NoiseModel(np.ones(1), np.zeros(0), 1.0, self.fs)
        return fit_noise(residual, self.fs, p_max=P_VEH)

    # -- diagnosis ------------------------------------------------------------------------
    def diagnose(self, fit: ChannelFit) -> Diagnosis:
        d = self.data
        nz = fit.noise
        ch = self.channel
        s2 = fit.rss / max(fit.n, 1)
        tests: list[tuple[float, Finding]] = []
        for run, e in zip(d.runs, fit.residual, strict=True):
            B = np.column_stack([np.ones(run.t.size), run.t - run.t.mean()])
            Bw = nz.whiten(B)
            ew = nz.whiten(e)
            Gi = gram_pinv(Bw)
            c = Gi @ (Bw.T @ ew)
            cov = s2 * Gi
            if fit.fixed_cov is not None and fit.fixed_cov.size:
                S = fit.split_white(fit.fixed_sens)[d.runs.index(run)]
                A = Gi @ (Bw.T @ S)
                cov = cov + A @ fit.fixed_cov @ A.T
            p = wald_p(c[:1], cov[:1, :1])
            tests.append(
                (
                    p,
                    Finding(
                        "mean", ch, f"residual mean {c[0]:.3g} in run '{run.id}'", p, 0.0, run.id
                    ),
                )
            )
            p = wald_p(c[1:2], cov[1:2, 1:2])
            tests.append(
                (p, Finding("trend", ch, f"residual trend in run '{run.id}'", p, 0.0, run.id))
            )
        lb_q, lb_p = ljung_box(fit.white, lags=25, dof=nz.order)
        tests.append(
            (lb_p, Finding("whiteness", ch, "whitened residual not white (Ljung-Box)", lb_p))
        )
        u = [r.sig["delta_sw"][nz.lag :] for r in d.runs]
        ccf, bound, ccf_p = ccf_test(fit.white, u, maxlag=20)
        tests.append(
            (ccf_p, Finding("forcing", ch, "residual-steering cross-correlation (Ljung)", ccf_p))
        )
        # residual against the other measured channels (frame misalignment, crosstalk)
        for other in ("ax",):
            if other == ch or not all(other in r.sig for r in d.runs):
                continue
            uo = [nz.whiten(r.sig[other] - r.sig[other].mean()) for r in d.runs]
            _, _, po = ccf_test(fit.white, uo, maxlag=0)
            tests.append((po, Finding("forcing", ch, f"residual correlated with {other}", po)))
        # residual against the steering rate scaled by speed: the signature of a skew/lag
        ur = [
            np.gradient(r.sig["delta_sw"], 1 / d.fs)[nz.lag :] * r.sig["v"][nz.lag :]
            for r in d.runs
        ]
        ccf2, _, ccf2_p = ccf_test(fit.white, ur, maxlag=5)
        tests.append(
            (ccf2_p, Finding("forcing", ch, "residual-steering-rate cross-correlation", ccf2_p))
        )
        nper = int(min(256, min(w.size for w in fit.white)))
        peaks, f_psd, psd = psd_peaks(
            fit.white, self.fs, nper, alpha=ALPHA, fmin=0.2, smooth_bins=15
        )
        for pk in peaks:
            if pk.ratio >= 1.5:
                tests.append(
                    (
                        pk.p_value,
                        Finding(
                            "spectral",
                            ch,
                            f"residual PSD peak at {pk.f_hz:.2f} Hz",
                            pk.p_value,
                            pk.f_hz,
                        ),
                    )
                )
        adj = holm([p for p, _ in tests])
        findings = [
            replace(f, p_value=float(q)) for (p, f), q in zip(tests, adj, strict=True) if q < ALPHA
        ]
        summary = {
            "ljung_box_p": float(lb_p),
            "ccf_p": float(ccf_p),
            "ccf_rate_p": float(ccf2_p),
            "mean_p": float(min(p for p, f in tests if f.family == "mean")),
            "trend_p": float(min(p for p, f in tests if f.family == "trend")),
        }
        return Diagnosis(
            ch, findings, summary, {"ccf": ccf, "ccf_bound": bound, "psd_f": f_psd, "psd": psd}
        )

    def candidates(self, fit: ChannelFit, diag: Diagnosis) -> list[Term]:
        have = {(t.effect, t.target) for t in fit.terms}
        if self.yaw_fit is not None:
            have |= {(t.effect, t.target) for t in self.yaw_fit.terms if carried(t)}
        out = []
        for spec in effects_for("vehicle_test", diag.families()):
            for term in self.make_terms(spec.name):
                if (term.effect, term.target) not in have:
                    out.append(term)
        return out

    def make_terms(self, effect: str) -> list[Term]:
        d = self.data
        ch = self.channel
        if effect == "sensor_bias":
            out = [Term(effect, ch, ch, (Param("bias", 0.0),), primary="bias")]
            if ch == "r":
                out.append(Term(effect, ch, "delta_sw", (Param("bias", 0.0),), primary="bias"))
            return out
        if effect == "time_delay" and ch == "r":
            grid = (-0.1, -0.04, 0.0, 0.04, 0.1, 0.2)
            return [
                Term(
                    effect,
                    ch,
                    "delta_sw",
                    (Param("tau_s", 0.0, -0.3, 0.5, False, grid, "s"),),
                    primary="tau_s",
                )
            ]
        if effect == "first_order_lag":
            return [
                Term(
                    effect,
                    ch,
                    ch,
                    (Param("tau_s", 0.05, 0.0, 0.5, False, (0.02, 0.06, 0.15), "s"),),
                    primary="tau_s",
                )
            ]
        if effect == "tire_relaxation" and ch == "r":
            return [
                Term(
                    effect,
                    ch,
                    "",
                    (Param("sigma_m", 0.5, 0.05, 5.0, False, (0.3, 0.8, 2.0), "m"),),
                    primary="sigma_m",
                )
            ]
        if effect == "steering_compliance" and ch == "r" and d.has_tsw:
            return [Term(effect, ch, "T_sw", (Param("k_c", 0.0),), primary="k_c")]
        if effect == "coupling" and ch == "ay":
            out = [coupling_term(ch, "roll")]
            if d.has_ax:
                out.append(coupling_term(ch, "ax"))
            return out
        if effect == "drift":
            return [drift_term(ch)]
        return []

    def plausible(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        t = fit.terms[ti]
        v = fit.term_values(ti)
        if self.channel == "r" and (0, "cf") in fit.names:
            # the augmented model must stay a plausible car: stiffnesses inside their range
            # (not on a bound) and not oversteering
            cf, cr = fit.value(0, "cf"), fit.value(0, "cr")
            d = self.data
            kus = (d.b / cf - d.a / cr) / d.L
            lo, hi = CF_RANGE
            if not (lo * 1.01 < cf < hi * 0.99 and lo * 1.01 < cr < hi * 0.99):
                return False, f"cornering stiffnesses driven to a bound (cf {cf:.0f}, cr {cr:.0f})"
            if kus < 0:
                return (
                    False,
                    f"the augmented model oversteers (K_us {np.degrees(kus) * 9.81:.2f} deg/g)",
                )
        if t.effect == "time_delay" and abs(v["tau_s"]) > 0.3:
            return False, "skew beyond 0.3 s"
        if t.effect == "first_order_lag" and not 0 < v["tau_s"] < 0.5:
            return False, "lag outside (0, 0.5 s)"
        if t.effect == "tire_relaxation" and not 0.05 < v["sigma_m"] < 3.0:
            return False, f"relaxation length {v['sigma_m']:.2g} m outside 0.05-3 m"
        if t.effect == "coupling" and t.target == "ax" and abs(v["kappa"]) > 0.35:
            return False, "misalignment beyond 20 deg"
        if t.effect == "coupling" and t.target == "roll" and not 0 < v["kappa"] < 0.25:
            return False, "roll tilt of the sensor must add 0-25 % to ay (roll gradient 0-14 deg/g)"
        if t.effect == "steering_compliance" and not v["k_c"] < 0:
            return False, "compliance must reduce the road-wheel angle (k_c > 0)"
        if t.effect == "sensor_bias" and t.target == "r" and abs(v["bias"]) > 0.1:
            return False, "yaw-rate bias beyond 0.1 rad/s"
        if t.effect == "sensor_bias" and t.target == "ay" and abs(v["bias"]) > 2.0:
            return False, "lateral-acceleration bias beyond 2 m/s^2"
        if t.effect == "sensor_bias" and t.target == "delta_sw":
            g = fit.value(0, "gain")
            d0 = -v["bias"] / g
            if abs(d0) > np.radians(10):
                return False, "steering offset beyond 10 deg"
        return True, ""


VEHICLE_LEVEL = ("time_delay", "tire_relaxation", "steering_compliance")


def carried(t: Term) -> bool:
    """Effects found on the yaw rate that belong to the vehicle (or its steering input) and
    so also shape the lateral-acceleration prediction."""
    return t.effect in VEHICLE_LEVEL or (t.effect == "sensor_bias" and t.target == "delta_sw")


def _lag(x: np.ndarray, tau: float, fs: float) -> np.ndarray:
    """First-order lag 1/(1 + tau s), exact for a piecewise-constant input."""
    a = np.exp(-1.0 / (fs * max(tau, 1e-9)))
    return (
        signal.lfilter([1 - a], [1, -a], x, axis=0, zi=None)
        if x.ndim == 1
        else signal.lfilter([1 - a], [1, -a], x, axis=0)
    )


# ----------------------------------------------------------------------------- session


class VehicleSession:
    """Vehicle-test identification (a :class:`~.protocols.Session`): the yaw rate, then ay."""

    kind = "vehicle_test"

    def __init__(self, bundle: Bundle, model: str):
        if model != "single_track":
            raise ValueError(f"vehicle tests are identified with 'single_track', not {model!r}")
        self.bundle = bundle
        self.model = model
        self.data = VehicleData(bundle)
        self.yaw = VehicleChannel(self.data, "r")
        self.problems = [self.yaw]
        self.channels = ["r", "ay"]

    def run_loop(self, max_steps: int, log: Log = None) -> LoopResult:
        """The loop on the yaw rate first (it carries the dynamics), then on ay predicted with
        the yaw-rate model (its vehicle-level effects included)."""
        res_r = close_loop([self.yaw], max_steps=max_steps, log=log)
        self.ay = VehicleChannel(self.data, "ay", res_r.final["r"])
        self.problems = [self.yaw, self.ay]
        res_a = close_loop([self.ay], max_steps=max_steps, log=log)
        return LoopResult(
            base={**res_r.base, **res_a.base},
            base_diag={**res_r.base_diag, **res_a.base_diag},
            final={**res_r.final, **res_a.final},
            final_diag={**res_r.final_diag, **res_a.final_diag},
            steps=res_r.steps + res_a.steps,
            attempts=res_r.attempts + res_a.attempts,
        )

    def nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        out = {}
        for p in self.problems:
            if p.channel in fits:
                out[p.channel] = nrmse(p.observations(), fits[p.channel].prediction)
        return out

    def nrmse_groups(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        return {}

    def report_term(self, fit: ChannelFit, ti: int) -> tuple[ParamValues, ParamIntervals]:
        t = fit.terms[ti]
        vals = fit.term_values(ti)
        cis = {n: list(fit.ci95(ti, n)) for n in vals}
        if t.effect == "base" and t.channel == "r":
            g = vals["gain"]
            i = fit.names.index((ti, "gain"))
            sg = np.sqrt(fit.cov[i, i])
            d = self.data
            cf, cr = vals["cf"], vals["cr"]
            kus = (d.b / cf - d.a / cr) / d.L
            out = {
                "steering_ratio": 1 / g,
                "cf_per_mass": cf,
                "cr_per_mass": cr,
                "understeer_gradient_rad_per_mps2": kus,
            }
            ci = {
                "steering_ratio": [1 / (g + 1.96 * sg), 1 / max(g - 1.96 * sg, 1e-9)],
                "cf_per_mass": cis["cf"],
                "cr_per_mass": cis["cr"],
            }
            return out, ci
        if t.effect == "sensor_bias" and t.target == "delta_sw":
            g = fit.value(0, "gain")
            d0 = -vals["bias"] / g
            lo, hi = cis["bias"]
            return {"bias_rad": d0}, {"bias_rad": sorted([-lo / g, -hi / g])}
        if t.effect == "steering_compliance":
            lo, hi = cis["k_c"]
            return {"k_c": -vals["k_c"]}, {"k_c": [-hi, -lo]}
        return vals, cis

    def static_parameters(self) -> dict:
        """Geometry the model is built on (m, m^2), the identification rate (Hz), the speed
        range (m/s) and which defaults were used."""
        d = self.data
        return {
            "wheelbase_m": d.L,
            "a_m": d.a,
            "b_m": d.b,
            "k2_m2": d.k2,
            "identification_rate_hz": d.fs,
            "speed_range_mps": list(d.speed_range),
            "defaults_used": d.defaults_used,
        }

    def free_fit_reference(self) -> None:
        return None

    def evidence(self, step: Step) -> str:
        dg = step.diag_before
        bits = [f.description for f in dg.findings[:4]]
        return "; ".join(bits)

    def notes(self, result: LoopResult) -> list[str]:
        d = self.data
        notes = [
            f"signals low-pass filtered (zero phase) and decimated to {d.fs:g} Hz; NRMSE on those",
            "ay is predicted from the yaw-rate fit (steering ratio, cornering stiffnesses and "
            "the vehicle-level effects found on r), nothing refitted on ay but its own effects",
        ]
        if d.defaults_used:
            notes.append("estimated defaults used: " + ", ".join(d.defaults_used))
        f = result.final.get("r")
        if f is not None:
            bad = [n for (i, n), ok in f.identifiable.items() if not ok]
            for j, (i, n) in enumerate(f.names):
                if i == 0 and n in ("cf", "cr"):
                    v, s = f.theta[j], np.sqrt(f.cov[j, j])
                    if not np.isfinite(s) or s > 0.5 * abs(v):
                        notes.append(
                            f"{n} = {v:.3g} +- {1.96 * s:.2g} (95 %): weakly identified by this "
                            "low-excitation record"
                        )
            if bad:
                notes.append("not identifiable in the final yaw model: " + ", ".join(bad))
        return notes

    def figures(self, result: LoopResult) -> list[Figure]:
        return _figures(self, result)

    def extra_sections(self, result: LoopResult) -> dict:
        """``profiles``: profile likelihoods of the steering ratio and the CAN-IMU skew."""
        return _profiles(self, result)


UNITS = {"r": "rad/s", "ay": "m/s^2"}  # docs/data_formats.md §1, vehicle_test


def _figures(session: VehicleSession, result: LoopResult) -> list[Figure]:
    from aerohandling.core.report import figure, new_figure

    from .report import plot_residual_acf, plot_residual_ccf
    from .stats import pooled_psd

    d = session.data
    figs: list[Figure] = []
    n_ch = len(session.problems)
    chans = ", ".join(f"{p.channel} in {UNITS.get(p.channel, '-')}" for p in session.problems)
    fig = new_figure(10, 3.0 * n_ch + 0.6)
    axes = fig.subplots(n_ch, 1, squeeze=False)
    for k, p in enumerate(session.problems):
        ax = axes[k][0]
        for i, (run, y, yb, yf) in enumerate(zip(
            d.runs,
            p.observations(),
            result.base[p.channel].prediction,
            result.final[p.channel].prediction,
            strict=True,
        )):  # fmt: skip
            first = i == 0  # one legend entry per line style, not per run
            ax.plot(run.t, y, color="0.5", lw=0.8, label="measured (filtered)" if first else None)
            ax.plot(run.t, yb, "r--", lw=0.9, label="single_track" if first else None)
            ax.plot(run.t, yf, "b-", lw=0.9, label="final" if first else None)
        ax.set_ylabel(f"{p.channel} [{UNITS.get(p.channel, '-')}]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7, loc="upper right")
    figs.append(("Fits", figure(fig, f"Measured and modelled {chans} against time in s")))

    fig = new_figure(10, 6.4)
    axes = fig.subplots(2, n_ch, squeeze=False)
    for k, p in enumerate(session.problems):
        plot_residual_acf(axes[0][k], p.channel, result, 1.0 / d.fs, "s")
        plot_residual_ccf(axes[1][k], p.channel, result, 1.0 / d.fs, "s", "steering")
    figs.append((
        "Residual autocorrelation and residual-input cross-correlation",
        figure(fig, "Autocorrelation of the whitened residuals and their cross-correlation "
               "with the steering input against lag in s, baseline and final, 99 % bounds"),
    ))  # fmt: skip

    fig = new_figure(10, 3.8)
    axes = fig.subplots(1, n_ch, squeeze=False)
    for k, p in enumerate(session.problems):
        ax = axes[0][k]
        for name, f_, c in (
            ("baseline", result.base[p.channel], "r"),
            ("final", result.final[p.channel], "b"),
        ):
            fq, ps, _ = pooled_psd(f_.residual, d.fs, 128)
            ax.semilogy(fq, ps, c, lw=0.8, label=name + " residual")
        ax.semilogy(fq, result.final[p.channel].noise.psd(fq), "k--", lw=1, label="noise model")
        ax.set_title(f"{p.channel}: residual PSD", fontsize=10)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"PSD of the {p.channel} residual [({UNITS.get(p.channel, '-')})\u00b2/Hz]")
        ax.legend(fontsize=7)
    figs.append((
        "Residual PSD",
        figure(fig, "Power spectral density of the residuals of the baseline and final model "
               "and of the noise model against frequency in Hz"),
    ))  # fmt: skip

    # per-frequency gain and phase: steering -> yaw rate, data (H1 estimate) and models
    fig = new_figure(8, 6.4)
    axes = fig.subplots(2, 1, squeeze=False)
    run = d.runs[0]
    u = run.sig["delta_sw"] - run.sig["delta_sw"].mean()
    nper = min(256, u.size // 2)
    for name, y, style in (
        ("data", session.yaw.observations()[0], "ko"),
        ("single_track", result.base["r"].prediction[0], "r-"),
        ("final", result.final["r"].prediction[0], "b-"),
    ):
        f, puy = signal.csd(u, y - y.mean(), d.fs, nperseg=nper)
        _, puu = signal.welch(u, d.fs, nperseg=nper)
        h = puy / puu
        sel = (f > 0.05) & (f < 3.0)
        axes[0][0].semilogy(f[sel], np.abs(h[sel]), style, ms=3, label=name)
        axes[1][0].plot(f[sel], np.degrees(np.angle(h[sel])), style, ms=3)
    _, coh = signal.coherence(u, session.yaw.observations()[0], d.fs, nperseg=nper)
    axes[0][0].set_ylabel("gain |r / delta_sw| [1/s]")
    axes[1][0].set_ylabel("phase [deg]")
    axes[0][0].set_xlabel("f [Hz]")
    axes[1][0].set_xlabel("f [Hz]")
    axes[0][0].legend(fontsize=7)
    figs.append((
        "Per-frequency gain and phase (steering to yaw rate, H1 estimate)",
        figure(fig, "Gain in 1/s and phase in deg of the yaw rate over the steering-wheel "
               "angle against frequency in Hz: data (H1 estimate) and models",
               f"coherence median {np.median(coh[(f > 0.05) & (f < 1.0)]):.2f} below 1 Hz: "
               "low excitation"),
    ))  # fmt: skip

    # 'Lissajous': yaw rate against the kinematic yaw rate v delta_sw / (i_s L)
    fig = new_figure(5.5, 5.2)
    ax = fig.add_subplot(111)
    g = result.final["r"].value(0, "gain")
    kin = g * run.sig["v"] * run.sig["delta_sw"] / d.L
    ax.plot(kin, session.yaw.observations()[0], ".", ms=2, color="0.5", label="data")
    ax.plot(kin, result.final["r"].prediction[0], ".", ms=2, color="b", label="final")
    ax.set_xlabel("kinematic yaw rate v delta_sw / (i_s L) [rad/s]")
    ax.set_ylabel("yaw rate r [rad/s]")
    ax.legend(fontsize=7)
    figs.append((
        "Yaw rate against the kinematic yaw rate",
        figure(fig, "Measured and modelled yaw rate in rad/s against the kinematic yaw rate "
               "v delta_sw / (i_s L) in rad/s"),
    ))  # fmt: skip
    return figs


def _profiles(session: VehicleSession, result: LoopResult) -> dict:
    """Profile likelihoods on the final yaw-rate structure: the steering ratio held at
    values from 10 to 35 and the CAN-IMU skew from -0.2 to 0.3 s (every other parameter
    refitted). Delta = -2 log-likelihood relative to the best grid point; an approximate
    95 % interval is where Delta < 3.84 (on the grid)."""
    from .core import fit_channel

    d = session.data
    fin = result.final["r"]
    out: dict = {}
    base_noise = fin.noise
    rest = tuple(t for t in fin.terms[1:] if t.effect != "time_delay")

    def m2ll(f):
        n_all = sum(y.size for y in f.prediction)
        return n_all * np.log(f.rss / f.n)

    ref = m2ll(fin)
    rows = []
    for ratio in (12.0, 15.0, 18.0, 21.0, 24.0, 27.0, 30.0, 35.0):
        q = VehicleChannel(d, "r", steering_ratio=ratio)
        f = fit_channel(
            q,
            q.base_terms() + tuple(t for t in fin.terms[1:]),
            noise=base_noise,
            propagate_fixed=False,
        )
        rows.append((ratio, m2ll(f) - ref))
    out["steering_ratio"] = _interval(rows)
    rows = []
    for tau in (-0.1, -0.05, -0.025, 0.0, 0.025, 0.05, 0.075, 0.1, 0.15):
        term = Term(
            "time_delay",
            "r",
            "delta_sw",
            (Param("tau_s", tau, tau - 1e-9, tau + 1e-9, False, (tau,), "s"),),
        )
        f = fit_channel(
            session.yaw, (fin.terms[0],) + rest + (term,), noise=base_noise, propagate_fixed=False
        )
        rows.append((tau, m2ll(f) - ref))
    out["can_imu_skew_s"] = _interval(rows)
    return {"profiles": out}


def _interval(rows):
    vals = np.array([r[0] for r in rows])
    dl = np.array([r[1] for r in rows])
    dl = dl - dl.min()
    inside = vals[dl < 3.84]
    return {
        "values": [float(v) for v in vals],
        "delta_m2loglik": [float(x) for x in dl],
        "best": float(vals[int(np.argmin(dl))]),
        "approx_95": [float(inside.min()), float(inside.max())] if inside.size else None,
        "at_grid_edge": bool(inside.size and (inside.min() == vals[0] or inside.max() == vals[-1])),
    }
