"""Vehicle-test bundles (road or track logs) under the project's single-track model.

One joint problem (:class:`VehicleProblem`, channel ``"r+ay"``, or ``"r+ay+beta"`` when the
sideslip is logged): its segments are (run, output) pairs. The vehicle-level parameters
(steering ratio, axle cornering stiffnesses c_f, c_r per unit mass, and the vehicle-level
effects: input skew, tyre relaxation, saturation, bank, play, speed slopes, compliance) shape
every output through one simulation; sensor effects (bias, drift, lag, misalignment,
coupling) act on their own output only. Competing explanations of one residual (a delay, a
relaxation or a sensor lag; a steering offset, a gyro bias or an ay bias) are thus compared as
whole models in one round of the loop, and near-ties are reported with both alternatives.

Rate (issue #13 item 3). A log is identified at its own rate when that is at most
:data:`FS_MAX` (100 Hz), the input reconstructed linearly between samples (a log samples
continuous signals: on a 1 kHz-made log sampled at 100 Hz a held input bought a spurious 16 ms
ay lag and put c_f, c_r outside their intervals, linear added nothing; ``hold="zoh"`` for a
simulator that really held its input), so a clean log simulated with the true parameters fits
to the noise level. A faster log is low-pass filtered (zero phase, 8th-order Butterworth at
0.4 x the target rate) and decimated to a rate >= 50 Hz; the model is then simulated at the
ORIGINAL rate with the raw inputs held as sampled and its outputs pass through the same
filter and decimation as the data (decimating the input and holding it would misfit by the
filter's smoothing of the input: measured ~1 % of the yaw rms at 20 Hz).

Hold-out (item 1). The last :data:`HOLDOUT` (30 %) of every run is held out: the fit sees the
first 70 % only; :meth:`VehicleProblem.validation_error` simulates each whole run with the
fitted parameters (free run: the simulation never sees a measured output) and returns the
NRMSE on the held-out samples, the MEAN over the outputs (each output's value is reported
too). A contiguous tail, not alternating blocks: the whitening filter needs long segments
and a tail tests extrapolation in time (a drift or an absorbed bias shows there).

Noise model (item 4). Fitted ONCE per output, before any candidate, to the residual of a
flexible model-free linear fit: first-order-filtered copies of delta_sw, v delta_sw and
delta_sw / v at seven time constants (0.02-1.6 s), their rates, and a per-run constant and
trend. Its AR order is chosen by BIC (and the Ljung-Box test) up to :data:`P_CAP`; every
segment is whitened by its output's model scaled to unit innovation variance, so one BIC
compares whole hypotheses across outputs. Candidates never refit it.

Declared parameters (item 5): the sidecar's ``vehicle.steering_ratio``, ``a_m``,
``yaw_radius_of_gyration_m`` or ``yaw_inertia_kgm2`` / ``mass_kg`` (k^2 = Iz/m) and
``wheelbase_m`` fix their values; a diagnostic refit of the final structure with the declared
steering ratio (or k^2, a) free reports a contradiction when its 95 % interval excludes the
declared value (``contradictions`` in identification.json).

Priors (item 7): no hard caps. :data:`PRIORS` states the range each parameter's prior allows
(overridable: ``identify(..., priors={name: (lo, hi)})``); a candidate whose value falls
outside is not accepted and the report says that the prior decided.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy import signal

from aerohandling.measurements.bundle import Bundle, BundleError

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
    fit_channel,
)
from .effects import coupling_term, drift_term, effects_for, joint_wald_p
from .protocols import Figure, Log, ParamIntervals, ParamValues
from .stats import (
    NoiseModel,
    ccf_test,
    fit_noise,
    holm,
    ljung_box,
    nrmse,
    psd_peaks,
    wald_p,
)
from .vehicle_plant import G, PlantParams, simulate_vehicle
from .vehicle_priors import PRIORS, active_priors

DEG = 180.0 / math.pi
FS_MAX = 100.0  # Hz: logs up to this rate are identified at their own rate
FS_DEC_MIN = 50.0  # Hz: faster logs are decimated to the smallest integer fraction >= this
#: a declared value is contradicted when the free refit's 95 % interval excludes it AND the
#: refit differs by more than this fraction [est]: a practical-significance floor, because
#: a/L and k^2 trade against c_f, c_r by a few % on clean data (measured 1.8 % on a)
CONTRA_REL = 0.10
HAC_SECONDS = 2.0  # s, Newey-West window of the interval covariance [est]: sensor drift
HOLDOUT = 0.3  # fraction of every run (its tail) held out for the free-run validation
P_CAP = 16  # AR order cap of the noise model [est]: a smooth spectrum at 50-100 Hz
FRONT_SHARE_DEFAULT = 0.42  # a / L [est]: mid-size SUV/crossover, ~58 % of the weight in front
K2_FACTOR_DEFAULT = 1.0  # k^2 = Iz / m = factor x a b [est]: the usual "dynamic index" of 1
#: undeclared yaw inertia: k^2 / (a b) fitted (bounded by PRIORS["k2_ratio"]), not held at
#: K2_FACTOR_DEFAULT
FREE_K2 = True
#: undeclared a: fitted within PRIORS["a_share"] x L, not held at FRONT_SHARE_DEFAULT x L
FREE_A = True
RATIO_INIT = 16.0  # initial steering ratio when none is declared [est]: passenger cars 12-20
OUTPUTS = ("r", "ay", "beta")  # fitted outputs, when logged

#: effects that act on the vehicle (every output, through the simulation)
VEHICLE_LEVEL = (
    "time_delay",
    "tire_relaxation",
    "tire_saturation",
    "road_bank",
    "steering_friction",
    "speed_dependent_understeer",
    "steering_compliance",
)
VEHICLE_EFFECTS = VEHICLE_LEVEL + (
    "sensor_bias",
    "first_order_lag",
    "coupling",
    "drift",
    "imu_misalignment",
)


@dataclass
class VRun:
    id: str
    t: np.ndarray  # identification-rate time
    n_est: int  # samples of the estimation part (the rest is held out)
    sig: dict[str, np.ndarray]  # signals at the identification rate (filtered if decimated)
    raw: dict[str, np.ndarray]  # signals at the original rate (inputs for the simulation)


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


class VehicleData:
    """A validated vehicle-test bundle at the identification rate."""

    def __init__(self, bundle: Bundle):
        self.bundle = bundle
        side = bundle.sidecar_path.name
        veh = bundle.vehicle or {}
        L = veh.get("wheelbase_m")
        if not (_num(L) and L > 0):
            raise BundleError(
                f"{side}: field 'vehicle.wheelbase_m' must be a number > 0 (m) for the "
                f"single-track model; {'it is missing' if L is None else f'got {L!r}'}"
            )
        self.L = float(L)
        self.declared: dict[str, float] = {"wheelbase_m": self.L}
        if _num(veh.get("a_m")):
            self.a = float(veh["a_m"])
            self.declared["a_m"] = self.a
        else:
            self.a = FRONT_SHARE_DEFAULT * self.L
        if not 0 < self.a < self.L:
            raise BundleError(
                f"{side}: vehicle.a_m must lie between 0 and the wheelbase {self.L:g} m, "
                f"got {self.a:g}"
            )
        self.b = self.L - self.a
        m, iz, kr = (
            veh.get("mass_kg"),
            veh.get("yaw_inertia_kgm2"),
            veh.get("yaw_radius_of_gyration_m"),
        )
        if _num(kr) and kr > 0:
            self.k2 = float(kr) ** 2
            self.declared["k2_m2"] = self.k2
        elif _num(m) and _num(iz) and m > 0 and iz > 0:
            self.k2 = float(iz) / float(m)
            self.declared["k2_m2"] = self.k2
        else:
            self.k2 = K2_FACTOR_DEFAULT * self.a * self.b
        self.mass = float(m) if _num(m) and m > 0 else None
        #: undeclared geometry the log does not identify (VehicleSession._screen_geometry):
        #: held at its default instead of fitted
        self.held_geometry: set[str] = set()
        ratio = veh.get("steering_ratio")
        self.ratio = float(ratio) if _num(ratio) and ratio > 0 else None
        if self.ratio is not None:
            self.declared["steering_ratio"] = self.ratio
        #: undeclared geometry: the start values of the fitted a and k^2 / (a b) (FREE_A,
        #: FREE_K2: the estimates replace them; with a flag off the default is held)
        self.defaults_used = [
            n
            for n, key in (
                ("a/L = 0.42" + (" (start; a fitted)" if FREE_A else ""), "a_m"),
                ("k^2 = a b" + (" (start; k^2/(a b) fitted)" if FREE_K2 else ""), "k2_m2"),
            )
            if key not in self.declared
        ]
        fs = bundle.sample_rate_hz
        self.fs0 = fs
        q = 1 if fs <= FS_MAX else int(fs // FS_DEC_MIN)
        self.q = q
        self.fs = fs / q
        self._filt = signal.butter(8, 0.4 * self.fs / (fs / 2), output="sos") if q > 1 else None
        self.runs: list[VRun] = []
        for rid, r in bundle.runs.items():
            n = r.t.size
            if n < 200 * q:
                raise BundleError(
                    f"{bundle.path.name}: run '{rid}' too short ({n} samples; the hold-out "
                    f"needs at least {200 * q})"
                )
            v = r.signals["v"]
            if np.median(v) < 3.0:
                raise BundleError(
                    f"{bundle.path.name}: run '{rid}': column 'v' median {np.median(v):.2g} m/s; "
                    "the single-track model needs driving speed (> 3 m/s)"
                )
            raw = {k: np.asarray(x, float) for k, x in r.signals.items()}
            sig = {k: self.decimate(x) for k, x in raw.items()}
            t = r.t[::q].copy()
            self.runs.append(VRun(rid, t, int(round((1 - HOLDOUT) * t.size)), sig, raw))
        have = lambda k: all(k in r.sig for r in self.runs)  # noqa: E731
        self.outputs = [c for c in OUTPUTS if have(c)]
        self.has_ax, self.has_tsw = have("ax"), have("T_sw")
        self.has_p, self.has_q = have("p"), have("q")
        self.speed_range = (
            float(min(r.sig["v"].min() for r in self.runs)),
            float(max(r.sig["v"].max() for r in self.runs)),
        )

    def decimate(self, x: np.ndarray) -> np.ndarray:
        """The data's anti-alias filter and decimation (identity at the data's rate)."""
        if self.q == 1:
            return np.asarray(x, float)
        return signal.sosfiltfilt(self._filt, x)[:: self.q].copy()


# ----------------------------------------------------------------------------- the problem


def _p(name, init, lo, hi, grid, unit, linear=False) -> Param:
    return Param(name, init, lo, hi, linear, grid, unit)


def _lag(x: np.ndarray, tau: float, fs: float) -> np.ndarray:
    """First-order lag 1/(1 + tau s), exact for a piecewise-constant input; starts at rest
    at the first value (no start-up transient)."""
    a = math.exp(-1.0 / (fs * max(tau, 1e-9)))
    zi = signal.lfilter_zi([1 - a], [1, -a])
    if x.ndim == 1:
        return signal.lfilter([1 - a], [1, -a], x, zi=zi * x[0])[0]
    return signal.lfilter([1 - a], [1, -a], x, axis=0, zi=np.outer(zi, x[0]))[0]


class SegmentNoise:
    """One AR model per output (pooled over runs); segment ``i`` (a (run, output) pair) is
    whitened by its output's model and divided by that output's fixed ``scale`` (the base
    model's innovation std), so every output counts with unit innovation variance and a
    noise-shape effect (``coloured_disturbance``) that whitens an output better lowers its
    residual sum. All filters are padded to one length, so every segment drops the same
    ``lag`` start-up samples."""

    def __init__(
        self,
        models: Mapping[str, NoiseModel],
        seg_channels: list[str],
        scale: Mapping[str, float] | None = None,
    ):
        self.models = dict(models)
        self.seg_channels = list(seg_channels)
        self.scale = dict(scale or {ch: m.sigma for ch, m in self.models.items()})
        self._lag = max(m.w.size - 1 for m in self.models.values())
        self._w = {}
        for ch, m in self.models.items():
            w = np.zeros(self._lag + 1)
            w[: m.w.size] = m.w
            self._w[ch] = w / self.scale[ch]

    @property
    def order(self) -> int:
        return sum(m.order for m in self.models.values())

    @property
    def lag(self) -> int:
        return self._lag

    @property
    def sigma(self) -> float:
        return 1.0

    def whiten_channel(self, ch: str, x: np.ndarray) -> np.ndarray:
        from .stats import fir_valid

        den = self.models[ch].den
        if den.size > 1:
            return signal.lfilter(self._w[ch], den, x, axis=0)[self._lag :]
        return fir_valid(self._w[ch], x)

    def whiten(self, x: np.ndarray) -> np.ndarray:
        """Whitened copy of a yaw-rate (first output) segment."""
        return self.whiten_channel(self.seg_channels[0], x)

    def whiten_all(self, segs) -> list[np.ndarray]:
        return [self.whiten_channel(c, s) for c, s in zip(self.seg_channels, segs, strict=True)]

    def psd(self, f_hz: np.ndarray, channel: str | None = None) -> np.ndarray:
        return self.models[channel or self.seg_channels[0]].psd(f_hz)

    def describe(self) -> dict:
        return {
            "type": "per-output AR, unit innovation variance (fixed: model-free residual)",
            "outputs": {ch: m.describe() for ch, m in self.models.items()},
        }


def model_free_residual(data: VehicleData, ch: str) -> list[np.ndarray]:
    """Residual of ``ch`` (estimation parts) after a flexible model-free linear fit: the
    inputs delta_sw, v delta_sw, delta_sw / v through first-order filters of seven time
    constants, their rates, and per run a constant and a trend. What the vehicle model can
    explain, this fit explains too (to first order), so its residual is the noise the
    candidates must not absorb."""
    taus = (0.02, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6)
    blocks, ys = [], []
    nr = len(data.runs)
    for k, run in enumerate(data.runs):
        n = run.n_est
        d = run.sig["delta_sw"][:n]
        v = np.maximum(run.sig["v"][:n], 1.0)
        u = np.column_stack([d, v * d, d / v])
        cols = [u, np.gradient(u, 1 / data.fs, axis=0)]
        for tau in taus:
            cols.append(_lag(u, tau, data.fs))
        X = np.column_stack(cols)
        X = X - X.mean(axis=0)
        C = np.zeros((n, 2 * nr))
        C[:, 2 * k] = 1.0
        C[:, 2 * k + 1] = run.t[:n] - run.t[:n].mean()
        blocks.append(np.column_stack([X, C]))
        ys.append(run.sig[ch][:n])
    X = np.vstack(blocks)
    y = np.concatenate(ys)
    sc = np.linalg.norm(X, axis=0)
    sc[sc == 0] = 1
    beta = np.linalg.lstsq(X / sc, y, rcond=None)[0] / sc
    e = y - X @ beta
    idx = np.cumsum([0] + [r.n_est for r in data.runs])
    return [e[i:j] for i, j in zip(idx[:-1], idx[1:], strict=True)]


class VehicleProblem(ChannelProblem):
    """The joint problem: segments are (run, output) pairs, run-major."""

    noise_refinements = 0

    def __init__(
        self,
        data: VehicleData,
        priors: Mapping[str, tuple] | None = None,
        free: tuple[str, ...] = (),
        noise: SegmentNoise | None = None,
        hold: str = "linear",
    ):
        self.data = data
        #: input reconstruction between samples (vehicle_plant.simulate_vehicle)
        self.hold = hold
        self.outputs = list(data.outputs)
        self.channel = "+".join(self.outputs)
        self.fs = data.fs
        #: slow sensor drift (bias instability of a MEMS gyro or accelerometer, time
        #: constants of seconds [est]) is below what the model-free residual's AR, fitted
        #: after a per-run constant and trend, resolves: the interval covariance allows for
        #: whitened-residual correlation up to HAC_SECONDS
        self.hac_bandwidth = max(2, int(round(HAC_SECONDS * self.fs)))
        self.priors = dict(PRIORS)
        self.priors.update(priors or {})
        self.priors.setdefault("understeer_gradient", PRIORS["understeer_gradient"])
        #: declared parameters refitted free (the contradiction check)
        self.free = tuple(free)
        self.segs = [(k, ch) for k in range(len(data.runs)) for ch in self.outputs]
        self._y = [data.runs[k].sig[ch][: data.runs[k].n_est] for k, ch in self.segs]
        self._cache: dict = {}
        self._mf = {ch: model_free_residual(data, ch) for ch in self.outputs}
        self._band_noise: dict = {}
        self._band_memo: dict = {}
        self._noise = noise if noise is not None else self._fit_noise()

    def _fit_noise(self) -> SegmentNoise:
        models = {ch: fit_noise(self._mf[ch], self.fs, p_max=P_CAP) for ch in self.outputs}
        return SegmentNoise(models, [ch for _, ch in self.segs])

    def observations(self):
        return self._y

    def base_terms(self) -> tuple[Term, ...]:
        d = self.data
        ps = []
        if d.ratio is None or "steering_ratio" in self.free:
            r0 = d.ratio or RATIO_INIT
            # the grid spans a deg/rad mix-up (x 57.3 either way): plausibility flags it
            ps.append(
                _p("ratio", r0, 0.05, 5000.0, (r0 / DEG, r0 * 0.75, r0, r0 * 1.3, r0 * DEG), "")
            )
        ps += [
            _p("cf", 60.0, 3.0, 600.0, (30.0, 60.0, 120.0), "m/s^2/rad"),
            _p("cr", 90.0, 3.0, 600.0, (45.0, 90.0, 180.0), "m/s^2/rad"),
        ]
        if "k2_m2" in self.free:
            ps.append(_p("k2", d.k2, 0.2 * d.k2, 5.0 * d.k2, (d.k2,), "m^2"))
        elif "k2_m2" not in d.declared and FREE_K2 and "k2_ratio" not in d.held_geometry:
            # undeclared yaw inertia: k^2 / (a b) is a free base parameter bounded by its
            # stated prior (a fixed default 20 % off the truth is absorbed by spurious
            # effects: a delay and a relaxation on the independent nulls)
            lo, hi = self.priors["k2_ratio"][:2]
            lo, hi = max(lo, 0.2), min(hi, 5.0)
            ps.append(_p("k2_ratio", K2_FACTOR_DEFAULT, lo, hi, (K2_FACTOR_DEFAULT,), ""))
        if "a_m" in self.free:
            ps.append(_p("a", d.a, 0.2 * d.L, 0.8 * d.L, (d.a,), "m"))
        elif "a_m" not in d.declared and FREE_A and "a" not in d.held_geometry:
            # undeclared CG position: a free, bounded by the stated prior on a / L
            # (identifiable from r and ay on a clean log: +-5 % at 95 %, the truth covered)
            lo, hi = self.priors["a_share"][:2]
            lo, hi = max(lo, 0.05), min(hi, 0.95)
            ps.append(_p("a", d.a, lo * d.L, hi * d.L, (d.a,), "m"))
        return (Term("base", "r", "single_track", tuple(ps), primary=None),)

    # -- prediction ------------------------------------------------------------------------
    def _k2(self, g: dict) -> float:
        """k^2 from the base values: declared, free in m^2 (the contradiction check) or as
        the free ratio k^2 / (a b) (undeclared)."""
        d = self.data
        if ("base", "single_track", "k2") in g:
            return g[("base", "single_track", "k2")]
        kr = g.get(("base", "single_track", "k2_ratio"))
        if kr is None:
            return d.k2
        a = g.get(("base", "single_track", "a"), d.a)
        return kr * a * (d.L - a)

    def plant(self, terms, nl) -> tuple[PlantParams, dict]:
        """The plant parameters and the input modifiers (skew, offset, compliance, bank)."""
        d = self.data
        g = {}
        for (i, n), v in nl.items():
            g[(terms[i].effect, terms[i].target, n)] = v
        ratio = g.get(("base", "single_track", "ratio"), d.ratio)
        mu = g.get(("tire_saturation", "", "inv_mu"), 0.0)
        mu = math.inf if mu <= 0 else 1.0 / mu
        p = PlantParams(
            wheelbase=d.L,
            a=g.get(("base", "single_track", "a"), d.a),
            k2=self._k2(g),
            steering_ratio=ratio,
            cf=g[("base", "single_track", "cf")],
            cr=g[("base", "single_track", "cr")],
            relaxation_length=g.get(("tire_relaxation", "", "sigma_m"), 0.0),
            mu_f=mu,
            mu_r=mu,
            cf_speed_slope=g.get(("speed_dependent_understeer", "", "cf_speed_slope"), 0.0),
            steering_play=g.get(("steering_friction", "", "play_rad"), 0.0),
        )
        mods = {
            "tau": g.get(("time_delay", "delta_sw", "tau_s"), 0.0),
            "offset": g.get(("sensor_bias", "delta_sw", "bias"), 0.0),
            "k_c": g.get(("steering_compliance", "T_sw", "k_c"), 0.0),
            "bank": {k: v for (e, _t, k), v in g.items() if e == "road_bank"},
        }
        return p, mods

    def simulate_run(
        self, k: int, p: PlantParams, mods: dict, est_only: bool = False
    ) -> dict[str, np.ndarray]:
        """Free-run outputs of run ``k`` over the whole run, at the identification rate
        (``est_only``: the estimation part only, where that is exact: at the data's rate the
        outputs there depend on past inputs only; a decimated log's zero-phase filter also
        looks ahead, so it is simulated whole)."""
        d = self.data
        run = d.runs[k]
        bank = mods["bank"].get("bank_rad", mods["bank"].get(f"bank_rad_{run.id}", 0.0))
        n_raw = run.n_est if (est_only and d.q == 1) else run.raw["delta_sw"].size
        key = (k, p, mods["tau"], mods["offset"], mods["k_c"], bank, n_raw)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        fs0 = d.fs0
        t0 = np.arange(run.raw["delta_sw"].size) / fs0
        dsw = run.raw["delta_sw"]
        if mods["tau"]:
            # input delay (as before issue #13): the car responds to the logged angle tau
            # later (tau > 0: a delay in the steering chain, or the CAN stamps early)
            dsw = np.interp(t0 - mods["tau"], t0, dsw)
        dsw = dsw - mods["offset"]
        if mods["k_c"] and d.has_tsw:
            dsw = dsw - mods["k_c"] * p.steering_ratio * run.raw["T_sw"]
        out = simulate_vehicle(p, dsw[:n_raw], run.raw["v"][:n_raw], fs0, bank, self.hold)
        res = {ch: d.decimate(out[ch]) for ch in ("r", "ay", "beta")}
        if len(self._cache) > 512:
            self._cache.clear()
        self._cache[key] = res
        return res

    def full_design(
        self, terms, nl, est_only: bool = False
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """(y0, X) per segment over the WHOLE run (the estimation part is the first n_est)."""
        d = self.data
        p, mods = self.plant(terms, nl)
        lin = [(i, q.name) for i, t in enumerate(terms) for q in t.params if q.linear]
        y0s, Xs = [], []
        sims = {}
        for k, ch in self.segs:
            run = d.runs[k]
            if k not in sims:
                sims[k] = self.simulate_run(k, p, mods, est_only)
            y0 = sims[k][ch].copy()
            n = y0.size
            X = np.zeros((n, len(lin)))
            for j, (i, _pname) in enumerate(lin):
                t = terms[i]
                if t.channel != ch:
                    continue
                X[:, j] = self._column(run, t, sims[k], ch)[:n]
            lag = next(
                (
                    nl[(i, "tau_s")]
                    for i, t in enumerate(terms)
                    if t.effect == "first_order_lag" and t.channel == ch
                ),
                0.0,
            )
            if lag:
                y0 = _lag(y0, lag, d.fs)
                if X.shape[1]:
                    X = _lag(X, lag, d.fs)
            y0s.append(y0)
            Xs.append(X)
        return y0s, Xs

    def _column(self, run: VRun, t: Term, sim: dict, ch: str) -> np.ndarray:
        n_est = run.n_est
        if t.effect == "sensor_bias":
            return np.ones(run.t.size)
        if t.effect == "drift":
            return run.t - run.t[:n_est].mean()
        if t.effect == "coupling" and t.target == "roll":
            return sim[ch]
        if t.effect == "coupling":
            return run.sig[t.target] - run.sig[t.target][:n_est].mean()
        if t.effect == "imu_misalignment":
            # about its estimation-part mean: the rate gyro's own bias is not the leak
            return run.sig[t.target] - run.sig[t.target][:n_est].mean()
        raise KeyError(f"no column for {t.effect}")

    def design(self, terms, nl, fixed):
        y0s, Xs = self.full_design(terms, nl, est_only=True)
        ns = [self.data.runs[k].n_est for k, _ in self.segs]
        return [a[:n] for a, n in zip(y0s, ns, strict=True)], [
            a[:n] for a, n in zip(Xs, ns, strict=True)
        ]

    def noise(self, terms, nl, residual, base):
        """The fixed noise model; with a ``coloured_disturbance`` term, its output's AR model
        refitted (same order) to the same model-free residual with the term's band factor,
        whose centre, damping and peak ratio were estimated on that residual
        (:meth:`_band_start`; 3 parameters counted in the BIC)."""
        bands = [t for t in terms if t.effect == "coloured_disturbance"]
        if not bands:
            return self._noise
        key = tuple(t.info for t in bands)
        hit = self._band_noise.get(key)
        if hit is not None:
            return hit
        models = dict(self._noise.models)
        for t in bands:
            z = t.get("zeta")
            fac = [("band", t.get("fn_hz"), z, min(0.999, z * t.get("ratio")))]
            m0 = self._noise.models[t.channel]
            models[t.channel] = fit_noise(self._mf[t.channel], self.fs, order=m0.order, factors=fac)
        out = SegmentNoise(models, self._noise.seg_channels, self._noise.scale)
        self._band_noise[key] = out
        return out

    def full_prediction(self, fit: ChannelFit) -> list[np.ndarray]:
        """Free-run prediction of every segment over its whole run."""
        nl, beta = {}, []
        lin_names = [(i, q.name) for i, t in enumerate(fit.terms) for q in t.params if q.linear]
        for j, nm in enumerate(fit.names):
            if nm not in lin_names:
                nl[nm] = float(fit.theta[j])
        beta = np.array([fit.theta[fit.names.index(nm)] for nm in lin_names])
        y0s, Xs = self.full_design(fit.terms, nl)
        return [a + (X @ beta if beta.size else 0.0) for a, X in zip(y0s, Xs, strict=True)]

    def validation_by_output(self, fit: ChannelFit) -> dict[str, float]:
        """Free-run NRMSE on the held-out tails, per output."""
        pred = self.full_prediction(fit)
        out = {}
        for ch in self.outputs:
            ys, ps = [], []
            for (k, c), yh in zip(self.segs, pred, strict=True):
                if c != ch:
                    continue
                run = self.data.runs[k]
                ys.append(run.sig[ch][run.n_est :])
                ps.append(yh[run.n_est :])
            out[ch] = nrmse(ys, ps)
        return out

    def validation_error(self, fit: ChannelFit) -> float | None:
        """Mean over the outputs of the held-out free-run NRMSE."""
        v = self.validation_by_output(fit)
        return float(np.mean(list(v.values())))

    def split(self, segs: list[np.ndarray]) -> dict[str, list[np.ndarray]]:
        out: dict[str, list[np.ndarray]] = {ch: [] for ch in self.outputs}
        for (_, ch), s in zip(self.segs, segs, strict=True):
            out[ch].append(s)
        return out

    # -- diagnosis ---------------------------------------------------------------------------
    def diagnose(self, fit: ChannelFit) -> Diagnosis:
        d = self.data
        if not hasattr(self, "_base_prior_bad"):  # the loop diagnoses the baseline first
            self._base_prior_bad = self._prior_bad_keys(self.outside_priors(fit, [0]))
        nz = fit.noise
        L = nz.lag
        white = self.split(fit.white)
        pred = self.split(fit.prediction)
        tests: list[tuple[float, Finding]] = []
        summary: dict[str, float] = {}
        arrays: dict = {}

        def regress(ch, cols_by_run, fam, desc, run=None):
            """Wald p of the whitened residual on whitened columns (one per run or pooled)."""
            Xw = np.concatenate([nz.whiten_channel(ch, c) for c in cols_by_run])
            if Xw.ndim == 1:
                Xw = Xw[:, None]
            e = np.concatenate(white_for(ch, run))
            if not np.any(Xw):
                return 1.0
            G = Xw.T @ Xw
            c = np.linalg.lstsq(G, Xw.T @ e, rcond=None)[0]
            s2 = float(np.mean((e - Xw @ c) ** 2))
            p = wald_p(c, s2 * np.linalg.pinv(G))
            tests.append((p, Finding(fam, ch, desc, p, None, run)))
            return p

        def white_for(ch, run=None):
            if run is None:
                return white[ch]
            k = [r.id for r in d.runs].index(run)
            return [white[ch][k]]

        for ch in self.outputs:
            est = [r.n_est for r in d.runs]
            for k, run in enumerate(d.runs):
                n = est[k]
                regress(ch, [np.ones(n)], "mean", f"{ch} residual mean in run '{run.id}'", run.id)
                regress(
                    ch,
                    [run.t[:n] - run.t[:n].mean()],
                    "trend",
                    f"{ch} residual trend in run '{run.id}'",
                    run.id,
                )
            lb_q, lb_p = ljung_box(white[ch], lags=25, dof=0)
            tests.append(
                (
                    lb_p,
                    Finding(
                        "whiteness", ch, f"{ch}: whitened residual not white (Ljung-Box)", lb_p
                    ),
                )
            )
            u = [r.sig["delta_sw"][L : r.n_est] for r in d.runs]
            ccf, bound, ccf_p = ccf_test(white[ch], u, maxlag=20)
            tests.append(
                (ccf_p, Finding("forcing", ch, f"{ch}: residual-steering cross-correlation", ccf_p))
            )
            ur = [
                (np.gradient(r.sig["delta_sw"], 1 / d.fs) * r.sig["v"])[L : r.n_est] for r in d.runs
            ]
            _, _, ccf2_p = ccf_test(white[ch], ur, maxlag=5)
            tests.append(
                (
                    ccf2_p,
                    Finding(
                        "forcing", ch, f"{ch}: residual-steering-rate cross-correlation", ccf2_p
                    ),
                )
            )
            summary[f"{ch}.ljung_box_p"] = float(lb_p)
            summary[f"{ch}.ccf_p"] = float(ccf_p)
            arrays[f"{ch}.ccf"] = ccf
            arrays[f"{ch}.ccf_bound"] = bound
            if ch == "ay" and d.has_ax:
                p = regress(
                    ch,
                    [r.sig["ax"][: r.n_est] - r.sig["ax"][: r.n_est].mean() for r in d.runs],
                    "forcing",
                    "ay residual correlated with ax",
                )
            if ch == "r":
                for src in ("p", "q"):
                    if all(src in r.sig for r in d.runs):
                        p = regress(
                            ch,
                            [r.sig[src][: r.n_est] for r in d.runs],
                            "geometry",
                            f"yaw-rate residual correlated with the {src} rate",
                        )
                        summary[f"r.{src}_p"] = float(p)
            # saturation: the linear model's error grows with |ay| (odd in ay)
            ay_hat = pred["ay"] if "ay" in pred else None
            if ay_hat is not None:
                cols = [y * np.abs(y) for y in (pred[ch] if ch == "ay" else ay_hat)]
                p = regress(
                    ch, cols, "amplitude", f"{ch} residual grows with |ay| (saturation signature)"
                )
                summary[f"{ch}.amplitude_p"] = float(p)
                arrays[f"{ch}.ay_bins"] = _bins(
                    np.concatenate([np.abs(y) for y in ay_hat]),
                    np.concatenate(
                        [fit.residual[j] for j, (_, c) in enumerate(self.segs) if c == ch]
                    ),
                )
            # on-centre friction: residual against the sign of the steering rate near centre
            cols = []
            for r in d.runs:
                ds = r.sig["delta_sw"][: r.n_est]
                thr = 0.25 * np.std(ds)
                rate = np.gradient(ds, 1 / d.fs)
                cols.append(np.sign(rate) * (np.abs(ds) < thr) * r.sig["v"][: r.n_est])
            p = regress(
                ch,
                cols,
                "hysteresis",
                f"{ch} residual follows the sign of the steering rate near centre",
            )
            summary[f"{ch}.hysteresis_p"] = float(p)
            # speed-dependent gain: residual ~ prediction x (v - mean v)
            vm = np.mean(np.concatenate([r.sig["v"][: r.n_est] for r in d.runs]))
            cols = [y * (r.sig["v"][: r.n_est] - vm) for y, r in zip(pred[ch], d.runs, strict=True)]
            p = regress(ch, cols, "speed", f"{ch} residual gain changes with speed")
            summary[f"{ch}.speed_p"] = float(p)
            nper = int(min(256, min(w.size for w in white[ch])))
            peaks, f_psd, psd = psd_peaks(
                white[ch], self.fs, nper, alpha=ALPHA, fmin=0.2, smooth_bins=15
            )
            for pk in peaks:
                if pk.ratio >= 1.5:
                    tests.append(
                        (
                            pk.p_value,
                            Finding(
                                "spectral",
                                ch,
                                f"{ch} residual PSD peak at {pk.f_hz:.2f} Hz",
                                pk.p_value,
                                pk.f_hz,
                            ),
                        )
                    )
        adj = holm([p for p, _ in tests])
        findings = [
            replace(f, p_value=float(q)) for (p, f), q in zip(tests, adj, strict=True) if q < ALPHA
        ]
        summary["ljung_box_p"] = min(v for k, v in summary.items() if k.endswith("ljung_box_p"))
        summary["ccf_p"] = min(v for k, v in summary.items() if k.endswith(".ccf_p"))
        summary["mean_p"] = float(min(p for p, f in tests if f.family == "mean"))
        summary["trend_p"] = float(min(p for p, f in tests if f.family == "trend"))
        return Diagnosis(self.channel, findings, summary, arrays)

    # -- candidates --------------------------------------------------------------------------
    def candidates(self, fit: ChannelFit, diag: Diagnosis) -> list[Term]:
        have = {(t.effect, t.channel, t.target) for t in fit.terms}
        out = []
        for spec in effects_for("vehicle_test", diag.families()):
            if spec.name == "coloured_disturbance":
                out += [
                    t
                    for t in self.band_terms(diag)
                    if not any(u.noise and u.channel == t.channel for u in fit.terms)
                ]
                continue
            for term in self.make_terms(spec.name):
                if (term.effect, term.channel, term.target) not in have:
                    out.append(term)
        return out

    def band_terms(self, diag: Diagnosis) -> list[Term]:
        """``coloured_disturbance`` on each output with a residual PSD peak: a band factor
        of its noise model centred at the strongest peak (a coloured disturbance, e.g. aero
        yaw-moment gusts: it changes what is noise, never the prediction)."""
        best: dict[str, Finding] = {}
        for f in diag.findings:
            if f.family == "spectral" and f.frequency_hz:
                if f.channel not in best or f.p_value < best[f.channel].p_value:
                    best[f.channel] = f
        out = []
        for ch, f in best.items():
            fc, z, ratio = self._band_start(ch, float(f.frequency_hz))
            info = (("fn_hz", fc), ("zeta", z), ("ratio", ratio), ("extra_k", 3))
            out.append(Term("coloured_disturbance", ch, "", (), None, 1.0, True, info))
        return out

    def _band_start(self, ch: str, fc: float) -> tuple[float, float, float]:
        """Band factor (centre near ``fc``, damping, peak ratio) that best whitens the
        model-free residual of ``ch`` (the noise model's own data), at the base model's AR
        order: a noise-model parameter estimated where the noise model is."""
        from scipy import optimize

        memo = self._band_memo.get((ch, fc))
        if memo is not None:
            return memo
        m0 = self._noise.models[ch]
        mf = self._mf[ch]
        lo, hi = 0.7 * fc, min(1.4 * fc, 0.45 * self.fs)

        def par(x):
            f = float(np.clip(fc * np.exp(x[0]), lo, hi))
            return (
                f,
                float(np.clip(np.exp(x[1]), 0.006, 0.49)),
                float(np.clip(1.0 + np.exp(x[2]), 1.01, 39.0)),
            )

        def cost(x):
            f, z, ra = par(x)
            fac = [("band", f, z, min(0.999, z * ra))]
            return np.log(fit_noise(mf, self.fs, order=m0.order, factors=fac).sigma)

        x0 = np.array([0.0, np.log(0.05), np.log(4.0)])
        res = optimize.minimize(
            cost, x0, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-6, "maxfev": 200}
        )
        out = par(res.x)
        self._band_memo[(ch, fc)] = out
        return out

    def make_terms(self, effect: str) -> list[Term]:
        d = self.data
        outs = self.outputs
        if effect == "sensor_bias":
            out = [Term(effect, ch, ch, (Param("bias", 0.0),), primary="bias") for ch in outs]
            out.append(
                Term(
                    effect,
                    "r",
                    "delta_sw",
                    (_p("bias", 0.0, -0.5, 0.5, (-0.01, 0.0, 0.01), "rad"),),
                    primary="bias",
                )
            )
            return out
        if effect == "time_delay":
            grid = (-0.1, -0.04, 0.0, 0.04, 0.1, 0.2)
            return [
                Term(
                    effect,
                    "r",
                    "delta_sw",
                    (_p("tau_s", 0.0, -1.0, 1.0, grid, "s"),),
                    primary="tau_s",
                )
            ]
        if effect == "first_order_lag":
            return [
                Term(
                    effect,
                    ch,
                    ch,
                    (_p("tau_s", 0.05, 1e-4, 1.0, (0.02, 0.06, 0.15), "s"),),
                    primary="tau_s",
                )
                for ch in outs
            ]
        if effect == "tire_relaxation":
            return [
                Term(
                    effect,
                    "r",
                    "",
                    (_p("sigma_m", 0.5, 0.02, 8.0, (0.3, 0.8, 2.0), "m"),),
                    primary="sigma_m",
                )
            ]
        if effect == "tire_saturation":
            return [
                Term(
                    effect,
                    "r",
                    "",
                    (_p("inv_mu", 0.5, 0.0, 5.0, (0.3, 0.7, 1.2), "1"),),
                    primary="inv_mu",
                )
            ]
        if effect == "road_bank":
            if len(d.runs) == 1:
                names = ["bank_rad"]
            else:
                names = [f"bank_rad_{r.id}" for r in d.runs]
            ps = tuple(_p(n, 0.0, -0.3, 0.3, (-0.02, 0.0, 0.02), "rad") for n in names)
            # one run: its bank's interval must exclude 0; several: a joint Wald test of all
            # the runs' banks (plausible()), since a level road in one run says nothing
            return [Term(effect, "r", "", ps, primary=names[0] if len(names) == 1 else None)]
        if effect == "steering_friction":
            return [
                Term(
                    effect,
                    "r",
                    "",
                    (_p("play_rad", 0.01, 0.0, 0.3, (0.005, 0.02, 0.05), "rad"),),
                    primary="play_rad",
                )
            ]
        if effect == "speed_dependent_understeer":
            return [
                Term(
                    effect,
                    "r",
                    "",
                    (_p("cf_speed_slope", 0.0, -0.05, 0.05, (-0.01, 0.0, 0.01), "1/(m/s)"),),
                    primary="cf_speed_slope",
                )
            ]
        if effect == "steering_compliance" and d.has_tsw:
            return [
                Term(
                    effect,
                    "r",
                    "T_sw",
                    (_p("k_c", 0.001, 0.0, 0.05, (0.001, 0.003), "rad/(N m)"),),
                    primary="k_c",
                )
            ]
        if effect == "coupling" and "ay" in outs:
            out = [coupling_term("ay", "roll")]
            if d.has_ax:
                out.append(coupling_term("ay", "ax"))
            return out
        if effect == "imu_misalignment":
            return [
                Term(effect, "r", src, (Param("e", 0.0),), primary="e")
                for src in ("p", "q")
                if all(src in r.sig for r in d.runs)
            ]
        if effect == "drift":
            return [drift_term(ch) for ch in outs]
        return []

    # -- priors (no hard caps) ---------------------------------------------------------------
    def prior_key(self, t: Term, name: str) -> str:
        if t.effect == "base":
            return {"ratio": "steering_ratio"}.get(name, name)
        if t.effect == "road_bank":
            return "road_bank.bank_rad"
        if t.effect in ("sensor_bias", "coupling"):
            return f"{t.effect}/{t.target}.{name}"
        return f"{t.effect}.{name}"

    def prior_value(self, t: Term, name: str, v: float) -> float:
        if t.effect == "tire_saturation":
            return 1.0 / v if v > 0 else math.inf
        return v

    def outside_priors(self, fit: ChannelFit, ti_list) -> list[str]:
        bad = []
        for ti in ti_list:
            t = fit.terms[ti]
            for n, v in fit.term_values(ti).items():
                key = self.prior_key(t, n)
                pname = "mu" if t.effect == "tire_saturation" else n
                key = key.replace(".inv_mu", ".mu")
                if key not in self.priors:
                    continue
                lo, hi = self.priors[key][:2]
                x = self.prior_value(t, n, v)
                if not lo <= x <= hi:
                    bad.append(f"{key} = {x:.4g} outside the prior [{lo:g}, {hi:g}] ({pname})")
            if t.effect == "base":
                d = self.data
                v = fit.term_values(ti)
                a = v.get("a", d.a)
                kus = ((d.L - a) / v["cf"] - a / v["cr"]) / d.L
                lo, hi = self.priors["understeer_gradient"][:2]
                if not lo <= kus <= hi:
                    bad.append(
                        f"understeer_gradient = {kus:.4g} rad/(m/s^2) outside the prior "
                        f"[{lo:g}, {hi:g}]"
                    )
        return bad

    def _prior_bad_keys(self, bad: list[str]) -> set[str]:
        return {b.split(" = ", 1)[0] for b in bad}

    def plausible(self, fit: ChannelFit, ti: int) -> tuple[bool, str]:
        bad = self.outside_priors(fit, [0, ti])
        # a prior the BASELINE model already violates does not decide a candidate (it is
        # reported in ``plausibility``); it decides when an effect drives the model out
        base_bad = getattr(self, "_base_prior_bad", set())
        bad = [b for b in bad if self._prior_bad_keys([b]) - base_bad]
        t = fit.terms[ti]
        if t.effect == "road_bank" and t.primary is None:
            p = joint_wald_p(fit, ti)
            if not p < ALPHA:
                return False, f"joint Wald test of the per-run bank angles p = {p:.3g}"
        if t.effect == "coloured_disturbance":
            lo, hi = self.priors["coloured_disturbance.ratio"][:2]
            if not lo <= t.get("ratio") <= hi:
                bad.append(
                    f"coloured_disturbance.ratio = {t.get('ratio'):.3g} outside the prior "
                    f"[{lo:g}, {hi:g}]"
                )
        if bad:
            return False, "prior decided: " + "; ".join(bad)
        return True, ""


def _bins(x: np.ndarray, e: np.ndarray, nb: int = 4) -> dict:
    """Residual rms in |ay| quartile bins (the saturation diagnostic's figure)."""
    edges = np.quantile(x, np.linspace(0, 1, nb + 1))
    rms = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (x >= lo) & (x <= hi)
        rms.append(float(np.sqrt(np.mean(e[sel] ** 2))) if np.any(sel) else float("nan"))
    return {"edges": [float(v) for v in edges], "residual_rms": rms}


# ----------------------------------------------------------------------------- session


class VehicleSession:
    """Vehicle-test identification (a :class:`~.protocols.Session`): one joint problem."""

    kind = "vehicle_test"

    def __init__(self, bundle: Bundle, model: str, priors: Mapping | None = None):
        if model != "single_track":
            raise ValueError(f"vehicle tests are identified with 'single_track', not {model!r}")
        priors = {**active_priors(), **(priors or {})}
        self.bundle = bundle
        self.model = model
        self.data = VehicleData(bundle)
        self.problem = VehicleProblem(self.data, priors)
        self.problems = [self.problem]
        self.channels = list(self.data.outputs)

    def set_priors(self, priors: Mapping[str, tuple]) -> None:
        """Override the stated priors (:data:`PRIORS` keys; values (lower, upper))."""
        for k, v in priors.items():
            if k not in PRIORS:
                raise ValueError(f"unknown prior {k!r}: allowed {', '.join(PRIORS)}")
            lo, hi = float(v[0]), float(v[1])
            if not lo < hi:
                raise ValueError(f"prior {k!r}: lower {lo} must be below upper {hi}")
            self.problem.priors[k] = (lo, hi, "set by the caller")

    def run_loop(self, max_steps: int, log: Log = None) -> LoopResult:
        """The loop on the joint problem, then a backward check of the whole hypothesis:
        each added effect is refitted out of the final model; it stays only if it still
        lowers the BIC by more than 10 AND the held-out free-run error is not worse with
        it (the acceptance rule, applied to the final model). A greedy forward step taken
        while the model lacked a later effect (a delay standing in for saturation) goes."""
        self._screen_geometry()
        res = close_loop([self.problem], max_steps=max_steps, log=log)
        return self._prune(res, log)

    def _screen_geometry(self) -> None:
        """Undeclared geometry (k^2 / (a b), a) is fitted only where the log identifies it:
        the base model is fitted once with it free and a parameter whose 95 % interval is
        wider than its prior range (the data do not narrow the prior: the comma2k19 segment,
        k^2 / (a b) in [0.00, 1.20]) is held at its default for the whole loop. The report's
        notes say which (``geometry_screen`` in the static section)."""
        pr, d = self.problem, self.data
        self.geometry_screen: dict[str, dict] = {}
        base = pr.base_terms()
        geo = [q for q in base[0].params if q.name in ("k2_ratio", "a") and not q.linear]
        if not geo or any(q.name == "a" for q in geo) and "a_m" in pr.free:
            return
        f = fit_channel(pr, base, noise=pr._noise)
        for q in geo:
            lo, hi = f.ci95(0, q.name)
            ok = bool(np.isfinite(lo) and np.isfinite(hi) and hi - lo < q.upper - q.lower)
            self.geometry_screen[q.name] = {
                "value": f.value(0, q.name),
                "ci95": [lo, hi],
                "prior": [q.lower, q.upper],
                "fitted": ok,
            }
            if not ok:
                d.held_geometry.add(q.name)

    def _prune(self, res: LoopResult, log: Log) -> LoopResult:
        pr = self.problem
        ch = pr.channel
        fin = res.final[ch]
        self.removed: list[dict] = []
        changed = True
        while changed and len(fin.terms) > 1:
            changed = False
            v_with = pr.validation_error(fin)
            for ti in range(1, len(fin.terms)):
                terms = fin.terms[:ti] + fin.terms[ti + 1 :]
                start = {
                    (i - (i > ti), n): float(fin.theta[j])
                    for j, (i, n) in enumerate(fin.names)
                    if i != ti
                }
                f = fit_channel(pr, terms, noise=fin.noise, start=start)
                dbic = fin.bic - f.bic  # < 0: the term lowers the BIC
                v_without = pr.validation_error(f)
                keep = dbic < DBIC_MAX and v_with <= v_without * (1 + 1e-9)
                if keep:
                    continue
                why = (
                    f"refitted out of the final model: delta-BIC of keeping it {dbic:.1f}, "
                    f"held-out free-run NRMSE {v_with:.4g} with, {v_without:.4g} without"
                )
                self.removed.append(
                    {
                        "effect": fin.terms[ti].effect,
                        "channel": fin.terms[ti].channel,
                        "target": fin.terms[ti].target,
                        "reason": why,
                    }
                )
                if log:
                    log(f"  backward check {fin.terms[ti].label}: {why}")
                gone = fin.terms[ti]
                fin = f
                res = replace(res, steps=[s for s in res.steps if s.term is not gone])
                changed = True
                break
        if self.removed:
            res.final[ch] = fin
            res.final_diag[ch] = pr.diagnose(fin)
        return res

    def nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        """Per-output NRMSE on the estimation part (what the fit saw)."""
        f = fits.get(self.problem.channel)
        if f is None:
            return {}
        y = self.problem.split(self.problem.observations())
        p = self.problem.split(f.prediction)
        out = {ch: nrmse(y[ch], p[ch]) for ch in self.problem.outputs}
        out[self.problem.channel] = float(np.mean(list(out.values())))
        return out

    def nrmse_groups(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        return {}

    def report_term(self, fit: ChannelFit, ti: int) -> tuple[ParamValues, ParamIntervals]:
        t = fit.terms[ti]
        vals = fit.term_values(ti)
        cis = {n: list(fit.ci95(ti, n)) for n in vals}
        d = self.data
        if t.effect == "base":
            ratio = vals.get("ratio", d.ratio)
            cf, cr = vals["cf"], vals["cr"]
            a = vals.get("a", d.a)
            b = d.L - a
            kus = (b / cf - a / cr) / d.L
            out = {
                "steering_ratio": ratio,
                "cf_per_mass": cf,
                "cr_per_mass": cr,
                "understeer_gradient_rad_per_mps2": kus,
            }
            ci = {"cf_per_mass": cis["cf"], "cr_per_mass": cis["cr"]}
            if "ratio" in vals:
                ci["steering_ratio"] = cis["ratio"]
            for n in ("k2", "a"):
                if n in vals:
                    out[n] = vals[n]
                    ci[n] = cis[n]
            if "k2_ratio" in vals:
                # the free dynamic index (undeclared yaw inertia) and the k^2 it implies
                ab = a * b
                out["k2_ratio"] = vals["k2_ratio"]
                ci["k2_ratio"] = cis["k2_ratio"]
                out["k2_m2"] = vals["k2_ratio"] * ab
                ci["k2_m2"] = [x * ab for x in cis["k2_ratio"]]
            return out, ci
        if t.effect == "sensor_bias" and t.target == "delta_sw":
            return {"bias_rad": vals["bias"]}, {"bias_rad": cis["bias"]}
        if t.effect == "sensor_bias" and t.target == "ay":
            b = vals["bias"]
            lo, hi = cis["bias"]
            tilt = lambda x: math.degrees(math.asin(max(-1.0, min(1.0, x / G))))  # noqa: E731
            return (
                {"bias": b, "tilt_deg_equivalent": tilt(b)},
                {"bias": cis["bias"], "tilt_deg_equivalent": [tilt(lo), tilt(hi)]},
            )
        if t.effect == "tire_saturation":
            s = vals["inv_mu"]
            lo, hi = cis["inv_mu"]
            mu = 1.0 / s if s > 0 else math.inf
            return (
                {"mu": mu, "inv_mu": s},
                {
                    "mu": [1.0 / hi if hi > 0 else math.inf, 1.0 / lo if lo > 0 else math.inf],
                    "inv_mu": [lo, hi],
                },
            )
        if t.effect == "road_bank":
            out = dict(vals)
            ci = dict(cis)
            for n in list(vals):
                out[n.replace("_rad", "_deg")] = math.degrees(vals[n])
                ci[n.replace("_rad", "_deg")] = [math.degrees(x) for x in cis[n]]
            return out, ci
        if t.effect == "coloured_disturbance":
            return {k: float(t.get(k)) for k in ("fn_hz", "zeta", "ratio")}, {}
        if t.effect == "imu_misalignment":
            e = vals["e"]
            lo, hi = cis["e"]

            def tilt(x):
                return math.asin(max(-1.0, min(1.0, x)))

            return (
                {"e": e, "tilt_rad": tilt(e), "angle_deg": math.degrees(tilt(e))},
                {
                    "e": [lo, hi],
                    "tilt_rad": [tilt(lo), tilt(hi)],
                    "angle_deg": [math.degrees(tilt(lo)), math.degrees(tilt(hi))],
                },
            )
        if t.effect == "speed_dependent_understeer":
            s_, (lo, hi) = vals["cf_speed_slope"], cis["cf_speed_slope"]
            # also as the relative LOSS of c_f per m/s (the benchmark generator's sign)
            return (
                {"cf_speed_slope": s_, "cf_slope_per_mps": -s_},
                {"cf_speed_slope": [lo, hi], "cf_slope_per_mps": [-hi, -lo]},
            )
        return vals, cis

    def static_parameters(self) -> dict:
        d = self.data
        return {
            "wheelbase_m": d.L,
            "a_m": d.a,
            "b_m": d.b,
            "k2_m2": d.k2,
            "declared": dict(d.declared),
            "identification_rate_hz": d.fs,
            "data_rate_hz": d.fs0,
            "holdout_fraction": HOLDOUT,
            "speed_range_mps": list(d.speed_range),
            "defaults_used": d.defaults_used,
            "geometry_screen": dict(getattr(self, "geometry_screen", {})),
            "outputs": list(d.outputs),
        }

    def free_fit_reference(self) -> None:
        return None

    def identified_params(self, fit: ChannelFit):
        """The final model as the project's :class:`~aerohandling.vehicle.single_track.
        SingleTrackParams` (the vehicle-level effects as its options)."""
        nl = {nm: float(fit.theta[j]) for j, nm in enumerate(fit.names)}
        p, _ = self.problem.plant(fit.terms, nl)
        return p.single_track()

    def export_yaml(self, result: LoopResult) -> str | None:
        """``identified_vehicle.yaml``: the final model as a vehicle file
        (:func:`aerohandling.vehicle.export.vehicle_yaml`; mass from ``vehicle.mass_kg`` or the
        template's, marked an estimate); None where the identified values are not a valid
        vehicle (e.g. an implausible steering ratio; the report's ``vehicle_export`` says why).
        """
        from aerohandling.vehicle.export import vehicle_yaml

        try:
            p = self.identified_params(result.final[self.problem.channel])
            name = str((self.bundle.vehicle or {}).get("name") or "identified vehicle")
            d = self.data
            assumed = {}  # undeclared geometry held at its default: an estimate, not identified
            if "a_m" not in d.declared and (not FREE_A or "a" in d.held_geometry):
                assumed["a"] = f"default a/L = {FRONT_SHARE_DEFAULT:g}, not identified by the log"
            if "k2_m2" not in d.declared and (not FREE_K2 or "k2_ratio" in d.held_geometry):
                assumed["k2"] = "default k^2 = a b, not identified by the log"
            return vehicle_yaml(
                p, mass=d.mass, name=name, source=self.bundle.path.name, estimated=assumed
            )
        except ValueError as err:
            self._export_refused = str(err)
            return None

    def evidence(self, step: Step) -> str:
        return "; ".join(f.description for f in step.diag_before.findings[:4])

    def notes(self, result: LoopResult) -> list[str]:
        d = self.data
        rate = (
            f"identified at the data's rate {d.fs:g} Hz; inputs {self.problem.hold} between "
            "samples (a log samples continuous signals)"
            if d.q == 1
            else f"decimated {d.fs0:g} -> {d.fs:g} Hz (zero-phase 8th-order Butterworth); the "
            "model is simulated at the data's rate and its outputs filtered the same way"
        )
        notes = [
            rate,
            f"outputs {', '.join(d.outputs)} fitted jointly; the last {HOLDOUT:.0%} of every "
            "run held out: validation NRMSE is the free-run error there (mean over outputs)",
            "noise model fitted once per output to a model-free residual, fixed for all candidates",
        ]
        if d.defaults_used:
            notes.append("estimated defaults used: " + ", ".join(d.defaults_used))
        for n, g in getattr(self, "geometry_screen", {}).items():
            if not g["fitted"]:
                notes.append(
                    f"{n} not identified by this log (95 % interval [{g['ci95'][0]:.3g}, "
                    f"{g['ci95'][1]:.3g}] wider than its prior range [{g['prior'][0]:.3g}, "
                    f"{g['prior'][1]:.3g}]): held at its default"
                )
        if d.declared.get("steering_ratio") is not None:
            notes.append(f"declared steering ratio {d.ratio:g} used (not fitted)")
        for r in getattr(self, "removed", []):
            notes.append(f"{r['effect']} on {r['channel']}: {r['reason']}")
        for a in result.attempts:
            if "prior decided" in a.reason:
                notes.append(f"{a.term.label}: {a.reason}")
        f = result.final.get(self.problem.channel)
        if f is not None:
            bad = [n for (i, n), ok in f.identifiable.items() if not ok]
            if bad:
                notes.append("not identifiable in the final model: " + ", ".join(map(str, bad)))
        return notes

    def figures(self, result: LoopResult) -> list[Figure]:
        from .vehicle_report import figures

        return figures(self, result)

    def extra_sections(self, result: LoopResult) -> dict:
        """``validation`` (held-out free-run NRMSE per output: baseline, each step, final),
        ``contradictions`` (declared parameters the data contradict), ``profiles``, and
        ``sideslip`` when beta is logged."""
        pr = self.problem
        ch = pr.channel
        base, fin = result.base[ch], result.final[ch]

        def pair(f: ChannelFit) -> dict:
            v = pr.validation_by_output(f)
            v[ch] = float(np.mean(list(v.values())))
            return {"estimation": self.nrmse({ch: f}), "validation": v}

        # the structure of the forced-oscillation and loads families (forced.validation_section)
        val = {
            "held_out": f"the last {HOLDOUT:.0%} of every run (time tail), never fitted",
            "measure": "free-run (simulation) NRMSE per output; the joint value "
            f"'{ch}' is the mean over the outputs (the acceptance rule's number)",
            "stages": [{"stage": "baseline", **pair(base)}]
            + [{"stage": f"+{s.term.label}", **pair(s.fit_after)} for s in result.steps],
            "final": pair(fin),
        }
        out = {"validation": val, "contradictions": contradictions(self, fin)}
        out["removed_by_backward_check"] = list(getattr(self, "removed", []))
        self._export_refused = None
        ok = self.export_yaml(result) is not None
        out["vehicle_export"] = {
            "file": "identified_vehicle.yaml" if ok else None,
            "refused": self._export_refused,
        }
        out["priors"] = {k: {"range": [v[0], v[1]], "why": v[2]} for k, v in pr.priors.items()}
        out.update(_profiles(self, result))
        if "beta" in pr.outputs:
            y = pr.split(pr.observations())["beta"]
            out["sideslip"] = {
                "nrmse_baseline": nrmse(y, pr.split(base.prediction)["beta"]),
                "nrmse_final": nrmse(y, pr.split(fin.prediction)["beta"]),
                "validation_nrmse_final": val["final"]["validation"]["beta"],
            }
        return out


def contradictions(session: VehicleSession, fin: ChannelFit) -> list[dict]:
    """Refit the final structure with each declared parameter free; a 95 % interval that
    excludes the declared value is a contradiction."""
    d = session.data
    out = []
    for key, pname in (("steering_ratio", "ratio"), ("k2_m2", "k2"), ("a_m", "a")):
        if key not in d.declared:
            continue
        pr = VehicleProblem(d, session.problem.priors, free=(key,), noise=session.problem._noise)
        terms = pr.base_terms() + fin.terms[1:]
        start = {}
        for j, (i, n) in enumerate(fin.names):
            start[(i, n)] = float(fin.theta[j])
        f = fit_channel(pr, terms, noise=pr._noise, start=start)
        v = f.value(0, pname)
        lo, hi = f.ci95(0, pname)
        declared = d.declared[key]
        entry = {
            "parameter": key,
            "declared": declared,
            "identified": v,
            "ci95": [lo, hi],
            "contradicted": not lo <= declared <= hi
            and abs(v - declared) > CONTRA_REL * abs(declared),
        }
        if entry["contradicted"]:
            out.append(entry)
    return out


def _profiles(session: VehicleSession, result: LoopResult) -> dict:
    """Profile likelihood of the steering ratio (when not declared) on the final structure:
    the ratio held at five values from 10 to 30, everything else refitted."""
    d = session.data
    pr = session.problem
    fin = result.final[pr.channel]
    if d.ratio is not None:
        return {}

    def m2ll(f):
        n_all = sum(y.size for y in f.prediction)
        return n_all * np.log(f.rss / f.n)

    ref = m2ll(fin)
    rows = []
    base = fin.terms[0]
    for ratio in (10.0, 14.0, 18.0, 24.0, 30.0):
        ps = tuple(
            _p("ratio", ratio, ratio - 1e-9, ratio + 1e-9, (ratio,), "") if p.name == "ratio" else p
            for p in base.params
        )
        terms = (replace(base, params=ps),) + fin.terms[1:]
        start = {nm: float(fin.theta[j]) for j, nm in enumerate(fin.names) if nm != (0, "ratio")}
        start[(0, "ratio")] = ratio
        f = fit_channel(pr, terms, noise=fin.noise, start=start, propagate_fixed=False)
        rows.append((ratio, m2ll(f) - ref))
    return {"profiles": {"steering_ratio": _interval(rows)}}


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


def simulate(delta, v, fs, cf, cr, a, b, k2, sigma=0.0, n_sub=4):
    """The FORMER (pre-issue-#13) identification model, for the comparisons that measure
    the shared model against it (:mod:`._former_single_track`); the identification itself
    does not use it."""
    from ._former_single_track import simulate as former

    return former(delta, v, fs, cf, cr, a, b, k2, sigma, n_sub)
