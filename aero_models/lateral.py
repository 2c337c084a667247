"""Quasi-steady lateral aerodynamics: side force, yaw and roll moment from aero sideslip.

Sign convention (ISO 8855, see :mod:`aerohandling.aero_models.coefficients`). At the aero reference
point (``x_ref`` ahead of the CG) the car moves relative to the air with

    u_rel = U - w_x                    (U: forward speed, w_x: wind along +x)
    v_rel = v_y + x_ref r - w_y        (v_y: CG lateral velocity, r: yaw rate, w_y: wind, +left)

and the aerodynamic sideslip is ``beta = atan2(-v_rel, u_rel)``: positive when the relative
airflow blows from the right toward the left (the classic "yaw angle" of the car in the
wind), so dCY/dbeta > 0 (pushed left, with the flow), dCMZ/dbeta > 0 (centre of pressure ahead
of the reference point: nose pushed left), dCMX/dbeta < 0 (a leftward force above the ground
rolls the car left-side-down). A wind from the left (w_y < 0) gives beta < 0: CY < 0 (pushed
right), CMZ < 0 (nose right), CMX > 0 (right side down).

Coefficients returned here are referenced to the nominal dynamic pressure 0.5 rho U^2: they
include the factor (V_rel/U)^2, so they add to the wake fluctuation coefficients and convert
with ``coefficients_to_loads(C, U, ...)``. The optional first-order lag (unsteady admittance)
acts on the wind input with time constant tau = k L / U.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from aerohandling.aero_models.coefficients import coefficients_to_loads
from aerohandling.aero_models.wind import WindSpec
from aerohandling.core.config import (
    NonNegative,
    Positive,
    Quantity,
    Section,
    config_path,
    load_config,
)


class BodyGeometry(Section):
    length: Positive
    frontal_area: Positive
    air_density: Positive
    x_ref: Quantity
    z_ref: Quantity


class LateralDerivatives(Section):
    """Per-radian slopes of CY, CMZ, CMX with beta (about the aero reference point)."""

    dCY_dbeta: Quantity
    dCMZ_dbeta: Quantity
    dCMX_dbeta: Quantity


class Admittance(Section):
    """First-order lag of the wind input, tau = k L / U (k = 0: quasi-steady)."""

    k: NonNegative


class LateralAeroConfig(Section):
    name: str
    description: str = ""
    body: BodyGeometry
    derivatives: LateralDerivatives
    admittance: Admittance
    shape: Literal["linear", "sin2b"] = "linear"
    wind: WindSpec

    @property
    def slopes(self) -> np.ndarray:
        d = self.derivatives
        return np.array([d.dCY_dbeta.value, d.dCMZ_dbeta.value, d.dCMX_dbeta.value])


def load_lateral_config(path: str | Path | None = None) -> LateralAeroConfig:
    """Load ``configs/aero/hatchback_lateral.yaml`` (or another file)."""
    return load_config(path or config_path("aero", "hatchback_lateral.yaml"), LateralAeroConfig)


def aero_sideslip(
    vy: Any,
    r: Any,
    U: Any,
    x_ref: float,
    wind_lateral: Any = 0.0,
    wind_longitudinal: Any = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(beta (rad), V_rel (m/s)) at the reference point; inputs broadcast, e.g. (N,)."""
    v_rel = np.asarray(vy, dtype=float) + x_ref * np.asarray(r, dtype=float) - wind_lateral
    u_rel = np.asarray(U, dtype=float) - wind_longitudinal
    return np.arctan2(-v_rel, u_rel), np.hypot(u_rel, v_rel)


def quasi_steady_coefficients(
    beta: Any, slopes: Any, shape: Literal["linear", "sin2b"] = "linear"
) -> np.ndarray:
    """[CY, CMZ, CMX] (..., 3) at sideslip ``beta`` (rad), referenced to q at V_rel.

    ``linear``: C = dC/dbeta beta; ``sin2b``: C = dC/dbeta sin(2 beta)/2 (same slope at 0,
    saturating toward 45 deg, for large crosswind angles).
    """
    beta = np.asarray(beta, dtype=float)
    g = beta if shape == "linear" else 0.5 * np.sin(2 * beta)
    return g[..., None] * np.asarray(slopes, dtype=float)


def lateral_coefficients(
    vy: Any,
    r: Any,
    wind_lateral: Any,
    U: Any,
    config: LateralAeroConfig,
    wind_longitudinal: Any = 0.0,
) -> np.ndarray:
    """Pure quasi-steady form: [CY, CMZ, CMX] (N, 3) referenced to 0.5 rho U^2."""
    beta, v = aero_sideslip(vy, r, U, config.body.x_ref.value, wind_lateral, wind_longitudinal)
    c = quasi_steady_coefficients(beta, config.slopes, config.shape)
    return c * (v / np.asarray(U, dtype=float))[..., None] ** 2


def lateral_loads(
    vy: Any,
    r: Any,
    wind_lateral: Any,
    U: Any,
    config: LateralAeroConfig,
    wind_longitudinal: Any = 0.0,
) -> np.ndarray:
    """[Fy (N), Mz (N m), Mx (N m)] (N, 3) about the aero reference point."""
    b = config.body
    c = lateral_coefficients(vy, r, wind_lateral, U, config, wind_longitudinal)
    return coefficients_to_loads(c, U, b.air_density.value, b.frontal_area.value, b.length.value)


class LateralAero:
    """Streaming lateral aero for N cars with the admittance lag on the wind input.

    ``step`` updates the lagged wind over ``dt`` (input held, exact first-order solution) and
    returns the coefficients at the end of the step, (N, 3), referenced to 0.5 rho U^2.
    """

    def __init__(
        self, config: LateralAeroConfig | None = None, n: int = 1, U: float = 33.3
    ) -> None:
        self.config = config or load_lateral_config()
        self.n = int(n)
        self.U = float(U)
        self.reset()

    def reset(
        self, wind_lateral: Any = 0.0, wind_longitudinal: Any = 0.0, cars: Any = None
    ) -> None:
        """Set the lagged wind state (m/s) of all cars, or of the indices ``cars``."""
        if cars is None:
            self._wy = np.broadcast_to(np.asarray(wind_lateral, float), (self.n,)).copy()
            self._wx = np.broadcast_to(np.asarray(wind_longitudinal, float), (self.n,)).copy()
        else:
            self._wy[cars] = wind_lateral
            self._wx[cars] = wind_longitudinal

    @property
    def lagged_wind(self) -> tuple[np.ndarray, np.ndarray]:
        """Current lagged (lateral, longitudinal) wind, (N,) each."""
        return self._wy.copy(), self._wx.copy()

    def step(
        self,
        vy: Any,
        r: Any,
        wind_lateral: Any,
        dt: float,
        *,
        U: Any = None,
        wind_longitudinal: Any = 0.0,
    ) -> np.ndarray:
        U = self.U if U is None else U
        k = self.config.admittance.k.value
        if k > 0:
            tau = k * self.config.body.length.value / np.asarray(U, dtype=float)
            a = np.exp(-dt / tau)
            self._wy = a * self._wy + (1 - a) * np.asarray(wind_lateral, float)
            self._wx = a * self._wx + (1 - a) * np.asarray(wind_longitudinal, float)
        else:
            self._wy = np.broadcast_to(np.asarray(wind_lateral, float), (self.n,)).copy()
            self._wx = np.broadcast_to(np.asarray(wind_longitudinal, float), (self.n,)).copy()
        return lateral_coefficients(vy, r, self._wy, U, self.config, self._wx)
