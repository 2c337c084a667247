"""Where the aero models meet the vehicle: the ride coupling and the seed's Fig. 7.

``aerohandling.vehicle`` and ``aerohandling.aero_models`` never import each other; this module
(with :mod:`aerohandling.envs.aero_block`, the per-step loads) is where the two are joined.
:func:`ride_coupling` turns the transfer matrix of a transient aero model into the half-car's
:class:`~aerohandling.vehicle.ride.RideAeroCoupling`; :func:`road_response_levels` and
:func:`fig7` give |z / z_f0|(f) of the half-car for the aero models A-D.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from aerohandling.aero_models.ahmed import DEFAULT_AERO, SCALE_FACTOR, load_aero_set
from aerohandling.aero_models.transient import (
    LEVELS,
    Level,
    TransientAeroModel,
    TransientAeroParams,
    coupling_matrices,
    full_scale,
)
from aerohandling.vehicle.params import Ride, load_ride
from aerohandling.vehicle.ride import HalfCar, RideAeroCoupling

DEFAULT_RIDE = "ahmed_x4_ride"


def ride_coupling(
    model: TransientAeroModel,
    U: float,
    rho: float,
    A: float | None = None,
    L: float | None = None,
    V: float | None = None,
    IV: float | None = None,
    level: Level = "D",
) -> RideAeroCoupling:
    """Half-car coupling on q = [z (m), theta (rad)] from the transfer matrix of ``model``.

    The matrices, their derivation, units and signs are those of
    :func:`aerohandling.aero_models.transient.coupling_matrices` (same arguments); level "A"
    (mean loads only) gives the zero coupling.
    """
    c = coupling_matrices(model, U, rho, A, L, V, IV, level)
    if level == "A":
        return RideAeroCoupling()
    return RideAeroCoupling(mass=c.mass, damping=c.damping, stiffness=c.stiffness)


@dataclass(frozen=True)
class RoadResponseCurve:
    """|z / z_f0| of one aero model level over frequency, with its sprung-mass peak."""

    level: str
    f_hz: np.ndarray
    gain: np.ndarray
    peak_frequency_hz: float
    peak_gain: float


def _peak(
    hc: HalfCar, speed: float, f_hz: np.ndarray, gain: np.ndarray, band: tuple[float, float]
) -> tuple[float, float]:
    """Refine the largest grid maximum inside ``band`` with a bounded scalar search."""
    sel = np.flatnonzero((f_hz >= band[0]) & (f_hz <= band[1]))
    if sel.size < 3:
        raise ValueError(f"need at least 3 frequencies in the peak band {band}")
    i = sel[int(np.argmax(gain[sel]))]
    lo, hi = f_hz[max(i - 1, sel[0])], f_hz[min(i + 1, sel[-1])]
    res = minimize_scalar(
        lambda f: -abs(hc.road_response(np.array([f]), speed)[0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-7},
    )
    return float(res.x), float(-res.fun)


def road_response_levels(
    ride: Ride,
    model: TransientAeroModel,
    speed: float,
    rho: float,
    f_hz: np.ndarray,
    levels: tuple[str, ...] = LEVELS,
    peak_band: tuple[float, float] = (0.3, 4.0),
) -> dict[str, RoadResponseCurve]:
    """Half-car |z/z_f0|(f) (the seed's Fig. 7) for the aero ``levels`` at ``speed`` (m/s).

    ``model.params`` must carry the vehicle's (full-scale) geometry. The peak is the largest
    maximum in ``peak_band`` (Hz; the sprung-mass band, excluding wheel hop).
    """
    f = np.asarray(f_hz, dtype=float)
    out: dict[str, RoadResponseCurve] = {}
    for lev in levels:
        hc = HalfCar(ride, ride_coupling(model, speed, rho, level=lev))  # type: ignore[arg-type]
        g = np.abs(hc.road_response(f, speed))
        fp, gp = _peak(hc, speed, f, g, peak_band)
        out[lev] = RoadResponseCurve(lev, f, g, fp, gp)
    return out


@dataclass(frozen=True)
class Fig7Result:
    """Fig. 7 of the seed: |z/z_f0| per aero model level at ``speed`` on the x4 body."""

    speed: float  # m/s
    air_density: float  # kg/m^3
    params: TransientAeroParams  # full-scale
    curves: dict[str, RoadResponseCurve]

    def peaks(self) -> dict[str, tuple[float, float]]:
        """level -> (peak frequency Hz, peak gain |z/z_f0|)."""
        return {k: (c.peak_frequency_hz, c.peak_gain) for k, c in self.curves.items()}


def fig7(
    speed: float | None = None,
    f_hz: np.ndarray | None = None,
    aero: str | Path = DEFAULT_AERO,
    ride: str | Path = DEFAULT_RIDE,
    factor: float = SCALE_FACTOR,
    levels: tuple[str, ...] = LEVELS,
) -> Fig7Result:
    """|z / z_f0|(f) of the half-car for aero models A-D (seed Fig. 7).

    ``speed`` (m/s) defaults to the ride file's speed, 40 m/s (the tunnel speed; the x4 body
    then runs at 4x the tunnel Reynolds number, coefficients assumed Reynolds-independent).
    ``f_hz`` defaults to 0.1-20 Hz, 2000 log-spaced points.
    """
    aero_set = load_aero_set(aero)
    ride_set = load_ride(ride)
    U = ride_set.speed.value if speed is None else float(speed)
    rho = aero_set.air_density.value
    params = full_scale(aero_set.params(), factor)
    f = np.geomspace(0.1, 20.0, 2000) if f_hz is None else np.asarray(f_hz, dtype=float)
    curves = road_response_levels(
        ride_set.ride, TransientAeroModel(params, "fum"), U, rho, f, levels
    )
    return Fig7Result(U, rho, params, curves)
