"""Plant demo: a steering-wheel step at 120 km/h and the handling figures of the vehicle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle.analysis import closed_form, plant_figures, steady_cornering
from aerohandling.vehicle.plant import O_AY, O_DELTA, O_TSW, PHI, TSW, U_STEER, R


@dataclass(frozen=True)
class DemoResult:
    time: np.ndarray  # s
    steering_wheel_angle: np.ndarray  # rad
    yaw_rate: np.ndarray  # rad/s
    lateral_acceleration: np.ndarray  # m/s^2
    roll_angle: np.ndarray  # rad
    steering_torque: np.ndarray  # N m
    road_wheel_angle: np.ndarray  # rad
    figures: dict[str, float]


MAX_DURATION = 3600.0  # s: a demo, not a campaign
MAX_STEP = np.radians(720.0)  # two turns of the wheel, beyond any lock


def check_demo(duration: float, step_angle: float, step_time: float = 1.0, ramp: float = 0.1):
    """ValueError naming the option unless the step is finite, non-zero and within two turns,
    and the run lasts from the step's end plus the 1 s the final values average over, to
    :data:`MAX_DURATION` (s)."""
    shortest = step_time + ramp + 1.0
    if not (math.isfinite(duration) and shortest <= duration <= MAX_DURATION):
        raise ValueError(
            f"--duration must be within [{shortest:g}, {MAX_DURATION:g}] s (the step at "
            f"{step_time:g} s, then 1 s to settle), got {duration:g}"
        )
    if not (math.isfinite(step_angle) and 0 < abs(step_angle) <= MAX_STEP):
        raise ValueError(
            f"--step-deg must be non-zero and within +-{np.degrees(MAX_STEP):g} deg, got "
            f"{np.degrees(step_angle):g}"
        )


def run_demo(
    vehicle: str = "hatchback_c_segment",
    speed: float | None = None,
    duration: float = 10.0,
    step_angle: float = np.radians(2.0),
    step_time: float = 1.0,
    ramp: float = 0.1,
    dt: float = 0.01,
) -> DemoResult:
    """Simulate the nonlinear plant through a ramped steering-wheel step (rad) of
    ``step_angle`` at ``step_time`` (s), ramped over ``ramp`` (s), for ``duration`` (s)."""
    check_demo(duration, step_angle, step_time, ramp)
    params = load_vehicle(vehicle)
    plant = VehiclePlant(params, 1, PlantOptions(speed=speed, dt=dt))
    U = plant.speed
    n = int(round(duration / dt))
    u = plant.zero_input()
    log = np.zeros((n + 1, 6))
    t = np.arange(n + 1) * dt
    y = plant.y
    for k in range(n + 1):
        log[k] = (
            plant.x[0, TSW],
            plant.x[0, R],
            y[0, O_AY],
            plant.x[0, PHI],
            y[0, O_TSW],
            y[0, O_DELTA],
        )
        if k == n:
            break
        tk = t[k]
        u[0, U_STEER] = step_angle / ramp if step_time <= tk < step_time + ramp - 1e-12 else 0.0
        y = plant.step(u)
    cf = closed_form(params, U)
    pf = plant_figures(params, U)
    sc = steady_cornering(params, step_angle, U)
    settle = t > duration - 1.0
    r_ss = float(log[settle, 1].mean())
    after = t >= step_time
    r90 = np.argmax(log[after, 1] >= 0.9 * r_ss)
    figs = {
        "speed_kmh": U * 3.6,
        "closed_form_understeer_deg_per_g": cf.understeer_gradient_deg_per_g,
        "plant_understeer_deg_per_g": pf["understeer_gradient_deg_per_g"],
        "characteristic_speed_kmh": cf.characteristic_speed * 3.6,
        "closed_form_yaw_rate_gain_per_rwa": cf.yaw_rate_gain,
        "plant_yaw_rate_gain_per_swa": pf["yaw_rate_gain_per_swa"],
        "lateral_gain_g_per_100deg_swa": pf["lateral_acceleration_gain_g_per_100deg_swa"],
        "yaw_mode_2dof_hz": cf.yaw_frequency_hz,
        "yaw_mode_2dof_damping": cf.yaw_damping,
        "yaw_mode_plant_hz": pf["yaw_mode_hz"],
        "yaw_mode_plant_damping": pf["yaw_mode_damping"],
        "roll_mode_hz": pf["roll_mode_hz"],
        "roll_gradient_deg_per_g": pf["roll_gradient_deg_per_g"],
        "torque_gradient_nm_per_g": pf["torque_gradient_nm_per_g"],
        "ride_heave_hz": pf["ride_heave_pitch_hz"][0],
        "ride_pitch_hz": pf["ride_heave_pitch_hz"][1],
        "wheel_hop_hz": pf["wheel_hop_hz"][0],
        "step_yaw_rate_final_deg_s": np.degrees(r_ss),
        "step_yaw_rate_linear_prediction_deg_s": np.degrees(sc.yaw_rate),
        "step_yaw_rate_peak_deg_s": np.degrees(log[:, 1].max()),
        "step_yaw_rate_overshoot_pct": 100 * (log[:, 1].max() / r_ss - 1),
        "step_yaw_rate_t90_s": float(t[after][r90] - step_time),
        "step_lateral_acceleration_final_g": float(log[settle, 2].mean() / 9.80665),
        "step_roll_angle_final_deg": float(np.degrees(log[settle, 3].mean())),
        "step_steering_torque_final_nm": float(log[settle, 4].mean()),
    }
    return DemoResult(t, log[:, 0], log[:, 1], log[:, 2], log[:, 3], log[:, 4], log[:, 5], figs)


_LABELS = {
    "speed_kmh": ("speed", "km/h"),
    "closed_form_understeer_deg_per_g": ("understeer gradient, closed form", "deg/g"),
    "plant_understeer_deg_per_g": ("understeer gradient, plant", "deg/g"),
    "characteristic_speed_kmh": ("characteristic speed", "km/h"),
    "closed_form_yaw_rate_gain_per_rwa": ("yaw-rate gain r/delta (road wheel), closed form", "1/s"),
    "plant_yaw_rate_gain_per_swa": ("yaw-rate gain r/SWA, plant (with compliance)", "1/s"),
    "lateral_gain_g_per_100deg_swa": ("lateral-acceleration gain", "g/100 deg SWA"),
    "yaw_mode_2dof_hz": ("yaw mode, 2-DOF analytic", "Hz"),
    "yaw_mode_2dof_damping": ("yaw mode damping, 2-DOF analytic", "-"),
    "yaw_mode_plant_hz": ("yaw mode, plant (roll, relaxation, steering)", "Hz"),
    "yaw_mode_plant_damping": ("yaw mode damping, plant", "-"),
    "roll_mode_hz": ("roll mode", "Hz"),
    "roll_gradient_deg_per_g": ("roll gradient", "deg/g"),
    "torque_gradient_nm_per_g": ("steering-torque gradient (quasi-static)", "N m/g"),
    "ride_heave_hz": ("ride: heave mode", "Hz"),
    "ride_pitch_hz": ("ride: pitch mode", "Hz"),
    "wheel_hop_hz": ("wheel hop", "Hz"),
    "step_yaw_rate_final_deg_s": ("step: final yaw rate (nonlinear sim)", "deg/s"),
    "step_yaw_rate_linear_prediction_deg_s": ("step: linear steady-state prediction", "deg/s"),
    "step_yaw_rate_peak_deg_s": ("step: peak yaw rate", "deg/s"),
    "step_yaw_rate_overshoot_pct": ("step: yaw-rate overshoot", "%"),
    "step_yaw_rate_t90_s": ("step: yaw-rate 90 % rise time", "s"),
    "step_lateral_acceleration_final_g": ("step: lateral acceleration", "g"),
    "step_roll_angle_final_deg": ("step: roll angle", "deg"),
    "step_steering_torque_final_nm": ("step: steering-wheel torque", "N m"),
}


def format_figures(figs: dict[str, float]) -> str:
    w = max(len(v[0]) for v in _LABELS.values())
    lines = []
    for key, val in figs.items():
        label, unit = _LABELS.get(key, (key, ""))
        lines.append(f"  {label:<{w}}  {val:10.4g}  {unit}")
    return "\n".join(lines)
