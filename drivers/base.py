"""The driver protocol: everything that steers implements it.

A driver is reset with the environment's ``info`` (which carries the physical meaning of the
action, the control period and, for privileged drivers, the vehicle parameters), then asked
for an action per step. Actions are in the environment's normalised units ([-1, 1]); the
physical scale is ``info["action_scale"]`` (rad/s of steering-wheel rate or N m of
steering-wheel torque, per ``info["action_mode"]``).

Keys the lane-keeping environments put in ``info`` (all SI, ISO 8855 signs):

- always: ``time`` (s), ``dt`` (s), ``speed`` (m/s), ``action_mode`` ('angle_rate' or
  'torque'), ``action_scale`` (physical units per unit action), ``distance`` (m along the lane)
- privileged (``privileged_info=True``): ``state`` (plant state, shape (20,), order
  ``aerohandling.vehicle.STATES``), ``aero_loads`` (shape (5,) [F_y, M_z, M_x, F_z, M_y] at the CG),
  ``preview_distances`` (m, shape (K,)) and ``preview_curvature`` (1/m, shape (K,)) of the lane
  ahead, ``lane_offset_preview`` (m), ``vehicle_params`` (the VehicleParams, at reset only)
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Driver(Protocol):
    """Steers one car. ``privileged`` drivers read the plant state from ``info``."""

    name: str
    privileged: bool

    def reset(self, info: dict[str, Any], seed: int | None = None) -> None:
        """Start a new episode; ``info`` is what the environment's ``reset`` returned."""
        ...

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Action (shape (1,), float32, in [-1, 1]) for the current observation."""
        ...
