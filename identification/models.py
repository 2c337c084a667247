"""Base models of ``aerohandling identify --model`` (no heavy imports: the CLI reads this)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the CLI imports this module: no numpy/scipy at import time
    from aerohandling.measurements.bundle import Bundle

    from .protocols import Session


def _forced(bundle: Bundle, model: str) -> Session:
    from .forced import ForcedSession

    return ForcedSession(bundle, model)


def _vehicle(bundle: Bundle, model: str) -> Session:
    from .vehicle import VehicleSession

    return VehicleSession(bundle, model)


def _loads(bundle: Bundle, model: str) -> Session:
    from .loads import LoadSession

    return LoadSession(bundle, model)


@dataclass(frozen=True)
class ModelSpec:
    """One ``--model``: the bundle ``kind`` it applies to and ``build(bundle, name)``, which
    returns the family's :class:`~.protocols.Session`."""

    name: str
    kind: str
    description: str
    build: Callable[[Bundle, str], Session]


#: base models by ``--model`` name
MODELS: dict[str, ModelSpec] = {
    "qum": ModelSpec(
        "qum",
        "forced_oscillation",
        "quasi-unsteady model, seed Eqs. 6-9 (R* fitted from pitch runs)",
        _forced,
    ),
    "fum": ModelSpec(
        "fum",
        "forced_oscillation",
        "full-unsteady model, seed Eqs. 14-15 (R*, c_m, c_j fitted from dynamic runs)",
        _forced,
    ),
    "single_track": ModelSpec(
        "single_track",
        "vehicle_test",
        "the project's single-track model (vehicle/single_track.py), speed-varying; steering "
        "ratio and axle cornering stiffnesses fitted to r and ay (and beta) jointly",
        _vehicle,
    ),
    "spectral": ModelSpec(
        "spectral",
        "load_time_series",
        "smooth coloured spectrum per load channel (low-order AR, Strouhal-scaled across speeds)",
        _loads,
    ),
}
