"""Typed, validated vehicle parameter sets (loaded from ``configs/vehicles/*.yaml``).

All values SI; angles in rad. Axes ISO 8855 (x forward, y left, z up). The ride model keeps
the seed paper's pitch sign (nose up positive) so that its Eqs. (1)-(4) read literally; that
is the negative of the ISO 8855 pitch angle.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, model_validator

from aerohandling.core.config import (
    ConfigError,
    Fraction,
    NonNegative,
    Positive,
    Quantity,
    Section,
    bounded,
    config_path,
    load_config,
)

#: steering ratio a parameter file may give (steering-wheel / road-wheel angle)
Ratio = bounded(gt=1.0, le=40.0)
#: steering ratios of production cars and trucks: an identified ratio outside is implausible
#: (identification flags it; x57 off is a steering angle logged in deg but declared rad)
PLAUSIBLE_STEERING_RATIO = (5.0, 40.0)
SmallAngleGain = bounded(ge=-0.5, le=0.5)


class Chassis(Section):
    mass: Positive  # total vehicle mass, kg
    sprung_mass: Positive  # kg
    yaw_inertia: Positive  # Iz about CG, kg m^2
    roll_inertia: Positive  # sprung Ixx about its own CG, kg m^2
    pitch_inertia: Positive  # sprung Iyy about its own CG, kg m^2
    yaw_roll_product: Quantity  # Ixz of sprung mass, kg m^2 (signed)
    cg_to_front_axle: Positive  # a, m
    cg_to_rear_axle: Positive  # b, m
    cg_height: Positive  # m
    track_front: Positive  # m
    track_rear: Positive  # m


class Roll(Section):
    roll_centre_height_front: NonNegative  # m
    roll_centre_height_rear: NonNegative  # m
    roll_stiffness: Positive  # total, N m/rad
    roll_damping: Positive  # total, N m s/rad
    front_share: Fraction  # fraction of roll stiffness and damping at the front axle
    roll_steer_front: SmallAngleGain  # road-wheel steer per roll angle, rad/rad
    roll_steer_rear: SmallAngleGain  # rad/rad


class Tyres(Section):
    cornering_stiffness_front: Positive  # axle (two tyres), N/rad
    cornering_stiffness_rear: Positive  # axle, N/rad
    relaxation_length: Positive  # sigma, m
    friction_coefficient: Positive  # peak mu
    shape_factor: bounded(gt=1.0, lt=2.0)  # Magic Formula C
    curvature_factor: bounded(ge=-5.0, le=1.0)  # Magic Formula E
    load_sensitivity: bounded(gt=0.5, le=10.0)  # c2: stiffness peaks at c2 x nominal load
    pneumatic_trail: NonNegative  # m
    caster_trail: NonNegative  # m


class Steering(Section):
    ratio: Ratio  # steering-wheel angle / road-wheel angle
    wheel_inertia: Positive  # steering wheel + upper column, kg m^2
    column_damping: NonNegative  # N m s/rad
    column_friction: NonNegative  # Coulomb, at the wheel, N m
    torsion_bar_stiffness: Positive  # N m/rad
    lower_inertia: Positive  # pinion + rack + wheels + EPS motor, referred to the pinion, kg m^2
    lower_damping: NonNegative  # N m s/rad at the pinion
    lower_friction: NonNegative  # Coulomb at the pinion (referred to the wheel), N m
    friction_velocity: Positive  # smoothing rate of Coulomb friction, rad/s
    assist_gain_standstill: NonNegative  # EPS assist torque / torsion-bar torque at 0 m/s
    assist_speed: Positive  # speed at which the assist gain halves, m/s
    assist_deadband: NonNegative  # torsion-bar torque below which no assist, N m
    max_wheel_angle: Positive  # steering-wheel angle limit, rad
    max_wheel_rate: Positive  # steering-wheel rate limit (driver), rad/s
    max_wheel_torque: Positive  # driver torque limit, N m


class Ride(Section):
    """Half-car of the seed's Eqs. (1)-(4): per-corner values, both sides equal."""

    sprung_mass: Positive  # M, kg
    pitch_inertia: Positive  # J, kg m^2
    cg_to_front_axle: Positive  # l_f, m
    cg_to_rear_axle: Positive  # l_r, m
    spring_front: Positive  # k_f per corner, N/m
    spring_rear: Positive  # k_r per corner, N/m
    damper_front: NonNegative  # c_f per corner, N s/m
    damper_rear: NonNegative  # c_r per corner, N s/m
    unsprung_mass: Positive  # m per corner, kg
    tyre_stiffness: Positive  # k_t per corner, N/m


class AeroBody(Section):
    """Aerodynamic reference quantities and the reference point relative to the CG."""

    length: Positive  # overall length L, m (moment reference length)
    frontal_area: Positive  # A, m^2
    air_density: Positive  # kg/m^3
    ref_point_x: Quantity  # aero reference point minus CG along x (forward +), m
    ref_point_z: Quantity  # aero reference point minus CG along z (up +), m
    drag_coefficient: NonNegative
    lift_coefficient: Quantity  # mean CZ (up +)
    pitch_coefficient: Quantity  # mean CMY about the reference point (nose up +)


class VehicleParams(BaseModel):
    """Complete parameter set of a car: yaw-roll single track, steering, ride, aero body."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str = ""
    speed: Positive  # default set speed, m/s
    gravity: Positive
    chassis: Chassis
    roll: Roll
    tyres: Tyres
    steering: Steering
    ride: Ride
    aero: AeroBody

    @model_validator(mode="after")
    def _consistent(self) -> VehicleParams:
        c, r = self.chassis, self.ride
        if c.sprung_mass.value >= c.mass.value:
            raise ValueError("chassis.sprung_mass must be below chassis.mass")
        for side in ("front", "rear"):
            a = getattr(c, f"cg_to_{side}_axle").value
            b = getattr(r, f"cg_to_{side}_axle").value
            if abs(a - b) > 1e-9:
                raise ValueError(
                    f"ride.cg_to_{side}_axle ({b}) must equal chassis.cg_to_{side}_axle ({a})"
                )
        k = (c.yaw_inertia.value / c.mass.value) ** 0.5  # yaw radius of gyration, m
        if not k < self.wheelbase:
            raise ValueError(
                f"chassis.yaw_inertia / chassis.mass gives a yaw radius of gyration of {k:.3g} m, "
                f"not below the wheelbase {self.wheelbase:.3g} m: is yaw_inertia in kg m^2?"
            )
        h = c.cg_height.value
        if (
            max(self.roll.roll_centre_height_front.value, self.roll.roll_centre_height_rear.value)
            >= h
        ):
            raise ValueError("roll centre heights must be below chassis.cg_height")
        return self

    @property
    def wheelbase(self) -> float:
        return self.chassis.cg_to_front_axle.value + self.chassis.cg_to_rear_axle.value


class RideParamSet(BaseModel):
    """A ride-only parameter file (e.g. the seed's Ahmed model scaled x4 for Fig. 7)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str = ""
    speed: Positive
    ride: Ride


DEFAULT_VEHICLE = "hatchback_c_segment"


def _resolve(name_or_path: str | Path, folder: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    candidate = config_path(folder, f"{name_or_path}.yaml")
    if not candidate.exists():
        shipped = sorted(q.stem for q in config_path(folder).glob("*.yaml"))
        raise ConfigError(f"unknown {folder[:-1]} '{name_or_path}': allowed {shipped} or a path")
    return candidate


def load_vehicle(name_or_path: str | Path = DEFAULT_VEHICLE) -> VehicleParams:
    """Load a vehicle parameter set by shipped name or YAML path."""
    return load_config(_resolve(name_or_path, "vehicles"), VehicleParams)


def load_ride(name_or_path: str | Path) -> RideParamSet:
    """Load a ride-only parameter set (or the ride part of a vehicle file)."""
    path = _resolve(name_or_path, "vehicles")
    from aerohandling.core.config import read_yaml, validate_mapping

    data = read_yaml(path)
    if isinstance(data, dict) and "chassis" in data:
        v = validate_mapping(data, VehicleParams, str(path))
        return RideParamSet(name=v.name, description=v.description, speed=v.speed, ride=v.ride)
    return validate_mapping(data, RideParamSet, str(path))
