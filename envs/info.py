"""The ``info`` contract of the lane-keeping environments (what a driver may read).

Every key is SI with ISO 8855 signs. :class:`PublicInfo` is given to every driver;
:class:`PrivilegedInfo` adds the plant's internals when the environment runs with
``privileged_info=True`` (``vehicle_params`` only at ``reset``). The environments build
exactly these keys (``LaneKeepCore.info``) and a test checks that they do.
"""

from __future__ import annotations

from typing import Literal, TypedDict

import numpy as np

from aerohandling.vehicle import VehicleParams


class PublicInfo(TypedDict):
    """Keys every driver sees."""

    time: float  # s since the episode began
    dt: float  # s, control period
    speed: float  # m/s
    action_mode: Literal["angle_rate", "torque"]  # what the action means
    action_scale: float  # physical units per unit action: rad/s (angle_rate) or N m (torque)
    distance: float  # m travelled along the lane


class PrivilegedInfo(PublicInfo, total=False):
    """Public keys plus the plant's internals (``privileged_info=True``)."""

    state: np.ndarray  # (20,), order aerohandling.vehicle.STATES
    outputs: np.ndarray  # (11,), order aerohandling.vehicle.OUTPUTS
    aero_loads: np.ndarray  # (5,) [F_y N, M_z N m, M_x N m, F_z N, M_y N m] at the CG
    aero_coefficients: np.ndarray  # (3,) [CY, CMZ, CMX] about the aero reference point
    preview_distances: np.ndarray  # (K,) m ahead of the car
    preview_curvature: np.ndarray  # (K,) 1/m, lane curvature at those distances
    vehicle_params: VehicleParams  # at reset only


#: Keys of :class:`PublicInfo`, in order.
PUBLIC_INFO_KEYS: tuple[str, ...] = tuple(PublicInfo.__annotations__)
#: Keys :class:`PrivilegedInfo` adds on every step (``vehicle_params`` comes at reset only).
PRIVILEGED_STEP_KEYS: tuple[str, ...] = tuple(
    k for k in PrivilegedInfo.__annotations__ if k not in PUBLIC_INFO_KEYS + ("vehicle_params",)
)


def public(info: PublicInfo | PrivilegedInfo) -> PublicInfo:
    """The public part of ``info`` (what a driver that is not privileged receives)."""
    return {k: info[k] for k in PUBLIC_INFO_KEYS if k in info}  # type: ignore[return-value]
