"""Vehicle plant: yaw-roll single track, steering system and half-car ride, batch-first.

One implementation steps one car or thousands: the state is an array of shape (N, 20), the
input (N, 9), and a compiled kernel (numba) loops over cars. The physics lives in
:func:`derivatives`; everything else (RK4, the linearised model and its exact ZOH
discretisation) is derived from it.

Axes and signs (ISO 8855): x forward, y left, z up; yaw rate r positive to the left; roll
phi positive right side down (the body leans out of a left turn, phi > 0 for a_y > 0);
steering angles positive to the left. The ride part keeps the seed's pitch sign (nose up).

States (index: name, unit)::

     0 vy        lateral velocity at the CG, m/s
     1 r         yaw rate, rad/s
     2 phi       roll angle, rad
     3 p         roll rate, rad/s
     4 y         lateral offset from the lane centre, m
     5 psi       heading relative to the lane, rad
     6 alpha_f   relaxed front slip angle, rad
     7 alpha_r   relaxed rear slip angle, rad
     8 theta_sw  steering-wheel angle, rad
     9 omega_sw  steering-wheel rate, rad/s
    10 theta_p   pinion angle (= ratio * road-wheel angle), rad
    11 omega_p   pinion rate, rad/s
    12 z         body heave, m (up)
    13 theta     body pitch, rad (nose up)
    14 z_f       front wheel hop, m
    15 z_r       rear wheel hop, m
    16-19        rates of 12-15

Inputs::

    0 steer  steering-wheel rate (rad/s, angle mode) or driver torque (N m, torque mode)
    1 F_y    aero side force at the CG, N
    2 M_z    aero yawing moment about the CG, N m
    3 M_x    aero rolling moment about the CG, N m
    4 F_z    aero lift at the CG, N (up)
    5 M_y    aero pitching moment at the CG, N m (nose up, the ride model's sign)
    6 z_f0   road height under the front axle, m
    7 z_r0   road height under the rear axle, m
    8 kappa  lane curvature, 1/m (left +)

The aero inputs are loads at the CG: the environments move them there from the aero
reference point (``aerohandling.aero_models.coefficients.loads_about_cg``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from aerohandling.core.threads import use_parallel

from .linear import StateSpace
from .params import VehicleParams
from .ride import RideAeroCoupling

STATES = (
    "vy", "r", "phi", "p", "y", "psi", "alpha_f", "alpha_r", "theta_sw", "omega_sw",
    "theta_p", "omega_p", "z", "theta", "z_f", "z_r", "z_dot", "theta_dot", "z_f_dot", "z_r_dot",
)  # fmt: skip
INPUTS = ("steer", "F_y", "M_z", "M_x", "F_z", "M_y", "z_f0", "z_r0", "kappa")
OUTPUTS = (
    "a_y", "steering_torque", "torsion_bar_torque", "assist_torque", "delta", "F_yf", "F_yr",
    "F_zf", "F_zr", "beta", "y_dot",
)  # fmt: skip
N_X, N_U, N_Y = len(STATES), len(INPUTS), len(OUTPUTS)

VY, R, PHI, P, Y, PSI, AF, AR, TSW, WSW, TP, WP, Z, TH, ZF, ZR, DZ, DTH, DZF, DZR = range(N_X)
U_STEER, U_FY, U_MZ, U_MX, U_FZ, U_MY, U_ZF0, U_ZR0, U_KAPPA = range(N_U)
(O_AY, O_TSW, O_TTB, O_TASSIST, O_DELTA, O_FYF, O_FYR, O_FZF, O_FZR, O_BETA, O_YDOT) = range(N_Y)

# parameter vector layout (one row per car)
_P_NAMES = (
    "speed", "gravity", "mass", "a", "b", "ms_h", "ms_g_h", "h_roll", "k_phi", "c_phi",
    "k_phi_f", "c_phi_f", "k_phi_r", "c_phi_r", "t_f", "t_r", "h_rc_f", "h_rc_r",
    "eps_f", "eps_r", "minv00", "minv01", "minv02", "minv10", "minv11", "minv12", "minv20",
    "minv21", "minv22", "c_f", "c_r", "sigma", "mu", "mf_c", "mf_e", "c2", "fz_f0", "fz_r0",
    "nonlinear_tyres", "trail", "ratio", "j_sw", "c_sw", "fc_sw", "k_tb", "j_p", "c_p", "fc_p",
    "eps_w", "assist", "deadband", "torque_mode",
    # ride: 2x2 inverse body mass matrix incl. added mass, damping and stiffness incl. aero
    "rminv00", "rminv01", "rminv10", "rminv11", "kf", "kr", "cdf", "cdr", "mu_w", "kt",
    "lf", "lr", "ca00", "ca01", "ca10", "ca11", "ka00", "ka01", "ka10", "ka11",
)  # fmt: skip
PIDX = {name: i for i, name in enumerate(_P_NAMES)}
N_P = len(_P_NAMES)
(
    P_SPEED,
    P_G,
    P_MASS,
    P_A,
    P_B,
    P_MSH,
    P_MSGH,
    P_HROLL,
    P_KPHI,
    P_CPHI,
    P_KPHIF,
    P_CPHIF,
    P_KPHIR,
    P_CPHIR,
    P_TF,
    P_TR,
    P_HRCF,
    P_HRCR,
    P_EPSF,
    P_EPSR,
    P_MI00,
    P_MI01,
    P_MI02,
    P_MI10,
    P_MI11,
    P_MI12,
    P_MI20,
    P_MI21,
    P_MI22,
    P_CF,
    P_CR,
    P_SIGMA,
    P_MU,
    P_MFC,
    P_MFE,
    P_C2,
    P_FZF0,
    P_FZR0,
    P_NONLIN,
    P_TRAIL,
    P_RATIO,
    P_JSW,
    P_CSW,
    P_FCSW,
    P_KTB,
    P_JP,
    P_CP,
    P_FCP,
    P_EPSW,
    P_ASSIST,
    P_DEADBAND,
    P_TORQUE,
    P_RM00,
    P_RM01,
    P_RM10,
    P_RM11,
    P_KF,
    P_KR,
    P_CDF,
    P_CDR,
    P_MUW,
    P_KT,
    P_LF,
    P_LR,
    P_CA00,
    P_CA01,
    P_CA10,
    P_CA11,
    P_KA00,
    P_KA01,
    P_KA10,
    P_KA11,
) = range(N_P)

SteeringMode = Literal["angle", "torque"]
TyreModel = Literal["linear", "magic_formula"]


def assist_gain(params: VehicleParams, speed: float) -> float:
    """EPS assist ratio A(U) = A0 / (1 + (U / U_a)^2): assist torque = A * torsion-bar torque."""
    s = params.steering
    return s.assist_gain_standstill.value / (1.0 + (speed / s.assist_speed.value) ** 2)


def pack_parameters(
    params: VehicleParams,
    speed: float | None = None,
    steering_mode: SteeringMode = "angle",
    tyre_model: TyreModel = "magic_formula",
    ride_aero: RideAeroCoupling | None = None,
    linear: bool = False,
) -> np.ndarray:
    """Flatten a parameter set into the kernel's parameter row (shape (N_P,)).

    ``linear=True`` gives the linearised configuration: linear tyres, no Coulomb friction and
    no assist deadband (what the exact ZOH discretisation and the MPC use).
    """
    if steering_mode not in ("angle", "torque"):
        raise ValueError(f"steering_mode must be 'angle' or 'torque', got {steering_mode!r}")
    if tyre_model not in ("linear", "magic_formula"):
        raise ValueError(f"tyre_model must be 'linear' or 'magic_formula', got {tyre_model!r}")
    U = params.speed.value if speed is None else float(speed)
    if not (np.isfinite(U) and 1.0 <= U <= 80.0):
        raise ValueError(f"speed must be within [1, 80] m/s, got {speed!r}")
    c, ro, ty, st, rd = params.chassis, params.roll, params.tyres, params.steering, params.ride
    g = params.gravity.value
    m, ms = c.mass.value, c.sprung_mass.value
    a, b = c.cg_to_front_axle.value, c.cg_to_rear_axle.value
    L = a + b
    h_ra = (
        ro.roll_centre_height_front.value
        + (ro.roll_centre_height_rear.value - ro.roll_centre_height_front.value) * a / L
    )
    h = c.cg_height.value - h_ra  # roll arm of the sprung mass
    ix = c.roll_inertia.value + ms * h * h  # about the roll axis
    iz, ixz = c.yaw_inertia.value, c.yaw_roll_product.value
    mass_matrix = np.array([[m, 0.0, -ms * h], [0.0, iz, -ixz], [-ms * h, -ixz, ix]])
    minv = np.linalg.inv(mass_matrix)
    kphi, cphi, fs = ro.roll_stiffness.value, ro.roll_damping.value, ro.front_share.value
    aero = ride_aero or RideAeroCoupling()
    body_mass = np.diag([rd.sprung_mass.value, rd.pitch_inertia.value]) + aero.mass
    rminv = np.linalg.inv(body_mass)
    p = np.zeros(N_P)
    vals = {
        "speed": U, "gravity": g, "mass": m, "a": a, "b": b, "ms_h": ms * h, "ms_g_h": ms * g * h,
        "h_roll": h, "k_phi": kphi, "c_phi": cphi, "k_phi_f": fs * kphi, "c_phi_f": fs * cphi,
        "k_phi_r": (1 - fs) * kphi, "c_phi_r": (1 - fs) * cphi, "t_f": c.track_front.value,
        "t_r": c.track_rear.value, "h_rc_f": ro.roll_centre_height_front.value,
        "h_rc_r": ro.roll_centre_height_rear.value, "eps_f": ro.roll_steer_front.value,
        "eps_r": ro.roll_steer_rear.value,
        "c_f": ty.cornering_stiffness_front.value, "c_r": ty.cornering_stiffness_rear.value,
        "sigma": ty.relaxation_length.value, "mu": ty.friction_coefficient.value,
        "mf_c": ty.shape_factor.value, "mf_e": ty.curvature_factor.value,
        "c2": ty.load_sensitivity.value, "fz_f0": m * g * b / L, "fz_r0": m * g * a / L,
        "nonlinear_tyres": 0.0 if (linear or tyre_model == "linear") else 1.0,
        "trail": ty.pneumatic_trail.value + ty.caster_trail.value, "ratio": st.ratio.value,
        "j_sw": st.wheel_inertia.value, "c_sw": st.column_damping.value,
        "fc_sw": 0.0 if linear else st.column_friction.value,
        "k_tb": st.torsion_bar_stiffness.value, "j_p": st.lower_inertia.value,
        "c_p": st.lower_damping.value, "fc_p": 0.0 if linear else st.lower_friction.value,
        "eps_w": st.friction_velocity.value, "assist": assist_gain(params, U),
        "deadband": 0.0 if linear else st.assist_deadband.value,
        "torque_mode": 1.0 if steering_mode == "torque" else 0.0,
        "kf": rd.spring_front.value, "kr": rd.spring_rear.value, "cdf": rd.damper_front.value,
        "cdr": rd.damper_rear.value, "mu_w": rd.unsprung_mass.value, "kt": rd.tyre_stiffness.value,
        "lf": rd.cg_to_front_axle.value, "lr": rd.cg_to_rear_axle.value,
    }  # fmt: skip
    for k, v in vals.items():
        p[PIDX[k]] = v
    for i in range(3):
        for j in range(3):
            p[PIDX[f"minv{i}{j}"]] = minv[i, j]
    for i in range(2):
        for j in range(2):
            p[PIDX[f"rminv{i}{j}"]] = rminv[i, j]
            p[PIDX[f"ca{i}{j}"]] = aero.damping[i, j]
            p[PIDX[f"ka{i}{j}"]] = aero.stiffness[i, j]
    return p


# ---------------------------------------------------------------------------------------------
# Physics. Scalar code for one car; compiled; called by every integrator below.
# ---------------------------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def magic_formula(alpha: float, d: float, bb: float, cc: float, ee: float) -> float:
    """Pacejka's Magic Formula ``d sin(cc atan(B a - ee (B a - atan(B a))))``, B a = ``bb`` x
    ``alpha``: peak ``d``, shape ``cc``, curvature ``ee``, slope at zero slip ``bb cc d``.
    The one formula of the plant's tyres and the single track (``single_track.py``)."""
    ba = bb * alpha
    return d * np.sin(cc * np.arctan(ba - ee * (ba - np.arctan(ba))))


@numba.njit(cache=True, inline="always")
def _tyre_force(
    alpha: float, fz: float, c_nom: float, fz_nom: float, p: np.ndarray, kx: float
) -> float:
    """Lateral force of one tyre (N): Magic Formula with load-dependent cornering stiffness;
    ``kx`` from :func:`_held_terms`."""
    if fz <= 0.0:
        return 0.0
    # load sensitivity C(Fz) ~ sin(2 atan(Fz / (c2 Fz0))), written as 2x / (1 + x^2)
    c2 = p[P_C2]
    xr = fz / (c2 * fz_nom)
    c_alpha = c_nom * (xr / (1.0 + xr * xr)) * kx
    d = p[P_MU] * fz
    cc = p[P_MFC]
    bb = c_alpha / (cc * d)
    return magic_formula(alpha, d, bb, cc, p[P_MFE])


@numba.njit(cache=True, inline="always")
def _held_terms(u: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """The terms of :func:`derivatives` that depend on the parameters and the held input only,
    computed once per step instead of once per RK4 stage (the same operations, so the same
    bits): the load-sensitivity factor (1 + x1^2) / x1 with x1 = 1 / c2 (nonlinear tyres),
    and in angle mode the column friction at the commanded rate, N m."""
    kx = 0.0
    if p[P_NONLIN] > 0.5:
        x1 = 1.0 / p[P_C2]
        kx = (1.0 + x1 * x1) / x1
    fric = 0.0
    if not p[P_TORQUE] > 0.5:
        fric = p[P_FCSW] * np.tanh(u[U_STEER] / p[P_EPSW])
    return kx, fric


@numba.njit(cache=True)
def derivatives(x: np.ndarray, u: np.ndarray, p: np.ndarray, dx: np.ndarray, y: np.ndarray) -> None:
    """Time derivative ``dx`` (N_X,) and outputs ``y`` (N_Y,) of one car at state ``x``."""
    kx, fric = _held_terms(u, p)
    _derivatives(x, u, p, dx, y, kx, fric)


@numba.njit(cache=True)
def _derivatives(x, u, p, dx, y, kx, fric):
    """:func:`derivatives` with the :func:`_held_terms` given."""
    U = p[P_SPEED]
    vy, r, phi, pr = x[VY], x[R], x[PHI], x[P]
    ratio = p[P_RATIO]
    delta = x[TP] / ratio

    # kinematic slip angles and first-order relaxation (length sigma): sigma/U a' + a = a_kin
    a, b = p[P_A], p[P_B]
    alpha_f_kin = delta + p[P_EPSF] * phi - (vy + a * r) / U
    alpha_r_kin = p[P_EPSR] * phi - (vy - b * r) / U
    relax = U / p[P_SIGMA]
    dx[AF] = relax * (alpha_f_kin - x[AF])
    dx[AR] = relax * (alpha_r_kin - x[AR])

    # vertical axle loads: static + dynamic tyre deflection of the ride model (includes lift)
    kt = p[P_KT]
    fzf = p[P_FZF0] - 2.0 * kt * (x[ZF] - u[U_ZF0])
    fzr = p[P_FZR0] - 2.0 * kt * (x[ZR] - u[U_ZR0])

    fyf_lin = p[P_CF] * x[AF]
    fyr_lin = p[P_CR] * x[AR]
    if p[P_NONLIN] > 0.5:
        # lateral load transfer: elastic (roll) + geometric (roll centre, from the linear force)
        dfz_f = (p[P_KPHIF] * phi + p[P_CPHIF] * pr + p[P_HRCF] * fyf_lin) / p[P_TF]
        dfz_r = (p[P_KPHIR] * phi + p[P_CPHIR] * pr + p[P_HRCR] * fyr_lin) / p[P_TR]
        cfn, crn = 0.5 * p[P_CF], 0.5 * p[P_CR]
        fzf_n, fzr_n = 0.5 * p[P_FZF0], 0.5 * p[P_FZR0]
        fyf = _tyre_force(x[AF], 0.5 * fzf - dfz_f, cfn, fzf_n, p, kx) + _tyre_force(
            x[AF], 0.5 * fzf + dfz_f, cfn, fzf_n, p, kx
        )
        fyr = _tyre_force(x[AR], 0.5 * fzr - dfz_r, crn, fzr_n, p, kx) + _tyre_force(
            x[AR], 0.5 * fzr + dfz_r, crn, fzr_n, p, kx
        )
    else:
        fyf, fyr = fyf_lin, fyr_lin

    # steering: wheel -- torsion bar -- pinion/rack with EPS assist, friction and aligning moment
    eps_w = p[P_EPSW]
    t_tb = p[P_KTB] * (x[TSW] - x[TP])
    db = p[P_DEADBAND]
    t_boost = t_tb - db * np.tanh(t_tb / db) if db > 0.0 else t_tb
    t_assist = p[P_ASSIST] * t_boost
    t_align = p[P_TRAIL] * fyf / ratio
    t_fric_p = p[P_FCP] * np.tanh(x[WP] / eps_w)
    dx[TP] = x[WP]
    dx[WP] = (t_tb + t_assist - t_align - p[P_CP] * x[WP] - t_fric_p) / p[P_JP]
    if p[P_TORQUE] > 0.5:
        t_driver = u[U_STEER]
        t_col = p[P_CSW] * x[WSW] + p[P_FCSW] * np.tanh(x[WSW] / eps_w)
        dx[TSW] = x[WSW]
        dx[WSW] = (t_driver - t_tb - t_col) / p[P_JSW]
        t_felt = t_driver
    else:
        rate = u[U_STEER]
        dx[TSW] = rate
        dx[WSW] = 0.0
        t_felt = t_tb + p[P_CSW] * rate + fric

    # yaw-roll single track (constant U): M [vy', r', p'] = rhs
    fy_a, mz_a, mx_a = u[U_FY], u[U_MZ], u[U_MX]
    h = p[P_HROLL]
    rhs0 = fyf + fyr + fy_a - p[P_MASS] * U * r
    rhs1 = a * fyf - b * fyr + mz_a
    rhs2 = -p[P_KPHI] * phi - p[P_CPHI] * pr + p[P_MSGH] * phi + p[P_MSH] * U * r + mx_a - h * fy_a
    dvy = p[P_MI00] * rhs0 + p[P_MI01] * rhs1 + p[P_MI02] * rhs2
    dr = p[P_MI10] * rhs0 + p[P_MI11] * rhs1 + p[P_MI12] * rhs2
    dp = p[P_MI20] * rhs0 + p[P_MI21] * rhs1 + p[P_MI22] * rhs2
    dx[VY], dx[R], dx[PHI], dx[P] = dvy, dr, pr, dp

    # lane-frame kinematics
    psi = x[PSI]
    ydot = U * np.sin(psi) + vy * np.cos(psi)
    dx[Y] = ydot
    dx[PSI] = r - U * u[U_KAPPA]

    # half-car ride, seed Eqs. (1)-(4) with motion-induced aero -(M_a q'' + C_a q' + K_a q)
    lf, lr = p[P_LF], p[P_LR]
    z, th, zf, zr = x[Z], x[TH], x[ZF], x[ZR]
    zd, thd, zfd, zrd = x[DZ], x[DTH], x[DZF], x[DZR]
    sf = p[P_KF] * (z + lf * th - zf) + p[P_CDF] * (zd + lf * thd - zfd)
    sr = p[P_KR] * (z - lr * th - zr) + p[P_CDR] * (zd - lr * thd - zrd)
    qz = -2.0 * sf - 2.0 * sr + u[U_FZ] - (p[P_CA00] * zd + p[P_CA01] * thd)
    qz -= p[P_KA00] * z + p[P_KA01] * th
    qt = -2.0 * lf * sf + 2.0 * lr * sr + u[U_MY] - (p[P_CA10] * zd + p[P_CA11] * thd)
    qt -= p[P_KA10] * z + p[P_KA11] * th
    dx[Z], dx[TH], dx[ZF], dx[ZR] = zd, thd, zfd, zrd
    dx[DZ] = p[P_RM00] * qz + p[P_RM01] * qt
    dx[DTH] = p[P_RM10] * qz + p[P_RM11] * qt
    dx[DZF] = (sf - kt * (zf - u[U_ZF0])) / p[P_MUW]
    dx[DZR] = (sr - kt * (zr - u[U_ZR0])) / p[P_MUW]

    y[O_AY] = dvy + U * r
    y[O_TSW] = t_felt
    y[O_TTB] = t_tb
    y[O_TASSIST] = t_assist
    y[O_DELTA] = delta
    y[O_FYF] = fyf
    y[O_FYR] = fyr
    y[O_FZF] = fzf
    y[O_FZR] = fzr
    y[O_BETA] = vy / U
    y[O_YDOT] = ydot


@numba.njit(cache=True)
def _rk4_one(x, u, p, dt, n_sub, k1, k2, k3, k4, xt, yk):
    h = dt / n_sub
    if p[P_TORQUE] < 0.5:
        x[WSW] = u[U_STEER]  # angle mode: the wheel turns at the commanded rate
    kx, fric = _held_terms(u, p)
    for _ in range(n_sub):
        _derivatives(x, u, p, k1, yk, kx, fric)
        for i in range(N_X):
            xt[i] = x[i] + 0.5 * h * k1[i]
        _derivatives(xt, u, p, k2, yk, kx, fric)
        for i in range(N_X):
            xt[i] = x[i] + 0.5 * h * k2[i]
        _derivatives(xt, u, p, k3, yk, kx, fric)
        for i in range(N_X):
            xt[i] = x[i] + h * k3[i]
        _derivatives(xt, u, p, k4, yk, kx, fric)
        for i in range(N_X):
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return kx, fric


@numba.njit(cache=True)
def _rk4_range(X, Uin, P, dt, n_sub, Y, lo, hi):
    k1, k2, k3, k4 = np.empty(N_X), np.empty(N_X), np.empty(N_X), np.empty(N_X)
    xt = np.empty(N_X)
    for c in range(lo, hi):
        kx, fric = _rk4_one(X[c], Uin[c], P[c], dt, n_sub, k1, k2, k3, k4, xt, Y[c])
        _derivatives(X[c], Uin[c], P[c], k1, Y[c], kx, fric)


@numba.njit(cache=True)
def _step_rk4_serial(X, Uin, P, dt, n_sub, Y):
    _rk4_range(X, Uin, P, dt, n_sub, Y, 0, X.shape[0])


@numba.njit(cache=True, parallel=True)
def _step_rk4_parallel(X, Uin, P, dt, n_sub, Y):
    n = X.shape[0]
    chunks = parallel_chunks(n)
    for j in numba.prange(chunks):
        _rk4_range(X, Uin, P, dt, n_sub, Y, j * n // chunks, (j + 1) * n // chunks)


@numba.njit(cache=True)
def _zoh_one(x, u, ad, bd, cc, dd, y0, xn, y):
    for i in range(N_X):
        s = 0.0
        for j in range(N_X):
            s += ad[i, j] * x[j]
        for j in range(N_U):
            s += bd[i, j] * u[j]
        xn[i] = s
    for i in range(N_X):
        x[i] = xn[i]
    for i in range(N_Y):
        s = y0[i]
        for j in range(N_X):
            s += cc[i, j] * x[j]
        for j in range(N_U):
            s += dd[i, j] * u[j]
        y[i] = s


# Exact ZOH over a block of cars, the cars innermost: each car's sums keep the order of
# _zoh_one (LLVM vectorises across cars without reassociating, so each car's bits are the
# same) and skip exact-zero coefficients (257 of 899 entries are non-zero). Skipping is exact
# for finite states: a skipped term is 0 * x = +0.0 or -0.0, and an accumulator that starts at
# +0.0 is never -0.0 (a sum is -0.0 only when both terms are), so adding the term leaves it
# unchanged. An output row whose constant y0 is -0.0 keeps every term.
ZOH_BLOCK = 64  # cars per block (measured: 8: 164, 16: 109, 32: 86, 64: 74 ns per car)
ZOH_BLOCK_MIN = 8  # below this many cars the per-car kernel (the pattern costs ~1 us a call)
_ZR = 2 * N_X + N_U  # rows of the block scratch: old state, input, new state


@numba.njit(cache=True)
def zoh_pattern(ad, bd, cc, dd, y0):
    """The non-zero terms of the ZOH sums in _zoh_one's order: row pointers (N_X + N_Y + 1,),
    columns into the block scratch (old x, u, new x) and coefficients."""
    ptr = np.empty(N_X + N_Y + 1, np.int64)
    col = np.empty((N_X + N_Y) * (N_X + N_U), np.int64)
    val = np.empty((N_X + N_Y) * (N_X + N_U))
    k = 0
    for i in range(N_X):
        ptr[i] = k
        for j in range(N_X):
            if ad[i, j] != 0.0:
                col[k], val[k] = j, ad[i, j]
                k += 1
        for j in range(N_U):
            if bd[i, j] != 0.0:
                col[k], val[k] = N_X + j, bd[i, j]
                k += 1
    for i in range(N_Y):
        ptr[N_X + i] = k
        dense = np.signbit(y0[i])
        for j in range(N_X):
            if dense or cc[i, j] != 0.0:
                col[k], val[k] = N_X + N_U + j, cc[i, j]
                k += 1
        for j in range(N_U):
            if dense or dd[i, j] != 0.0:
                col[k], val[k] = N_X + j, dd[i, j]
                k += 1
    ptr[N_X + N_Y] = k
    return ptr, col, val


@numba.njit(cache=True)
def zoh_scratch():
    """Scratch of one :func:`zoh_block` caller: (block rows, acc)."""
    return np.empty((_ZR, ZOH_BLOCK)), np.empty(ZOH_BLOCK)


@numba.njit(cache=True)
def zoh_block(X, Uin, lo, hi, ptr, col, val, y0, Y, Z, acc):
    """Exact-ZOH step of cars lo..hi-1 (hi - lo <= ZOH_BLOCK), bitwise _zoh_one per car."""
    nb = hi - lo
    for b in range(nb):
        for j in range(N_X):
            Z[j, b] = X[lo + b, j]
        for j in range(N_U):
            Z[N_X + j, b] = Uin[lo + b, j]
    for i in range(N_X + N_Y):
        s0 = 0.0 if i < N_X else y0[i - N_X]
        for b in range(nb):
            acc[b] = s0
        for k in range(ptr[i], ptr[i + 1]):
            v = val[k]
            zr = Z[col[k]]
            for b in range(nb):
                acc[b] += v * zr[b]
        if i < N_X:
            for b in range(nb):
                Z[N_X + N_U + i, b] = acc[b]
        else:
            for b in range(nb):
                Y[lo + b, i - N_X] = acc[b]
    for b in range(nb):
        for j in range(N_X):
            X[lo + b, j] = Z[N_X + N_U + j, b]


@numba.njit(cache=True)
def _zoh_range(X, Uin, lo, hi, ad, bd, cc, dd, y0, Y, ptr, col, val):
    if hi - lo < ZOH_BLOCK_MIN:
        xn = np.empty(N_X)
        for c in range(lo, hi):
            _zoh_one(X[c], Uin[c], ad, bd, cc, dd, y0, xn, Y[c])
        return
    Z, acc = zoh_scratch()
    for b0 in range(lo, hi, ZOH_BLOCK):
        zoh_block(X, Uin, b0, min(b0 + ZOH_BLOCK, hi), ptr, col, val, y0, Y, Z, acc)


@numba.njit(cache=True)
def _step_zoh_serial(X, Uin, ad, bd, cc, dd, y0, Y):
    ptr, col, val = zoh_pattern(ad, bd, cc, dd, y0)
    _zoh_range(X, Uin, 0, X.shape[0], ad, bd, cc, dd, y0, Y, ptr, col, val)


@numba.njit(cache=True)
def parallel_chunks(n):
    """Contiguous runs of cars a parallel kernel hands out (numba's static schedule gives each
    thread a contiguous range of them): whole ZOH blocks, at least 2 runs. (A kernel that asks
    numba.get_num_threads() cannot be cached.)"""
    return min(n, max(2, (n + ZOH_BLOCK - 1) // ZOH_BLOCK))


@numba.njit(cache=True, parallel=True)
def _step_zoh_parallel(X, Uin, ad, bd, cc, dd, y0, Y):
    n = X.shape[0]
    ptr, col, val = zoh_pattern(ad, bd, cc, dd, y0)
    chunks = parallel_chunks(n)
    for j in numba.prange(chunks):
        lo, hi = j * n // chunks, (j + 1) * n // chunks
        _zoh_range(X, Uin, lo, hi, ad, bd, cc, dd, y0, Y, ptr, col, val)


@numba.njit(cache=True)
def _eval_batch(X, Uin, P, DX, Y):
    for c in range(X.shape[0]):
        derivatives(X[c], Uin[c], P[c], DX[c], Y[c])


# ---------------------------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------------------------


def evaluate(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives and outputs of a batch: x (N, N_X), u (N, N_U), p (N, N_P) or (N_P,)."""
    x2, u2 = np.atleast_2d(np.asarray(x, float)), np.atleast_2d(np.asarray(u, float))
    p2 = np.ascontiguousarray(np.broadcast_to(p, (x2.shape[0], N_P)), dtype=float)
    dx, y = np.empty_like(x2), np.empty((x2.shape[0], N_Y))
    _eval_batch(np.ascontiguousarray(x2), np.ascontiguousarray(u2), p2, dx, y)
    return dx, y


def linearize(
    p: np.ndarray, x0: np.ndarray | None = None, u0: np.ndarray | None = None, eps: float = 1e-6
) -> StateSpace:
    """Jacobians of :func:`derivatives` at (x0, u0) by central differences, as a StateSpace.

    The model is affine in states and inputs for a linear parameter row (see
    :func:`pack_parameters`), apart from the lane heading trigonometry, so the matrices are
    exact to rounding there (second-order error ~eps^2 elsewhere).
    """
    x0 = np.zeros(N_X) if x0 is None else np.asarray(x0, float)
    u0 = np.zeros(N_U) if u0 is None else np.asarray(u0, float)
    n = N_X + N_U
    pert = np.zeros((2 * n, n))
    for j in range(n):
        pert[2 * j, j] = eps
        pert[2 * j + 1, j] = -eps
    base = np.concatenate([x0, u0])
    z = base + pert
    xs = z[:, :N_X].copy()
    if p[P_TORQUE] < 0.5:
        xs[:, WSW] = z[:, N_X + U_STEER]  # as the integrator does in angle mode
    dx, y = evaluate(xs, z[:, N_X:], p)
    J = (dx[0::2] - dx[1::2]).T / (2 * eps)
    H = (y[0::2] - y[1::2]).T / (2 * eps)
    A, B = J[:, :N_X], J[:, N_X:]
    C, D = H[:, :N_X], H[:, N_X:]
    if p[P_TORQUE] < 0.5:
        # omega_sw is not a dynamic state in angle mode: it equals the input
        A[:, WSW] = 0.0
        C[:, WSW] = 0.0
    return StateSpace(A, B, C, D, STATES, INPUTS, OUTPUTS)


@dataclass
class PlantOptions:
    """How the plant is built and integrated."""

    speed: float | None = None  # m/s; None takes the parameter file's speed
    steering_mode: SteeringMode = "angle"
    tyre_model: TyreModel = "magic_formula"
    integrator: Literal["auto", "rk4", "zoh"] = "auto"
    substeps: int = 2  # RK4 sub-steps per control step
    dt: float = 0.01  # control step, s
    # None: the parallel kernel where aerohandling.core.threads.use_parallel(N, light) says so
    # (light: the exact-ZOH linear plant)
    parallel: bool | None = None


class VehiclePlant:
    """Batched vehicle plant: ``step(u)`` advances N cars by one control step ``dt``.

    ``integrator='zoh'`` uses the exact discretisation of the linearised model (linear tyres,
    no friction, no deadband); ``'rk4'`` the full nonlinear model with fixed-step RK4 and
    ``substeps`` sub-steps (stable with the ~13 Hz wheel hop at 100 Hz); ``'auto'`` picks ZOH
    for a linear tyre model and RK4 otherwise.
    """

    def __init__(
        self,
        params: VehicleParams,
        n: int = 1,
        options: PlantOptions | None = None,
        ride_aero: RideAeroCoupling | None = None,
    ) -> None:
        o = options or PlantOptions()
        if n < 1:
            raise ValueError(f"number of cars n must be >= 1, got {n}")
        if not (o.dt > 0 and np.isfinite(o.dt)):
            raise ValueError(f"dt must be a positive finite time step in s, got {o.dt}")
        if o.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {o.substeps}")
        if o.integrator not in ("auto", "rk4", "zoh"):
            raise ValueError(f"integrator must be 'auto', 'rk4' or 'zoh', got {o.integrator!r}")
        self.params, self.options, self.n = params, o, n
        self.integrator = o.integrator
        if self.integrator == "auto":
            self.integrator = "zoh" if o.tyre_model == "linear" else "rk4"
        linear = self.integrator == "zoh"
        row = pack_parameters(params, o.speed, o.steering_mode, o.tyre_model, ride_aero, linear)
        self.speed = row[P_SPEED]
        self.p = np.ascontiguousarray(np.tile(row, (n, 1)))
        self.x = np.zeros((n, N_X))
        self.y = np.zeros((n, N_Y))
        self._u0 = np.zeros((n, N_U))
        if linear:
            self.linear_model = linearize(row)
            ad, bd = self.linear_model.discretize(o.dt)
            # outputs are affine: y = C x + D u + y0 (static axle loads)
            _, y0 = evaluate(np.zeros((1, N_X)), np.zeros((1, N_U)), row)
            self._zoh = (ad, bd, self.linear_model.C.copy(), self.linear_model.D.copy(), y0[0])
        parallel = o.parallel if o.parallel is not None else use_parallel(n, light=linear)
        self._parallel = bool(parallel) and numba.config.NUMBA_NUM_THREADS > 1
        self.reset()

    def reset(self, x0: np.ndarray | None = None) -> np.ndarray:
        """Set the state (default: straight running at rest in the lane); returns the state."""
        self.x[:] = 0.0 if x0 is None else np.broadcast_to(np.asarray(x0, float), self.x.shape)
        self._check_finite(self.x, "initial state")
        _, y = evaluate(self.x, self._u0, self.p)
        self.y[:] = y
        return self.x

    @staticmethod
    def _check_finite(a: np.ndarray, what: str) -> None:
        if not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))[0]
            names = INPUTS if what == "input" else STATES
            raise ValueError(
                f"non-finite {what}: car {bad[0]}, '{names[bad[1]]}' = {a[tuple(bad)]}"
            )

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one step with inputs ``u`` (N, N_U) held constant; returns the outputs
        (N, N_Y) at the new state. Raises ValueError on NaN or infinite inputs."""
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (self.n, N_U):
            raise ValueError(f"input must have shape ({self.n}, {N_U}), got {u.shape}")
        self._check_finite(u, "input")
        if self.integrator == "zoh":
            ad, bd, cc, dd, y0 = self._zoh
            if self.options.steering_mode == "angle":
                self.x[:, WSW] = u[:, U_STEER]
            fn = _step_zoh_parallel if self._parallel else _step_zoh_serial
            fn(self.x, u, ad, bd, cc, dd, y0, self.y)
        else:
            fn = _step_rk4_parallel if self._parallel else _step_rk4_serial
            fn(self.x, u, self.p, self.options.dt, self.options.substeps, self.y)
        if not np.isfinite(self.x).all():
            self._check_finite(self.x, "state (the integration diverged)")
        return self.y

    def zero_input(self) -> np.ndarray:
        return np.zeros((self.n, N_U))
