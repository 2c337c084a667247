"""Units a measurement bundle may declare, and their factors to the contract's SI unit.

A small explicit table (no unit library): each known unit belongs to one dimension and
converts to that dimension's SI unit by ``si = value * scale`` (no offsets: no temperatures).
Spelling variants (``m/s2``, ``m s^-2``, ``N*m``, ``°``) are normalised before the lookup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G0 = 9.80665  # standard gravity, m/s^2 (the factor of the unit "g")


@dataclass(frozen=True)
class Unit:
    """A known unit: its canonical spelling, dimension, SI unit and factor to it."""

    name: str
    dimension: str
    si: str
    scale: float


# dimension -> (SI unit, {unit: factor to SI})
_TABLE: dict[str, tuple[str, dict[str, float]]] = {
    "dimensionless": ("1", {"1": 1.0, "%": 0.01, "percent": 0.01}),
    "time": ("s", {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0}),
    "length": (
        "m",
        {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "km": 1e3, "in": 0.0254, "ft": 0.3048},
    ),
    "angle": ("rad", {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0}),
    "angular velocity": (
        "rad/s",
        {"rad/s": 1.0, "mrad/s": 1e-3, "deg/s": math.pi / 180.0, "rpm": 2 * math.pi / 60.0},
    ),
    "velocity": (
        "m/s",
        {
            "m/s": 1.0,
            "km/h": 1 / 3.6,
            "kph": 1 / 3.6,
            "mph": 0.44704,
            "kn": 1852 / 3600,
            "ft/s": 0.3048,
        },
    ),
    "acceleration": ("m/s^2", {"m/s^2": 1.0, "g": G0, "ft/s^2": 0.3048}),
    "force": ("N", {"N": 1.0, "kN": 1e3, "daN": 10.0}),
    "torque": ("N m", {"N m": 1.0, "N mm": 1e-3, "N cm": 1e-2, "kN m": 1e3}),
    "pressure": (
        "Pa",
        {"Pa": 1.0, "hPa": 100.0, "kPa": 1e3, "mbar": 100.0, "bar": 1e5, "psi": 6894.757293168},
    ),
    "frequency": ("Hz", {"Hz": 1.0, "kHz": 1e3}),
}

UNITS: dict[str, Unit] = {
    u: Unit(u, dim, si, f) for dim, (si, units) in _TABLE.items() for u, f in units.items()
}

_ALIASES = {
    "-": "1",
    "": "1",
    "none": "1",
    "m/s2": "m/s^2",
    "m s^-2": "m/s^2",
    "m s-2": "m/s^2",
    "m/s/s": "m/s^2",
    "m s^-1": "m/s",
    "mps": "m/s",
    "rad s^-1": "rad/s",
    "deg s^-1": "deg/s",
    "degrees": "deg",
    "degree": "deg",
    "radian": "rad",
    "radians": "rad",
    "km/hr": "km/h",
    "kmh": "km/h",
    "Nm": "N m",
    "Nmm": "N mm",
    "kNm": "kN m",
    "sec": "s",
    "µs": "us",
}


def normalise(unit: str) -> str:
    """Canonical spelling of ``unit``: ``N*m`` -> ``N m``, ``m/s²`` -> ``m/s^2``, ``°`` ->
    ``deg``; unknown spellings come back tidied but otherwise unchanged."""
    u = " ".join(unit.replace("·", " ").replace("*", " ").split())
    u = u.replace("**", "^").replace("²", "^2").replace("°/s", "deg/s")
    u = "deg" if u == "°" else u
    return _ALIASES.get(u, u)


def lookup(unit: str) -> Unit | None:
    """The :class:`Unit` of a declared spelling, or None if it is not known."""
    return UNITS.get(normalise(unit))


def allowed(dimension: str) -> list[str]:
    """Units of ``dimension`` that a bundle may declare (SI first)."""
    return list(_TABLE[dimension][1])


def dimension_of(si: str) -> str:
    """The dimension whose SI unit is ``si``."""
    return next(d for d, (s, _) in _TABLE.items() if s == si)


__all__ = ["G0", "UNITS", "Unit", "allowed", "dimension_of", "lookup", "normalise"]
