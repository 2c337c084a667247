"""ISO 8608 road profiles as a road input generator for the half-car.

ISO 8608 gives the one-sided displacement PSD of a road class in spatial frequency n
(cycles/m) as G_d(n) = G_d(n0) (n/n0)^-2 with n0 = 0.1 cycles/m. Class geometric means:
A 16e-6, B 64e-6, C 256e-6 m^3 (ISO 8608:2016, Table 3).

The profile is generated in space as an Ornstein-Uhlenbeck process (integrated white noise
with a low cut-off n_c, so it stays stationary): dz/ds = -2 pi n_c z + beta w(s), whose PSD is
G(n) = G_d(n0) n0^2 / (n^2 + n_c^2), the ISO shape above n_c. It is sampled on a spatial grid
with exact discretisation, and both axles read the same profile by linear interpolation, the
rear wheelbase metres behind the front: the rear input is the front one delayed by L/U.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.signal import lfilter

ROAD_CLASSES: dict[str, float] = {"A": 16e-6, "B": 64e-6, "C": 256e-6}
N0 = 0.1  # cycles/m, ISO 8608 reference spatial frequency


def _gd0(road_class: str) -> float:
    try:
        return ROAD_CLASSES[road_class.upper()]
    except (KeyError, AttributeError):
        raise ValueError(
            f"unknown ISO 8608 road class {road_class!r}: allowed {sorted(ROAD_CLASSES)}"
        ) from None


def iso8608_psd(n: np.ndarray, road_class: str = "A", cutoff: float = 0.0) -> np.ndarray:
    """One-sided displacement PSD (m^3 = m^2 per cycle/m) at spatial frequency ``n``."""
    n = np.asarray(n, dtype=float)
    return _gd0(road_class) * N0**2 / (n**2 + cutoff**2)


class RoadProfile:
    """Seeded ISO 8608 road heights for N cars, streamed along each car's travelled distance.

    ``heights(s_front, wheelbase)`` returns (N, 2) heights [z_f0, z_r0] (m) at the front axle
    positions ``s_front`` (N,) and ``wheelbase`` behind them. Each car keeps its own window of
    the profile and its own random stream, so cars can be reset independently
    (``reset_car``) and car i of a batch equals a single-car profile with the same seed.
    Positions must not decrease by more than ``history`` metres.
    """

    def __init__(
        self,
        road_class: str,
        seeds: Sequence[int] | np.ndarray,
        spacing: float = 0.05,
        cutoff: float = 0.01,
        block: int = 4096,
        history: float = 20.0,
    ) -> None:
        self.gd0 = _gd0(road_class)
        self.road_class = road_class.upper()
        if spacing <= 0 or cutoff <= 0:
            raise ValueError("spacing and cutoff must be positive")
        self.spacing, self.cutoff, self.block = float(spacing), float(cutoff), int(block)
        self._keep = int(np.ceil(history / spacing)) + 2
        self._width = self._keep + 2 * self.block
        self._phi = np.exp(-2 * np.pi * cutoff * spacing)
        var = np.pi * self.gd0 * N0**2 / (2.0 * cutoff)  # stationary variance: integral of G(n)
        self.stationary_std = float(np.sqrt(var))
        self._noise = self.stationary_std * np.sqrt(1.0 - self._phi**2)
        seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
        self.n = seeds.size
        self._z = np.zeros((self.n, self._width))
        self._s0 = np.zeros(self.n)
        self._filled = np.zeros(self.n, dtype=np.int64)
        self._rngs: list[np.random.Generator] = [np.random.default_rng(0)] * self.n
        for car, seed in enumerate(seeds):
            self.reset_car(car, int(seed))

    def reset_car(self, car: int, seed: int | np.random.SeedSequence) -> None:
        """Start car ``car`` on a fresh profile from ``seed``, at position 0."""
        rng = np.random.default_rng(seed)
        self._rngs[car] = rng
        self._s0[car] = -self._keep * self.spacing
        first = rng.standard_normal() * self.stationary_std
        self._z[car, 0] = first
        self._filled[car] = 1
        self._extend(car, self._width - 1)

    def _extend(self, car: int, count: int) -> None:
        noise = self._rngs[car].standard_normal(count) * self._noise
        start = self._filled[car]
        zi = np.array([self._phi * self._z[car, start - 1]])
        seg, _ = lfilter([1.0], [1.0, -self._phi], noise, zi=zi)
        self._z[car, start : start + count] = seg
        self._filled[car] = start + count

    def _shift(self, car: int) -> None:
        """Drop ``block`` samples far behind the rear axle and draw ``block`` new ones ahead."""
        b = self.block
        self._z[car, :-b] = self._z[car, b:].copy()
        self._s0[car] += b * self.spacing
        self._filled[car] -= b
        self._extend(car, b)

    def _at(self, s: np.ndarray) -> np.ndarray:
        idx = (s - self._s0) / self.spacing
        i0 = np.floor(idx).astype(np.int64)
        frac = idx - i0
        rows = np.arange(self.n)
        return self._z[rows, i0] * (1.0 - frac) + self._z[rows, i0 + 1] * frac

    def heights(self, s_front: np.ndarray, wheelbase: float) -> np.ndarray:
        s = np.broadcast_to(np.asarray(s_front, dtype=float), (self.n,))
        ahead = (s - self._s0) / self.spacing + 2 >= self._width
        for car in np.flatnonzero(ahead):
            while (s[car] - self._s0[car]) / self.spacing + 2 >= self._width:
                self._shift(int(car))
        behind = (s - wheelbase - self._s0) / self.spacing < 0
        if behind.any():
            raise ValueError("road positions must not decrease by more than the kept history")
        return np.stack([self._at(s), self._at(s - wheelbase)], axis=1)
