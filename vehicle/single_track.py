"""The project's single-track model per unit mass, with effects as options.

One model for the identification (``aerohandling.identification``) and for whatever an
identified vehicle is compared with: the same tyre formula as the env plant
(:func:`aerohandling.vehicle.plant.magic_formula`), parameters built from the same
:class:`~aerohandling.vehicle.params.VehicleParams` (:meth:`SingleTrackParams.from_vehicle`),
and an identified set written back as a vehicle file (:func:`vehicle_yaml`).

Equations (ISO 8855: x forward, y left, z up; yaw rate r, steering angles and sideslip left
positive; speed v = v_x > 0 from the log, floored at ``V_MIN``). States: lateral velocity
v_y = v beta at the CG and yaw rate r; with a relaxation length sigma > 0 also the relaxed
axle slip angles; with steering play the rack-side steering-wheel angle theta_e::

    theta_e = backlash(delta_sw; band w)         (w = 0: theta_e = delta_sw)
    delta   = theta_e / i_s                      road-wheel angle
    alpha_f,kin = delta - (v_y + a r) / v,   alpha_r,kin = -(v_y - b r) / v
    sigma > 0:  alpha' = v / sigma (alpha_kin - alpha),   else alpha = alpha_kin
    F_f = Y(alpha_f; c_f(v), mu_f, g cos(bank) b / L)
    F_r = Y(alpha_r; c_r(v), mu_r, g cos(bank) a / L)
    v_y' = F_f + F_r - g sin(bank) - v r
    r'   = (a F_f - b F_r) / k^2                 (k^2 = I_z / m)
    a_y  = F_f + F_r                             (what an accelerometer reads)

Tyres: Y(alpha; c, mu, f_z) = c alpha when mu = inf (the linear single track, the same
operations as with no saturation at all), else the Magic Formula
D sin(C atan(B alpha - E (B alpha - atan(B alpha)))) with D = mu f_z (f_z the static axle load
per unit mass), B = c / (C D), so that the slope at zero slip is exactly c. C = ``mf_c``,
E = ``mf_e``. Speed-dependent understeer: c(v) = c (1 + s (v - SPEED_REF)), floored at
``C_FLOOR`` c.

Road bank (crossfall) ``bank`` > 0: the road surface rises to the LEFT (the car rolls with the
road by +bank, right side down, the ISO roll sign). Gravity then has the body-lateral
component -g sin(bank) per unit mass (it pulls the car to the right, down the slope). The
accelerometer measures specific force (force minus gravity, over mass): the tyre forces only,
a_y = F_f + F_r. Driving straight (r = 0) on a bank needs F_f + F_r = g sin(bank) > 0: a steady
left steer, and the accelerometer reads +g sin(bank) while the car does not turn.

Steering play (on-centre friction / hysteresis): a backlash of full width w (rad at the steering
wheel) between delta_sw and the rack: theta_e follows delta_sw only when |delta_sw - theta_e|
would exceed w / 2, so a steering input inside the band moves nothing and a slow sine gives a
hysteresis loop of width w in delta_sw.

Inputs are samples at ``fs``; ``hold="zoh"`` holds each sample over its interval (a logged
signal), ``"linear"`` interpolates between samples (with play: the backlash of the samples,
interpolated). Integration: RK4 with ``n_sub`` sub-steps per sample, chosen so that h x (the
fastest rate: the linear 2x2 spectral radius at the lowest speed and stiffest axle, plus
v_max / sigma) <= ``STEP_RATE``. Lateral velocity is the state (not beta), so a speed change
leaves v_y continuous: v_y' = F_y - v r holds whatever v_x' is (the identification's former
model integrated beta' = F_y / v - r, which drops -beta v' / v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numba
import numpy as np

import aerohandling.core.numba_setup  # noqa: F401  (cache dir before the kernels below)

from .linear import StateSpace
from .params import VehicleParams
from .plant import magic_formula

SPEED_REF = 20.0  # m/s, reference speed of the speed-dependent cornering stiffness
V_MIN = 1.0  # m/s, speed floor of the slip-angle kinematics (as the former identification model)
C_FLOOR = 0.05  # c(v) >= C_FLOOR c: a steep speed slope cannot make an axle stiffness negative
STEP_RATE = 0.5  # h x fastest rate per RK4 sub-step (RK4 is stable to 2.78; at 1 the error
#   reaches ~2e-3 of the ay rms for a rough input at 10 m/s, 20 Hz; at 0.5 it stays <= ~1e-4)
NEWTON_ITER = 40  # steady-state solver iterations (linear: exact after the first)
STEADY_STEPS = 16  # continuation steps of the saturating steady state
_INF = math.inf


@dataclass(frozen=True)
class SingleTrackParams:
    """Per unit mass single track. SI, ISO 8855."""

    wheelbase: float  # L, m
    a: float  # CG to front axle, m (b = L - a)
    k2: float  # Iz / m, m^2
    steering_ratio: float  # steering-wheel / road-wheel angle
    cf: float  # front axle cornering stiffness / mass, m/s^2/rad
    cr: float  # rear
    relaxation_length: float = 0.0  # sigma, m; 0 = no slip-angle lag
    mu_f: float = math.inf  # peak friction of the front axle (saturation off when inf)
    mu_r: float = math.inf
    mf_c: float = 1.3  # Magic Formula shape C (Tyres.shape_factor) [est]: typical lateral
    mf_e: float = -0.5  # curvature E (Tyres.curvature_factor) [est]: gentle peak (hatchback)
    gravity: float = 9.80665
    cf_speed_slope: float = 0.0  # c_f(v) = c_f (1 + s (v - SPEED_REF)), 1/(m/s)
    cr_speed_slope: float = 0.0
    steering_play: float = 0.0  # backlash band, full width, rad at the steering wheel

    def __post_init__(self) -> None:
        def bad(name: str, rule: str) -> ValueError:
            return ValueError(
                f"SingleTrackParams.{name} must be {rule}, got {getattr(self, name)!r}"
            )

        for name in fields(self):
            val = getattr(self, name.name)
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise bad(name.name, "a number")
            if math.isnan(val):
                raise bad(name.name, "a number (not NaN)")
        for name in ("wheelbase", "k2", "steering_ratio", "cf", "cr", "gravity"):
            if not (0 < getattr(self, name) < _INF):
                raise bad(name, "finite and > 0")
        if not 0 < self.a < self.wheelbase:
            raise bad("a", f"between 0 and the wheelbase {self.wheelbase} m")
        for name in ("relaxation_length", "steering_play"):
            if not (0 <= getattr(self, name) < _INF):
                raise bad(name, "finite and >= 0")
        for name in ("mu_f", "mu_r"):
            if not getattr(self, name) > 0:
                raise bad(name, "> 0 (inf: no saturation)")
        if not 0 < self.mf_c < 2:
            raise bad("mf_c", "in (0, 2) (Magic Formula shape C)")
        if not (-10 <= self.mf_e <= 1):
            raise bad("mf_e", "in [-10, 1] (Magic Formula curvature E)")
        for name in ("cf_speed_slope", "cr_speed_slope"):
            if not abs(getattr(self, name)) < _INF:
                raise bad(name, "finite")

    @property
    def b(self) -> float:
        return self.wheelbase - self.a

    def stiffness(self, v: float | None = None) -> tuple[float, float]:
        """(c_f, c_r)(v) per unit mass, m/s^2/rad (v None: at SPEED_REF, i.e. cf, cr)."""
        if v is None:
            return self.cf, self.cr
        cf = self.cf * max(1.0 + self.cf_speed_slope * (v - SPEED_REF), C_FLOOR)
        cr = self.cr * max(1.0 + self.cr_speed_slope * (v - SPEED_REF), C_FLOOR)
        return cf, cr

    def understeer_gradient(self, v: float | None = None) -> float:
        """K_us = (b / c_f - a / c_r) / L in rad/(m/s^2) (per unit mass stiffnesses): steady
        delta = L / R + K_us a_y (linear tyres; c at speed ``v`` when given)."""
        cf, cr = self.stiffness(v)
        return (self.b / cf - self.a / cr) / self.wheelbase

    def steady_yaw_gain(self, v: float) -> float:
        """Linear steady r / delta (road-wheel angle) = v / (L + K_us v^2), 1/s."""
        return v / (self.wheelbase + self.understeer_gradient(v) * v * v)

    @classmethod
    def from_vehicle(
        cls, vp: VehicleParams, *, saturation: bool = True, relaxation: bool = True
    ) -> SingleTrackParams:
        """The single track of a vehicle file: axle cornering stiffness / mass, a, L,
        k^2 = I_z / m, steering ratio, gravity; with ``saturation`` the tyres' friction
        coefficient (both axles), Magic Formula C and E, else mu = inf; with ``relaxation``
        the relaxation length, else 0. The plant's roll, steering compliance, load transfer
        and load sensitivity have no counterpart here."""
        c, ty = vp.chassis, vp.tyres
        m = c.mass.value
        mu = ty.friction_coefficient.value if saturation else math.inf
        return cls(
            wheelbase=vp.wheelbase,
            a=c.cg_to_front_axle.value,
            k2=c.yaw_inertia.value / m,
            steering_ratio=vp.steering.ratio.value,
            cf=ty.cornering_stiffness_front.value / m,
            cr=ty.cornering_stiffness_rear.value / m,
            relaxation_length=ty.relaxation_length.value if relaxation else 0.0,
            mu_f=mu,
            mu_r=mu,
            mf_c=ty.shape_factor.value,
            mf_e=ty.curvature_factor.value,
            gravity=vp.gravity.value,
        )

    def _row(self) -> np.ndarray:
        return np.array(
            [
                self.a, self.b, self.k2, self.steering_ratio, self.cf, self.cr,
                self.relaxation_length, self.mu_f, self.mu_r, self.mf_c, self.mf_e,
                self.gravity, self.cf_speed_slope, self.cr_speed_slope, SPEED_REF,
                self.steering_play,
            ]
        )  # fmt: skip


@dataclass
class SingleTrackResponse:
    """Outputs at the input samples (arrays of the input length); sample i is the state at
    t_i with the input of sample i."""

    r: np.ndarray  # yaw rate, rad/s
    ay: np.ndarray  # specific force per unit mass = tyre forces / m (accelerometer), m/s^2
    beta: np.ndarray  # sideslip v_y / v at the CG, rad (small angle; a logged atan(vy/vx)
    #   is tan^-1 of it: 0.3 % apart at 0.1 rad)
    delta: np.ndarray  # road-wheel angle (after the play), rad
    alpha_f: np.ndarray  # front slip angle generating the force (relaxed when sigma > 0), rad
    alpha_r: np.ndarray  # rear, rad
    fyf: np.ndarray  # front axle force per unit mass, m/s^2
    fyr: np.ndarray  # rear, m/s^2
    x_end: np.ndarray = field(default_factory=lambda: np.zeros(5))  # state after the last sample
    # (beta, r, alpha_f, alpha_r, theta_e): x0 of a continuation
    n_sub: int = 1  # RK4 sub-steps per sample used
    steady_start: bool = True  # False: x0 None and the first sample has no steady state


# --------------------------------------------------------------------------------- kernels
# row layout of SingleTrackParams._row
_A, _B, _K2, _RATIO, _CF, _CR, _SIG, _MUF, _MUR, _MFC, _MFE, _G, _SF, _SR, _VREF, _PLAY = range(16)


@numba.njit(cache=True, inline="always")
def _axle(alpha, c, mu, fz, mfc, mfe):  # pragma: no cover
    """Axle force per unit mass and its slope dF/dalpha."""
    if not mu < np.inf:
        return c * alpha, c
    d = mu * fz
    bb = c / (mfc * d)
    f = magic_formula(alpha, d, bb, mfc, mfe)
    ba = bb * alpha
    phi = ba - mfe * (ba - np.arctan(ba))
    dphi = bb - mfe * (bb - bb / (1.0 + ba * ba))
    return f, d * np.cos(mfc * np.arctan(phi)) * mfc / (1.0 + phi * phi) * dphi


@numba.njit(cache=True, inline="always")
def _force(alpha, c, mu, fz, mfc, mfe):  # pragma: no cover
    """Axle force per unit mass: linear when mu = inf, else the Magic Formula."""
    if not mu < np.inf:
        return c * alpha
    d = mu * fz
    return magic_formula(alpha, d, c / (mfc * d), mfc, mfe)


@numba.njit(cache=True, inline="always")
def _stiff(c, s, v, vref):  # pragma: no cover
    k = 1.0 + s * (v - vref)
    return c * (k if k > C_FLOOR else C_FLOOR)


@numba.njit(cache=True)
def _newton(p, de, v, gsb, fzf, fzr, cf, cr, vy, r):  # pragma: no cover
    """Newton on the steady-state equations from (vy, r): (vy, r, converged, det of the
    Jacobian at the solution)."""
    a, b = p[_A], p[_B]
    det = 0.0
    for _ in range(NEWTON_ITER):
        af = de - (vy + a * r) / v
        ar = -(vy - b * r) / v
        ff, df = _axle(af, cf, p[_MUF], fzf, p[_MFC], p[_MFE])
        fr, dr = _axle(ar, cr, p[_MUR], fzr, p[_MFC], p[_MFE])
        e1 = ff + fr - gsb - v * r
        e2 = a * ff - b * fr
        # d/d(vy, r) of (e1, e2)
        j11 = -(df + dr) / v
        j12 = (-a * df + b * dr) / v - v
        j21 = (-a * df + b * dr) / v
        j22 = (-a * a * df - b * b * dr) / v
        det = j11 * j22 - j12 * j21
        if det == 0.0 or not np.isfinite(det):
            return vy, r, False, det
        dvy = (e1 * j22 - j12 * e2) / det
        drr = (j11 * e2 - j21 * e1) / det
        vy -= dvy
        r -= drr
        if not (np.isfinite(vy) and np.isfinite(r)):
            return vy, r, False, det
        if abs(dvy) <= 1e-13 * (1.0 + abs(vy)) and abs(drr) <= 1e-13 * (1.0 + abs(r)):
            return vy, r, True, det
    return vy, r, False, det


@numba.njit(cache=True)
def _steady(p, de, v, sb, cb):  # pragma: no cover
    """Steady (v_y, r) at road-wheel angle de, speed v, bank sin/cos: (vy, r, converged).

    Linear tyres: one Newton step from rest (exact). Saturating tyres: continuation from the
    straight-ahead state in STEADY_STEPS steps of steer and bank, Newton at each from the last,
    so the solution stays on the branch that grows from the linear one; past its fold (the
    steady demand beyond what the axles give: the Jacobian's determinant changes sign) or
    where Newton fails, the last steady state reached is returned, with converged False."""
    a, b = p[_A], p[_B]
    L = a + b
    g = p[_G]
    cf = _stiff(p[_CF], p[_SF], v, p[_VREF])
    cr = _stiff(p[_CR], p[_SR], v, p[_VREF])
    fzf, fzr = g * cb * b / L, g * cb * a / L
    if not (p[_MUF] < np.inf or p[_MUR] < np.inf):
        vy, r, ok, _ = _newton(p, de, v, g * sb, fzf, fzr, cf, cr, 0.0, 0.0)
        if not ok:
            return 0.0, 0.0, False
        return vy, r, True
    vy, r = 0.0, 0.0
    s0 = 0.0
    for k in range(1, STEADY_STEPS + 1):
        lam = k / STEADY_STEPS
        vy1, r1, ok, det = _newton(p, lam * de, v, lam * g * sb, fzf, fzr, cf, cr, vy, r)
        if k == 1:
            s0 = det
        if not ok or det * s0 <= 0.0:
            return vy, r, False
        vy, r = vy1, r1
    return vy, r, True


@numba.njit(cache=True, inline="always")
def _rhs(p, vy, r, af_s, ar_s, de, v, cf, cr, gsb, fzf, fzr, relax, out):  # pragma: no cover
    """Derivatives into out[0:4] at road-wheel angle de, speed v, stiffnesses c(v), bank
    force g sin(bank) and axle loads per mass; returns (ff, fr, af, ar): the forces and the
    slip angles that make them."""
    a, b = p[_A], p[_B]
    akf = de - (vy + a * r) / v
    akr = -(vy - b * r) / v
    if relax:
        af, ar = af_s, ar_s
        w = v / p[_SIG]
        out[2] = w * (akf - af_s)
        out[3] = w * (akr - ar_s)
    else:
        af, ar = akf, akr
        out[2] = 0.0
        out[3] = 0.0
    ff = _force(af, cf, p[_MUF], fzf, p[_MFC], p[_MFE])
    fr = _force(ar, cr, p[_MUR], fzr, p[_MFC], p[_MFE])
    out[0] = ff + fr - gsb - v * r
    out[1] = (a * ff - b * fr) / p[_K2]
    return ff, fr, af, ar


@numba.njit(cache=True)
def _substeps(p, v, dt):  # pragma: no cover
    """RK4 sub-steps per sample: h x fastest rate <= STEP_RATE."""
    vmin, vmax = np.inf, 0.0
    for i in range(v.size):
        vv = max(v[i], V_MIN)
        vmin = min(vmin, vv)
        vmax = max(vmax, vv)
    a, b, k2 = p[_A], p[_B], p[_K2]
    cf = max(_stiff(p[_CF], p[_SF], vmin, p[_VREF]), _stiff(p[_CF], p[_SF], vmax, p[_VREF]))
    cr = max(_stiff(p[_CR], p[_SR], vmin, p[_VREF]), _stiff(p[_CR], p[_SR], vmax, p[_VREF]))
    v = vmin
    a11 = -(cf + cr) / v
    a12 = (b * cr - a * cf) / (v * v) - 1.0  # beta form: the eigenvalues are those of v_y form
    a21 = (b * cr - a * cf) / k2
    a22 = -(a * a * cf + b * b * cr) / (k2 * v)
    tr = a11 + a22
    det = a11 * a22 - a12 * a21
    disc = tr * tr / 4.0 - det
    if disc >= 0.0:
        rate = abs(tr / 2.0) + np.sqrt(disc)
    else:
        rate = np.sqrt(det)  # |lambda| of the complex pair
    if p[_SIG] > 0.0:
        rate += vmax / p[_SIG]  # the sum: the max misses the 1e-4 bound with relaxation
    return max(1, int(np.ceil(rate * dt / STEP_RATE)))


@numba.njit(cache=True)
def _simulate(p, dsw, v, bank, dt, n_sub, linear_hold, x0, has_x0, out, x_end):  # pragma: no cover
    """RK4 of the single track. out rows: r, ay, beta, delta, alpha_f, alpha_r, fyf, fyr.
    Returns True if the start is a (solved) steady state or x0 was given."""
    n = dsw.size
    ratio = p[_RATIO]
    relax = p[_SIG] > 0.0
    half = 0.5 * p[_PLAY]
    # rack-side steering-wheel angle after the backlash, per sample
    th = np.empty(n)
    te = x0[4] if has_x0 else dsw[0]
    for i in range(n):
        if half > 0.0:
            if dsw[i] - te > half:
                te = dsw[i] - half
            elif dsw[i] - te < -half:
                te = dsw[i] + half
        else:
            te = dsw[i]
        th[i] = te
    sbk = np.sin(bank)
    cbk = np.cos(bank)
    x = np.empty(4)
    v0 = max(v[0], V_MIN)
    ok = True
    if has_x0:
        x[0] = x0[0] * v0
        x[1] = x0[1]
        x[2] = x0[2]
        x[3] = x0[3]
    else:
        vy, r, ok = _steady(p, th[0] / ratio, v0, sbk[0], cbk[0])
        x[0] = vy
        x[1] = r
        x[2] = th[0] / ratio - (vy + p[_A] * r) / v0
        x[3] = -(vy - p[_B] * r) / v0
    h = dt / n_sub
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    xt = np.empty(4)
    g = p[_G]
    shf, shr = g * p[_B] / (p[_A] + p[_B]), g * p[_A] / (p[_A] + p[_B])  # static axle loads / m
    cfs, crs, vref = p[_CF], p[_CR], p[_VREF]
    sf, sr = p[_SF], p[_SR]
    for i in range(n):
        vv = max(v[i], V_MIN)
        de = th[i] / ratio
        cf, cr = _stiff(cfs, sf, vv, vref), _stiff(crs, sr, vv, vref)
        gsb, fzf, fzr = g * sbk[i], shf * cbk[i], shr * cbk[i]
        ff, fr, af, ar = _rhs(p, x[0], x[1], x[2], x[3], de, vv, cf, cr, gsb, fzf, fzr, relax, k1)
        out[0, i] = x[1]
        out[1, i] = ff + fr
        out[2, i] = x[0] / vv
        out[3, i] = de
        out[4, i] = af
        out[5, i] = ar
        out[6, i] = ff
        out[7, i] = fr
        if i == n - 1:
            break
        if linear_hold:
            d0, d1 = de, th[i + 1] / ratio
            u0, u1 = vv, max(v[i + 1], V_MIN)
            s0, s1 = sbk[i], sbk[i + 1]  # sin and cos of the bank interpolated
            c0, c1 = cbk[i], cbk[i + 1]
        for s in range(n_sub):
            for stage in range(4):
                if stage == 0:
                    if s == 0:
                        continue  # k1 of the first sub-step: the output evaluation above
                    tau = s / n_sub
                    for j in range(4):
                        xt[j] = x[j]
                    kk = k1
                elif stage == 1:
                    tau = (s + 0.5) / n_sub
                    for j in range(4):
                        xt[j] = x[j] + 0.5 * h * k1[j]
                    kk = k2
                elif stage == 2:
                    tau = (s + 0.5) / n_sub
                    for j in range(4):
                        xt[j] = x[j] + 0.5 * h * k2[j]
                    kk = k3
                else:
                    tau = (s + 1.0) / n_sub
                    for j in range(4):
                        xt[j] = x[j] + h * k3[j]
                    kk = k4
                if linear_hold:
                    dd = d0 + tau * (d1 - d0)
                    vt = u0 + tau * (u1 - u0)
                    ct = c0 + tau * (c1 - c0)
                    _rhs(p, xt[0], xt[1], xt[2], xt[3], dd, vt, _stiff(cfs, sf, vt, vref),
                         _stiff(crs, sr, vt, vref), g * (s0 + tau * (s1 - s0)), shf * ct,
                         shr * ct, relax, kk)  # fmt: skip
                else:
                    _rhs(p, xt[0], xt[1], xt[2], xt[3], de, vv, cf, cr, gsb, fzf, fzr, relax, kk)
            for j in range(4):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    vl = max(v[n - 1], V_MIN)
    x_end[0] = x[0] / vl
    x_end[1] = x[1]
    if relax:
        x_end[2] = x[2]
        x_end[3] = x[3]
    else:
        x_end[2] = out[4, n - 1]
        x_end[3] = out[5, n - 1]
    x_end[4] = th[n - 1]
    return ok


def _samples(x, n: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have the shape of delta_sw ({n},), "
                         f"got {arr.shape}")  # fmt: skip
    return np.ascontiguousarray(arr)


def simulate(
    p: SingleTrackParams,
    delta_sw,
    v,
    fs: float,
    *,
    bank=0.0,
    x0=None,
    hold: str = "zoh",
    substeps: int | None = None,
) -> SingleTrackResponse:
    """Response of the single track to the steering-wheel angle ``delta_sw`` (rad, left +)
    and the speed ``v`` (m/s, scalar or per sample), both sampled at ``fs`` (Hz).

    ``bank``: road crossfall (rad, scalar or per sample; > 0: the road rises to the left,
    gravity pulls to the right, see the module text). ``x0``: initial state (beta, r) or
    (beta, r, alpha_f, alpha_r) or (beta, r, alpha_f, alpha_r, theta_e) (theta_e: the rack-side
    steering-wheel angle inside the play band; default delta_sw[0], the band centred; the slip
    angles only matter with relaxation); None: the steady state of the first sample (solved
    with saturation and bank by continuation from straight ahead; where the first sample has
    none, e.g. a steady demand beyond the tyres' peak, the last steady state on the way is
    kept and ``steady_start`` is False). ``hold``: "zoh" (inputs held over each sample
    interval) or "linear". ``substeps``: RK4 sub-steps per sample (None: h x fastest rate <=
    STEP_RATE).
    """
    dsw = np.ascontiguousarray(delta_sw, dtype=np.float64)
    if dsw.ndim != 1 or dsw.size < 1:
        raise ValueError(f"delta_sw must be a 1-d array of samples, got shape {dsw.shape}")
    n = dsw.size
    vv = _samples(v, n, "v")
    bk = _samples(bank, n, "bank")
    for name, arr in (("delta_sw", dsw), ("v", vv), ("bank", bk)):
        if not np.isfinite(arr).all():
            i = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise ValueError(f"{name} must be finite: sample {i} is {float(arr[i])}")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive sample rate in Hz, got {fs!r}")
    if hold not in ("zoh", "linear"):
        raise ValueError(f"hold must be 'zoh' or 'linear', got {hold!r}")
    row = p._row()
    xin = np.zeros(5)
    if x0 is not None:
        x0a = np.asarray(x0, dtype=np.float64).ravel()
        if x0a.size not in (2, 4, 5):
            raise ValueError(
                "x0 must be (beta, r), (beta, r, alpha_f, alpha_r) or "
                f"(beta, r, alpha_f, alpha_r, theta_e), got {x0a.size} values"
            )
        xin[: x0a.size] = x0a
        v0 = max(vv[0], V_MIN)
        if x0a.size < 4:  # kinematic slip angles of the given state
            xin[2] = dsw[0] / p.steering_ratio - (xin[0] * v0 + p.a * xin[1]) / v0
            xin[3] = -(xin[0] * v0 - p.b * xin[1]) / v0
        if x0a.size < 5:
            xin[4] = dsw[0]
    dt = 1.0 / fs
    if substeps is None:
        n_sub = int(_substeps(row, vv, dt))
    else:
        n_sub = int(substeps)
        if n_sub < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps!r}")
    out = np.empty((8, n))
    x_end = np.empty(5)
    ok = _simulate(row, dsw, vv, bk, dt, n_sub, hold == "linear", xin, x0 is not None, out, x_end)
    return SingleTrackResponse(
        out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], x_end, n_sub, bool(ok)
    )


def steady_state(
    p: SingleTrackParams, delta_sw: float, v: float, bank: float = 0.0
) -> tuple[float, float, bool]:
    """Steady (beta, r) at a held steering-wheel angle (no play), speed and bank, solved with
    saturation; (beta, r, converged)."""
    v = max(float(v), V_MIN)
    vy, r, ok = _steady(p._row(), delta_sw / p.steering_ratio, v, math.sin(bank), math.cos(bank))
    return vy / v, r, bool(ok)


def linear_state_space(p: SingleTrackParams, v: float) -> StateSpace:
    """The linear single track at constant speed ``v`` (tyres at zero slip: stiffness c(v);
    no play): states (beta, r) or with relaxation (beta, r, alpha_f, alpha_r); inputs
    (delta_sw, bank) (bank linearised: sin(bank) ~ bank); outputs (r, ay, beta)."""
    v = max(float(v), V_MIN)
    cf, cr = p.stiffness(v)
    a, b, k2, i_s, g = p.a, p.b, p.k2, p.steering_ratio, p.gravity
    # slip angles in (beta, r, dsw): alpha_f = dsw/i_s - beta - a r / v, alpha_r = -beta + b r/v
    kf = np.array([-1.0, -a / v, 1.0 / i_s])
    kr = np.array([-1.0, b / v, 0.0])
    if p.relaxation_length <= 0:
        ff, fr = cf * kf, cr * kr  # force rows over (beta, r, dsw)
        A = np.array(
            [
                [(ff[0] + fr[0]) / v, (ff[1] + fr[1]) / v - 1.0],
                [(a * ff[0] - b * fr[0]) / k2, (a * ff[1] - b * fr[1]) / k2],
            ]
        )
        B = np.array([[(ff[2] + fr[2]) / v, -g / v], [(a * ff[2] - b * fr[2]) / k2, 0.0]])
        C = np.array([[0.0, 1.0], [ff[0] + fr[0], ff[1] + fr[1]], [1.0, 0.0]])
        D = np.array([[0.0, 0.0], [ff[2] + fr[2], 0.0], [0.0, 0.0]])
        states = ("beta", "r")
    else:
        w = v / p.relaxation_length
        A = np.zeros((4, 4))
        A[0, 1] = -1.0
        A[0, 2], A[0, 3] = cf / v, cr / v
        A[1, 2], A[1, 3] = a * cf / k2, -b * cr / k2
        A[2, :2] = w * kf[:2]
        A[2, 2] = -w
        A[3, :2] = w * kr[:2]
        A[3, 3] = -w
        B = np.zeros((4, 2))
        B[0, 1] = -g / v
        B[2, 0] = w * kf[2]
        C = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, cf, cr], [1.0, 0.0, 0.0, 0.0]])
        D = np.zeros((3, 2))
        states = ("beta", "r", "alpha_f", "alpha_r")
    return StateSpace(A, B, C, D, states, ("delta_sw", "bank"), ("r", "ay", "beta"))


__all__ = [
    "C_FLOOR", "SPEED_REF", "STEP_RATE", "V_MIN", "SingleTrackParams", "SingleTrackResponse",
    "linear_state_space", "simulate", "steady_state",
]  # fmt: skip
