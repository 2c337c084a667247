"""Handling figures: closed-form single-track results and the same figures from the plant.

Closed forms (linear two-DOF single track, constant speed U, road-wheel angle delta):

- understeer gradient  K = m/L (b/C_f - a/C_r)                      [rad per m/s^2]
- characteristic speed v_ch = sqrt(L / K)                           [m/s], K > 0
- yaw-rate gain        r/delta = U / (L + K U^2)                    [1/s]
- lateral-acc. gain    a_y/delta = U^2 / (L + K U^2)                [m/s^2/rad]
- yaw mode: eigenvalues of [[-(Cf+Cr)/(mU), -(aCf-bCr)/(mU) - U],
                             [-(aCf-bCr)/(Iz U), -(a^2Cf+b^2Cr)/(Iz U)]]
- roll gradient        phi/a_y = m_s h / (K_phi - m_s g h)          [rad per m/s^2]
- steering torque gradient (quasi-static, no friction or deadband):
  T/a_y = (t_p + t_c) m b/L / (i_s (1 + A(U)))                      [N m per m/s^2]
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .params import VehicleParams
from .plant import (
    INPUTS,
    N_X,
    OUTPUTS,
    PSI,
    STATES,
    TSW,
    WSW,
    Y,
    assist_gain,
    linearize,
    pack_parameters,
)
from .ride import HalfCar


@dataclass(frozen=True)
class HandlingFigures:
    """Linear handling figures at one speed (SI; angles in rad unless the name says deg)."""

    speed: float
    understeer_gradient: float  # rad/(m/s^2)
    understeer_gradient_deg_per_g: float
    characteristic_speed: float  # m/s
    yaw_rate_gain: float  # r / road-wheel angle, 1/s
    lateral_acceleration_gain: float  # a_y / road-wheel angle, m/s^2/rad
    yaw_frequency_hz: float
    yaw_damping: float
    roll_gradient_deg_per_g: float
    torque_gradient_nm_per_g: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def closed_form(params: VehicleParams, speed: float | None = None) -> HandlingFigures:
    """The closed-form two-DOF single-track figures (see module docstring)."""
    c, t, ro, st = params.chassis, params.tyres, params.roll, params.steering
    U = params.speed.value if speed is None else float(speed)
    g = params.gravity.value
    m, iz = c.mass.value, c.yaw_inertia.value
    a, b = c.cg_to_front_axle.value, c.cg_to_rear_axle.value
    L = a + b
    cf, cr = t.cornering_stiffness_front.value, t.cornering_stiffness_rear.value
    K = m / L * (b / cf - a / cr)
    A2 = np.array(
        [
            [-(cf + cr) / (m * U), -(a * cf - b * cr) / (m * U) - U],
            [-(a * cf - b * cr) / (iz * U), -(a * a * cf + b * b * cr) / (iz * U)],
        ]
    )
    lam = np.linalg.eigvals(A2)
    lam = lam[np.argmax(lam.imag)]
    h_ra = (
        ro.roll_centre_height_front.value
        + (ro.roll_centre_height_rear.value - ro.roll_centre_height_front.value) * a / L
    )
    h = c.cg_height.value - h_ra
    ms = c.sprung_mass.value
    roll_grad = ms * h / (ro.roll_stiffness.value - ms * g * h)
    trail = t.pneumatic_trail.value + t.caster_trail.value
    torque_grad = trail * m * b / L / (st.ratio.value * (1.0 + assist_gain(params, U)))
    return HandlingFigures(
        speed=U,
        understeer_gradient=K,
        understeer_gradient_deg_per_g=float(np.degrees(K * g)),
        characteristic_speed=float(np.sqrt(L / K)) if K > 0 else float("inf"),
        yaw_rate_gain=U / (L + K * U * U),
        lateral_acceleration_gain=U * U / (L + K * U * U),
        yaw_frequency_hz=float(abs(lam) / (2 * np.pi)),
        yaw_damping=float(-lam.real / abs(lam)),
        roll_gradient_deg_per_g=float(np.degrees(roll_grad * g)),
        torque_gradient_nm_per_g=torque_grad * g,
    )


@dataclass(frozen=True)
class SteadyCornering:
    """Steady state of the linearised plant for a held steering-wheel angle."""

    steering_wheel_angle: float  # rad
    road_wheel_angle: float  # rad (after steering compliance)
    yaw_rate: float  # rad/s
    lateral_acceleration: float  # m/s^2
    roll_angle: float  # rad
    steering_torque: float  # N m
    sideslip: float  # rad


def steady_cornering(
    params: VehicleParams, steering_wheel_angle: float, speed: float | None = None
) -> SteadyCornering:
    """Solve the plant's linearised equations for a constant steering-wheel angle.

    The lane states (y, psi) and the steering-wheel angle itself are integrators and are
    removed; everything else settles. Friction and deadband are off (linear parameter row).
    """
    p = pack_parameters(params, speed, "angle", "linear", linear=True)
    ss = linearize(p)
    keep = [i for i in range(N_X) if i not in (Y, PSI, TSW, WSW)]
    A = ss.A[np.ix_(keep, keep)]
    x = np.zeros(N_X)
    x[TSW] = steering_wheel_angle
    x[keep] = np.linalg.solve(A, -ss.A[keep, TSW] * steering_wheel_angle)
    y = ss.C @ x
    out = dict(zip(OUTPUTS, y, strict=True))
    st = dict(zip(STATES, x, strict=True))
    return SteadyCornering(
        steering_wheel_angle=steering_wheel_angle,
        road_wheel_angle=out["delta"],
        yaw_rate=st["r"],
        lateral_acceleration=out["a_y"],
        roll_angle=st["phi"],
        steering_torque=out["steering_torque"],
        sideslip=out["beta"],
    )


def plant_figures(params: VehicleParams, speed: float | None = None) -> dict[str, float]:
    """Handling figures computed from the plant itself (linearised about straight running)."""
    U = params.speed.value if speed is None else float(speed)
    g = params.gravity.value
    swa = 0.01
    sc = steady_cornering(params, swa, U)
    ss = linearize(pack_parameters(params, U, "angle", "linear", linear=True))
    modes = ss.modes()
    yaw = min(
        (m for m in modes if m.dominant_state in ("vy", "r") and m.frequency_hz > 0.1),
        key=lambda m: abs(m.frequency_hz - 1.3),
    )
    roll = [m for m in modes if m.dominant_state in ("phi", "p") and m.frequency_hz > 0.1]
    ride = HalfCar(params.ride).natural_frequencies()
    k_us = (params.wheelbase * sc.yaw_rate / U - sc.road_wheel_angle) / -sc.lateral_acceleration
    return {
        "speed_mps": U,
        "yaw_rate_gain_per_swa": sc.yaw_rate / swa,  # 1/s
        "lateral_acceleration_gain_g_per_100deg_swa": sc.lateral_acceleration
        / g
        / np.degrees(swa)
        * 100,
        "understeer_gradient_deg_per_g": float(np.degrees(k_us * g)),
        "roll_gradient_deg_per_g": float(np.degrees(sc.roll_angle / sc.lateral_acceleration * g)),
        "torque_gradient_nm_per_g": sc.steering_torque / sc.lateral_acceleration * g,
        "sideslip_gradient_deg_per_g": float(np.degrees(sc.sideslip / sc.lateral_acceleration * g)),
        "yaw_mode_hz": yaw.frequency_hz,
        "yaw_mode_damping": yaw.damping_ratio,
        "roll_mode_hz": roll[0].frequency_hz if roll else float("nan"),
        "roll_mode_damping": roll[0].damping_ratio if roll else float("nan"),
        "ride_heave_pitch_hz": (float(ride[0]), float(ride[1])),
        "wheel_hop_hz": (float(ride[2]), float(ride[3])),
    }


__all__ = [
    "INPUTS",
    "HandlingFigures",
    "SteadyCornering",
    "closed_form",
    "plant_figures",
    "steady_cornering",
]
