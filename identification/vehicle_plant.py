"""The one place where the vehicle identification simulates its plant.

:func:`simulate_vehicle` takes a :class:`PlantParams` (per unit mass single track with the
effects as options) and a run's logged inputs at the rate they were sampled, and returns the
outputs at the same instants. It calls the project's shared model
``aerohandling.vehicle.single_track.simulate`` (the env's single track, with the input held
as sampled, ``hold="zoh"``) when that module is installed; otherwise a local kernel with the
same equations (:func:`_kernel`) -- the switch is this one function.

Physics (ISO 8855, per unit mass; docs/physics.md for the shared model)::

    delta   = backlash(delta_sw, play) / i_s                  road-wheel angle
    alpha_f = delta - beta - a r / v,   alpha_r = -beta + b r / v   (kinematic slips)
    alpha_i' = v / sigma (alpha_i,kin - alpha_i)               (relaxation, sigma > 0)
    F_i     = MF(alpha_i; c_i(v), D_i = mu_i g l_i / L)        (linear c_i alpha_i if mu inf)
    c_f(v)  = c_f (1 + s_f (v - V_REF)),  c_r(v) = c_r (1 + s_r (v - V_REF))
    beta'   = (F_f + F_r) / v - r - g sin(bank) / v
    r'      = (a F_f - b F_r) / k^2
    ay      = F_f + F_r      (specific force: what an accelerometer reads)

Bank: positive when the road surface rises to the left; gravity then pulls the car to the
right (-g sin(bank) per unit mass on the body), the accelerometer reads tyre forces only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

import aerohandling.core.numba_setup  # noqa: F401  (cache dir before the kernels below)

V_REF = 20.0  # m/s, reference speed of the cornering-stiffness speed slopes [est]: mid road speed
G = 9.80665
MF_C = 1.3  # Magic Formula shape factor (same meaning as Tyres.shape_factor) [est]: car tyre
MF_E = -0.5  # Magic Formula curvature [est]: typical passenger-car value


@dataclass(frozen=True)
class PlantParams:
    """Per unit mass single track with the identification's vehicle-level effects."""

    wheelbase: float
    a: float
    k2: float
    steering_ratio: float
    cf: float
    cr: float
    relaxation_length: float = 0.0
    mu_f: float = math.inf
    mu_r: float = math.inf
    cf_speed_slope: float = 0.0
    cr_speed_slope: float = 0.0
    steering_play: float = 0.0

    @property
    def b(self) -> float:
        return self.wheelbase - self.a


def _shared():
    try:
        from aerohandling.vehicle import single_track
    except ImportError:
        return None
    return single_track


HOLDS = ("linear", "zoh")


def simulate_vehicle(
    p: PlantParams,
    delta_sw: np.ndarray,
    v: np.ndarray,
    fs: float,
    bank: float = 0.0,
    hold: str = "linear",
) -> dict[str, np.ndarray]:
    """``{"r", "ay", "beta", "delta"}`` at the sample instants for the steering-wheel angle
    ``delta_sw`` (rad) and speed ``v`` (m/s) sampled at ``fs``.

    ``hold``: how the input runs between its samples. ``"linear"`` (default): the log
    samples a continuous signal (a steering wheel, a speed), reconstructed linearly between
    samples (error O(h^2)); ``"zoh"``: each sample held over its interval (a simulator's or a
    controller's output, constant between updates). Measured on a log sampled at 100 Hz from
    a 1 kHz simulation of a smooth steering input: ZOH fakes a 4 ms input delay and a 12 ms ay
    lag (dBIC -56 and -44, tests/test_identification_vehicle.py), linear fits to noise level.
    """
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")
    st = _shared()
    if st is not None and hasattr(st, "SingleTrackParams"):
        sp = st.SingleTrackParams(
            wheelbase=p.wheelbase,
            a=p.a,
            k2=p.k2,
            steering_ratio=p.steering_ratio,
            cf=p.cf,
            cr=p.cr,
            relaxation_length=p.relaxation_length,
            mu_f=p.mu_f,
            mu_r=p.mu_r,
            mf_c=MF_C,
            mf_e=MF_E,
            gravity=G,
            cf_speed_slope=p.cf_speed_slope,
            cr_speed_slope=p.cr_speed_slope,
            steering_play=p.steering_play,
        )
        res = st.simulate(sp, delta_sw, v, fs, bank=bank, hold=hold)
        return {"r": res.r, "ay": res.ay, "beta": res.beta, "delta": res.delta}
    return _local(p, delta_sw, v, fs, bank, hold == "linear")


def _local(p: PlantParams, delta_sw, v, fs, bank, linear=True):
    dsw = np.ascontiguousarray(delta_sw, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    vmax, vmin = float(np.max(v)), max(float(np.min(v)), 1.0)
    rate = 1.2 * (p.cf + p.cr) / vmin + (vmax / p.relaxation_length if p.relaxation_length else 0)
    n_sub = max(1, int(np.ceil(rate / fs)))
    n = dsw.size
    out = np.empty((4, n))
    _kernel(
        dsw, v, 1.0 / fs, n_sub, p.cf, p.cr, p.a, p.b, p.k2, p.steering_ratio,
        p.relaxation_length, p.mu_f, p.mu_r, p.cf_speed_slope, p.cr_speed_slope,
        p.steering_play, float(bank), linear, out,
    )  # fmt: skip
    return {"r": out[1], "ay": out[2], "beta": out[0], "delta": out[3]}


@numba.njit(cache=True, inline="always")
def _force(alpha, c, d):  # pragma: no cover
    if not (d < 1e300):
        return c * alpha
    bb = c / (MF_C * d)
    ba = bb * alpha
    return d * np.sin(MF_C * np.arctan(ba - MF_E * (ba - np.arctan(ba))))


@numba.njit(cache=True)
def _kernel(
    dsw, v, dt, n_sub, cf, cr, a, b, k2, ratio, sigma, mu_f, mu_r, sf, sr, play, bank, linear,
    out,
):  # pragma: no cover
    """RK4 with the input held over each sample interval (``linear`` False) or linear
    between samples (the play acts on the samples, then interpolated); starts from the
    linear steady state of the first sample (exact without saturation)."""
    n = dsw.size
    L = a + b
    df = mu_f * G * b / L
    dr = mu_r * G * a / L
    gs = G * np.sin(bank)
    # backlash state (steering-wheel angle seen by the rack)
    half = 0.5 * play
    pos = dsw[0]
    v0 = max(v[0], 1.0)
    cfv = cf * (1 + sf * (v0 - V_REF))
    crv = cr * (1 + sr * (v0 - V_REF))
    d0 = pos / ratio
    a11 = -(cfv + crv) / v0
    a12 = (crv * b - cfv * a) / v0**2 - 1.0
    a21 = (crv * b - cfv * a) / k2
    a22 = -(cfv * a * a + crv * b * b) / (k2 * v0)
    b1 = cfv / v0 * d0 - gs / v0
    b2 = cfv * a / k2 * d0
    det = a11 * a22 - a12 * a21
    beta = -(b1 * a22 - a12 * b2) / det
    r = -(a11 * b2 - a21 * b1) / det
    x = np.empty(4)
    x[0] = beta
    x[1] = r
    x[2] = d0 - beta - a * r / v0
    x[3] = -beta + b * r / v0
    h = dt / n_sub
    k = np.empty((4, 4))
    xt = np.empty(4)
    for i in range(n):
        if dsw[i] > pos + half:
            pos = dsw[i] - half
        elif dsw[i] < pos - half:
            pos = dsw[i] + half
        d = pos / ratio
        vv = max(v[i], 1.0)
        d1, v1 = d, vv
        if linear and i < n - 1:
            nxt = pos
            if dsw[i + 1] > pos + half:
                nxt = dsw[i + 1] - half
            elif dsw[i + 1] < pos - half:
                nxt = dsw[i + 1] + half
            d1 = nxt / ratio
            v1 = max(v[i + 1], 1.0)
        cfv = cf * (1 + sf * (vv - V_REF))
        crv = cr * (1 + sr * (vv - V_REF))
        if sigma > 0:
            af, ar = x[2], x[3]
        else:
            af = d - x[0] - a * x[1] / vv
            ar = -x[0] + b * x[1] / vv
        out[0, i] = x[0]
        out[1, i] = x[1]
        out[2, i] = _force(af, cfv, df) + _force(ar, crv, dr)
        out[3, i] = d
        if i == n - 1:
            break
        for s_ in range(n_sub):
            for st in range(4):
                tau = (s_ + (0.0 if st == 0 else (0.5 if st < 3 else 1.0))) / n_sub
                dd = d + tau * (d1 - d)
                vt = vv + tau * (v1 - vv)
                cfv = cf * (1 + sf * (vt - V_REF))
                crv = cr * (1 + sr * (vt - V_REF))
                for j in range(4):
                    if st == 0:
                        xt[j] = x[j]
                    elif st < 3:
                        xt[j] = x[j] + 0.5 * h * k[st - 1, j]
                    else:
                        xt[j] = x[j] + h * k[2, j]
                afk = dd - xt[0] - a * xt[1] / vt
                ark = -xt[0] + b * xt[1] / vt
                if sigma > 0:
                    fa = _force(xt[2], cfv, df)
                    fr = _force(xt[3], crv, dr)
                    k[st, 2] = vt / sigma * (afk - xt[2])
                    k[st, 3] = vt / sigma * (ark - xt[3])
                else:
                    fa = _force(afk, cfv, df)
                    fr = _force(ark, crv, dr)
                    k[st, 2] = 0.0
                    k[st, 3] = 0.0
                k[st, 0] = (fa + fr - gs) / vt - xt[1]
                k[st, 1] = (a * fa - b * fr) / k2
            for j in range(4):
                x[j] += h / 6.0 * (k[0, j] + 2 * k[1, j] + 2 * k[2, j] + k[3, j])
