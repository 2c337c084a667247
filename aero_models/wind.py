"""Wind inputs: an ISO 12021-style crosswind gust zone and Dryden ambient turbulence.

Wind velocities are those of the air (not of the car), m/s, ISO 8855 axes: ``u`` along +x
(a tailwind is positive), ``v`` along +y (toward the left). A wind *from the left* blows
toward -y: v < 0. :mod:`aerohandling.aero_models.lateral` turns them into the aerodynamic sideslip.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from aerohandling.aero_models.fluctuation import LinearBlock, ShapingFilterBank
from aerohandling.core.config import Fraction, NonNegative, Positive, Quantity, Section


class GustSpec(Section):
    """Crosswind zone along the road (values in SI)."""

    velocity: Quantity
    start: NonNegative
    ramp_length: Positive
    zone_length: NonNegative
    shape: Literal["cosine", "linear"] = "cosine"


class TurbulenceSpec(Section):
    """Dryden turbulence seen by the moving car (intensity relative to the car's airspeed)."""

    intensity_u: Fraction
    intensity_v: Fraction
    length_u: Positive
    length_v: Positive


class WindSpec(Section):
    gust: GustSpec
    turbulence: TurbulenceSpec


@dataclass(frozen=True)
class CrosswindGust:
    """A lateral wind zone: 0, ramp up over ``ramp_length``, ``velocity`` over ``zone_length``,
    ramp down over ``ramp_length``, 0.

    Args:
        velocity: lateral wind velocity in the zone, m/s, + toward the left (from the left < 0).
        start: road position where the entry ramp begins, m.
        ramp_length: entry (and exit) ramp length, m.
        zone_length: length at full velocity, m.
        shape: ``cosine`` (0.5 - 0.5 cos) or ``linear`` ramps.
    """

    velocity: float = -20.0
    start: float = 50.0
    ramp_length: float = 5.0
    zone_length: float = 30.0
    shape: Literal["cosine", "linear"] = "cosine"

    @classmethod
    def from_spec(cls, spec: GustSpec) -> CrosswindGust:
        return cls(
            spec.velocity.value,
            spec.start.value,
            spec.ramp_length.value,
            spec.zone_length.value,
            spec.shape,
        )

    def _ramp(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(u, 0.0, 1.0)
        return u if self.shape == "linear" else 0.5 - 0.5 * np.cos(np.pi * u)

    def profile(self, x: Any) -> np.ndarray:
        """Fraction of full velocity (0-1) at road position ``x`` (m), any shape."""
        x = np.asarray(x, dtype=float)
        up = self._ramp((x - self.start) / self.ramp_length)
        down = self._ramp((x - self.start - self.ramp_length - self.zone_length) / self.ramp_length)
        return up - down

    def lateral_wind(self, x: Any) -> np.ndarray:
        """Lateral wind velocity (m/s, + left) at road position ``x`` (m)."""
        return self.velocity * self.profile(x)

    def at_time(self, t: Any, U: float, x0: float = 0.0) -> np.ndarray:
        """Lateral wind seen at time ``t`` (s) by a car at speed U (m/s) starting at ``x0`` (m)."""
        return self.lateral_wind(x0 + U * np.asarray(t, dtype=float))

    @property
    def end(self) -> float:
        """Road position where the exit ramp ends, m."""
        return self.start + 2 * self.ramp_length + self.zone_length


def wind_in_vehicle_frame(w_x: Any, w_y: Any, psi: Any) -> tuple[np.ndarray, np.ndarray]:
    """Road-frame wind (w_x, w_y) in the frame of a car yawed by ``psi`` (rad, nose-left)."""
    c, s = np.cos(psi), np.sin(psi)
    return c * np.asarray(w_x) + s * np.asarray(w_y), -s * np.asarray(w_x) + c * np.asarray(w_y)


def dryden_psd(f: Any, sigma: float, length: float, U: float, component: str = "u") -> np.ndarray:
    """One-sided Dryden PSD per Hz ((m/s)^2/Hz) of frozen turbulence passed at speed U.

    With T = length/U and x = 2 pi f T (MIL-F-8785C forms in time):
    u: 4 sigma^2 T / (1 + x^2); v: 2 sigma^2 T (1 + 3 x^2) / (1 + x^2)^2. Both integrate to
    sigma^2 over f in [0, inf).
    """
    f = np.asarray(f, dtype=float)
    T = length / U
    x2 = (2 * np.pi * f * T) ** 2
    if component == "u":
        return 4 * sigma**2 * T / (1 + x2)
    if component == "v":
        return 2 * sigma**2 * T * (1 + 3 * x2) / (1 + x2) ** 2
    raise ValueError(f"component must be 'u' or 'v', got {component!r}")


def dryden_blocks(
    U: float, intensity_u: float, intensity_v: float, length_u: float, length_v: float
) -> list[LinearBlock]:
    """Shaping filters of the Dryden u and v components (outputs [u, v]), variance sigma^2."""
    su, sv = intensity_u * U, intensity_v * U
    tu, tv = length_u / U, length_v / U
    # u: sigma sqrt(2/T) / (s + 1/T) has variance sigma^2
    bu = LinearBlock(
        np.array([[-1 / tu]]), np.array([1.0]), np.array([[su * math.sqrt(2 / tu)], [0]])
    )
    # v: (1 + sqrt(3) T s) / (1 + T s)^2 scaled to variance sigma^2 (variance of the unscaled
    # filter on unit white noise is 1/T; see dryden_psd)
    a = np.array([[0.0, 1.0], [-1 / tv**2, -2 / tv]])
    c = np.array([1 / tv**2, math.sqrt(3) / tv]) * sv * math.sqrt(tv)
    bv = LinearBlock(a, np.array([0.0, 1.0]), np.vstack([np.zeros(2), c]))
    return [b for b, s in ((bu, su), (bv, sv)) if s > 0] or [bu]


class DrydenTurbulence:
    """Streaming, batched Dryden turbulence [u, v] (m/s) for N cars.

    Args:
        U: car airspeed, m/s (frozen turbulence convected at U).
        dt: step, s.
        seeds: one int per car; same rules as the wake generator (car i of a batch bitwise
            equal to a single car with seed i).
        intensity_u, intensity_v: sigma/U (road turbulence 2-10 %).
        length_u, length_v: integral length scales in the car's frame, m (1-20 m).
    """

    def __init__(
        self,
        U: float,
        dt: float,
        seeds: int | Sequence[int] | np.ndarray = 0,
        intensity_u: float = 0.05,
        intensity_v: float = 0.05,
        length_u: float = 5.0,
        length_v: float = 5.0,
        block_steps: int = 16,
    ) -> None:
        self.U, self.dt = float(U), float(dt)
        self.sigma = (intensity_u * U, intensity_v * U)
        self.length = (length_u, length_v)
        blocks = dryden_blocks(U, intensity_u, intensity_v, length_u, length_v)
        self.bank = ShapingFilterBank(blocks, dt, seeds, block_steps=block_steps)
        self.n = self.bank.n

    @classmethod
    def from_spec(
        cls, spec: TurbulenceSpec, U: float, dt: float, seeds: int | Sequence[int] | np.ndarray = 0
    ) -> DrydenTurbulence:
        return cls(
            U,
            dt,
            seeds,
            spec.intensity_u.value,
            spec.intensity_v.value,
            spec.length_u.value,
            spec.length_v.value,
        )

    def reset(
        self,
        seeds: int | Sequence[int] | np.ndarray | None = None,
        cars: int | Sequence[int] | np.ndarray | None = None,
    ) -> None:
        """Restart (all cars, or ``cars`` with one seed each) from a stationary state."""
        self.bank.reset(seeds, cars)

    def step(self) -> np.ndarray:
        """[u, v] (N, 2) at the current step, then advance by dt."""
        return self.bank.step()

    def advance(self, n_steps: int) -> np.ndarray:
        """Next ``n_steps`` steps, (N, n_steps, 2)."""
        return self.bank.advance(n_steps)

    def generate(self, n_steps: int) -> np.ndarray:
        """Block method (lfilter), equal to reset() + advance(n_steps) up to rounding."""
        return self.bank.generate(n_steps)

    def psd(self, f: Any) -> dict[str, np.ndarray]:
        """Analytic one-sided PSD per Hz of u and v (continuous process)."""
        return {
            c: dryden_psd(f, s, L, self.U, c)
            for c, s, L in zip("uv", self.sigma, self.length, strict=True)
        }
