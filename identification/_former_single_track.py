"""The identification's single-track model BEFORE issue #13 (inputs linear between samples,
the state v_y/v dropping the -beta v'/v term), kept verbatim ONLY as a comparison reference
for tests/test_single_track.py and benchmarks/bench_single_track.py, which measure the
shared model against it. Nothing in the identification simulates with it: every simulation
goes through :func:`~.vehicle_plant.simulate_vehicle` (the shared vehicle/single_track.py).
Delete together with those two comparisons."""

from __future__ import annotations

import numba
import numpy as np

import aerohandling.core.numba_setup  # noqa: F401  (cache dir before the kernel below)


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
