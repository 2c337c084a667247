"""The vehicle plant: yaw-roll single track, steering system, half-car ride, road inputs."""

# threading layer, wait policy and cache dir, before any kernel is decorated
import aerohandling.core.numba_setup  # noqa: F401

# isort: split
from .linear import Mode, StateSpace
from .params import RideParamSet, VehicleParams, load_ride, load_vehicle
from .plant import (
    INPUTS,
    N_U,
    N_X,
    N_Y,
    OUTPUTS,
    STATES,
    PlantOptions,
    VehiclePlant,
    assist_gain,
    evaluate,
    linearize,
    pack_parameters,
)
from .ride import HalfCar, RideAeroCoupling, two_mass_estimates

__all__ = [
    "INPUTS", "N_U", "N_X", "N_Y", "OUTPUTS", "STATES", "HalfCar", "Mode", "PlantOptions",
    "RideAeroCoupling", "RideParamSet", "StateSpace", "VehicleParams", "VehiclePlant",
    "assist_gain", "evaluate", "linearize", "load_ride", "load_vehicle",
    "pack_parameters", "two_mass_estimates",
]  # fmt: skip
