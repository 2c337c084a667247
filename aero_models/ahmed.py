"""The seed paper's Ahmed model (12.5 deg slant): aero parameter file and the Fig. 7 case.

``configs/aero/ahmed_12p5.yaml`` holds the wind-tunnel-scale body (L = 1.044 m) with every
value's provenance; :func:`load_aero_params` turns it into
:class:`~aerohandling.aero_models.transient.TransientAeroParams`. The Fig. 7 case maps it x4 by
similarity (:func:`~aerohandling.aero_models.transient.full_scale`) onto the half-car
``configs/vehicles/ ahmed_x4_ride.yaml``; that case, which needs the vehicle, is
:func:`aerohandling.envs.coupling.fig7`.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict

from aerohandling.core.config import (
    ConfigError,
    Positive,
    Quantity,
    Section,
    config_path,
    load_config,
)

from .transient import TransientAeroParams

DEFAULT_AERO = "ahmed_12p5"
SCALE_FACTOR = 4.0  # seed §2.3: "the Ahmed model scaled up by a factor of four"


class AeroBodySection(Section):
    length: Positive  # L, m
    frontal_area: Positive  # A, m^2
    volume: Positive  # V, m^3
    volume_inertia: Positive  # IV = integral (x^2 + z^2) dV, m^5


class AeroCoefficientSection(Section):
    drag: Quantity  # CX at the default position
    lift_mean: Quantity  # CZbar (up +)
    pitch_mean: Quantity  # CMYbar (nose up +)
    dCZ_dzL: Quantity  # per unit z/L
    dCZ_dtheta: Quantity  # per rad
    dCMY_dzL: Quantity  # per unit z/L
    dCMY_dtheta: Quantity  # per rad


class UnsteadySection(Section):
    R12_star: Quantity  # R/L of Eq. (7), signed
    R22_star: Quantity  # R/L of Eq. (9), signed
    c_m: Quantity  # added-mass coefficient, Eq. (14)
    c_j: Quantity  # added moment-of-inertia coefficient, Eq. (15)


class AeroParamSet(BaseModel):
    """A transient-aero parameter file (``configs/aero/*.yaml``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str = ""
    reference_speed: Positive  # m/s, where the derivatives were measured
    air_density: Positive  # kg/m^3
    body: AeroBodySection
    coefficients: AeroCoefficientSection
    unsteady: UnsteadySection

    def params(self) -> TransientAeroParams:
        b, c, u = self.body.values(), self.coefficients.values(), self.unsteady.values()
        return TransientAeroParams(
            L=b["length"],
            A=b["frontal_area"],
            V=b["volume"],
            IV=b["volume_inertia"],
            CX=c["drag"],
            CZ_mean=c["lift_mean"],
            CMY_mean=c["pitch_mean"],
            dCZ_dzL=c["dCZ_dzL"],
            dCZ_dtheta=c["dCZ_dtheta"],
            dCMY_dzL=c["dCMY_dzL"],
            dCMY_dtheta=c["dCMY_dtheta"],
            R12_star=u["R12_star"],
            R22_star=u["R22_star"],
            c_m=u["c_m"],
            c_j=u["c_j"],
        )


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    candidate = config_path("aero", f"{name_or_path}.yaml")
    if not candidate.exists():
        shipped = sorted(q.stem for q in config_path("aero").glob("*.yaml"))
        raise ConfigError(f"unknown aero set '{name_or_path}': allowed {shipped} or a path")
    return candidate


def load_aero_set(name_or_path: str | Path = DEFAULT_AERO) -> AeroParamSet:
    """The validated parameter file, with provenance per value."""
    return load_config(_resolve(name_or_path), AeroParamSet)


def load_aero_params(name_or_path: str | Path = DEFAULT_AERO) -> TransientAeroParams:
    """Numerical parameters of a shipped aero set (by name) or a YAML path."""
    return load_aero_set(name_or_path).params()
