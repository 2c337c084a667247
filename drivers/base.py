"""The driver protocol: everything that steers implements it.

A driver is a block with one input, the environment's observation plus ``info``, and one
output, the action. It is reset with the ``info`` that the environment's ``reset`` returned
(the physical meaning of the action, the control period and, for privileged drivers, the
vehicle parameters), then asked for an action per step. Actions are in the environment's
normalised units ([-1, 1]); the physical scale is ``info["action_scale"]`` (rad/s of
steering-wheel rate or N m of steering-wheel torque, per ``info["action_mode"]``).

``info`` is typed (:mod:`aerohandling.envs.info`): every driver gets :class:`PublicInfo`
(``time`` s, ``dt`` s, ``speed`` m/s, ``action_mode``, ``action_scale``, ``distance`` m);
a driver with ``privileged = True`` gets :class:`PrivilegedInfo`, which adds ``state``
(20,), ``outputs`` (11,) (orders ``aerohandling.vehicle.STATES`` / ``OUTPUTS``),
``aero_loads`` (5,), ``aero_coefficients`` (3,), ``preview_distances`` and
``preview_curvature`` (K,) and, at reset only, ``vehicle_params``.

A driver that has run-time figures worth storing with each run (solver counts, fallbacks)
also implements :class:`ReportsDiagnostics`; the campaign runner stores them.

A new driver needs no base class: any object with these members works, and campaigns and the
CLI can load it by ``module:Class`` or through the ``aerohandling.drivers`` entry point group
(``docs/extending.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from aerohandling.envs.info import PrivilegedInfo, PublicInfo

DriverInfo = PublicInfo | PrivilegedInfo


@runtime_checkable
class Driver(Protocol):
    """Steers one car. ``privileged`` drivers read the plant state from ``info``."""

    name: str
    privileged: bool

    def reset(self, info: DriverInfo, seed: int | None = None) -> None:
        """Start a new episode; ``info`` is what the environment's ``reset`` returned."""
        ...

    def act(self, observation: np.ndarray, info: DriverInfo) -> np.ndarray:
        """Action (shape (1,), float32, in [-1, 1]) for the current observation."""
        ...


@runtime_checkable
class ReportsDiagnostics(Protocol):
    """A driver with run-time figures (scalars) that are stored with each campaign run."""

    def diagnostics(self) -> Mapping[str, float]:
        """Scalar figures accumulated since the driver was built, e.g. solver counts."""
        ...


__all__ = ["Driver", "DriverInfo", "PrivilegedInfo", "PublicInfo", "ReportsDiagnostics"]
