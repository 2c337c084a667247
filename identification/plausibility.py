"""Physical plausibility of identified parameters (``plausibility`` in identification.json).

A fit always returns numbers; a steering angle logged in degrees but declared rad gives a
steering ratio x57 too large, a flipped sign convention a negative cornering stiffness. Each
final-model parameter with a rule below is checked and every one outside its range is listed
with the allowed range and the likely cause, never silently reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from aerohandling.vehicle.params import PLAUSIBLE_STEERING_RATIO

DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Rule:
    """Allowed range [lo, hi] (bounds excluded where ``open_lo``) of a parameter, its unit,
    and the likely cause of a value outside (a function of the value)."""

    lo: float
    hi: float
    unit: str
    cause: Callable[[float], str]
    open_lo: bool = False

    def ok(self, v: float) -> bool:
        return (v > self.lo if self.open_lo else v >= self.lo) and v <= self.hi

    def allowed(self) -> str:
        left = "(" if self.open_lo else "["
        return f"{left}{self.lo:g}, {self.hi:g}] {self.unit}".strip()


def _ratio_cause(v: float) -> str:
    lo, hi = PLAUSIBLE_STEERING_RATIO
    if lo <= v / DEG <= hi:
        return (
            f"delta_sw looks logged in deg while its unit says rad (ratio / 57.3 = {v / DEG:.3g} "
            "is plausible): declare signals.delta_sw.unit 'deg'"
        )
    if lo <= v * DEG <= hi:
        return (
            f"delta_sw looks logged in rad while its unit says deg (ratio x 57.3 = {v * DEG:.3g} "
            "is plausible): declare signals.delta_sw.unit 'rad'"
        )
    if v < 0:
        return "a sign convention differs: delta_sw, r and ay are all left-positive (FORMAT §1)"
    return "delta_sw scaled wrongly (unit or a column of another quantity) or a wrong wheelbase"


def _sign(what: str) -> Callable[[float], str]:
    return lambda v: f"{what}: check the sign conventions and units of the signals (FORMAT §1)"


def _lag(v: float) -> str:
    return "a negative lag means the output leads the input: the time bases are misaligned"


#: rules by (effect, parameter); effect None: any effect
RULES: dict[tuple[str | None, str], Rule] = {
    (None, "steering_ratio"): Rule(*PLAUSIBLE_STEERING_RATIO, "", _ratio_cause),
    (None, "cf_per_mass"): Rule(0.0, 1e4, "m/s^2/rad", _sign("cornering stiffness <= 0"), True),
    (None, "cr_per_mass"): Rule(0.0, 1e4, "m/s^2/rad", _sign("cornering stiffness <= 0"), True),
    ("first_order_lag", "tau_s"): Rule(0.0, 10.0, "s", _lag),
    ("time_delay", "tau_s"): Rule(0.0, 10.0, "s", _lag),  # vehicle: a skew, either sign
    ("tire_relaxation", "sigma_m"): Rule(0.0, 10.0, "m", _lag),
    ("added_mass", "c_m"): Rule(0.0, 100.0, "", _sign("added mass <= 0"), True),
    ("added_mass", "c_j"): Rule(0.0, 100.0, "", _sign("added inertia <= 0"), True),
    (None, "fn_hz"): Rule(0.0, 1e5, "Hz", _sign("resonance frequency <= 0"), True),
    (None, "zeta"): Rule(0.0, 100.0, "", _sign("negative damping ratio")),
}
#: vehicle tests: the CAN-IMU skew of time_delay/delta_sw may have either sign
VEHICLE_SKEW = Rule(-2.0, 2.0, "s", lambda v: "a CAN-IMU skew over 2 s: the logs are misaligned")


def _rule(kind: str, effect: str, name: str) -> Rule | None:
    if kind == "vehicle_test" and effect == "time_delay" and name == "tau_s":
        return VEHICLE_SKEW
    return RULES.get((effect, name)) or RULES.get((None, name))


def check(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``plausibility`` list of a report document: one entry per final-model parameter
    outside its rule's range, ``{"parameter", "value", "allowed", "unit", "likely_cause"}``
    (``value`` None: not finite)."""
    out = []
    kind = doc.get("kind", "")
    for key, v in doc["final"]["parameters"].items():
        parts = key.split(".")
        if len(parts) < 3:
            continue
        effect, name = parts[1].split("/")[0], parts[-1]
        rule = _rule(kind, effect, name)
        if rule is None:
            continue
        finite = isinstance(v, (int, float)) and math.isfinite(v)
        if finite and rule.ok(float(v)):
            continue
        out.append(
            {
                "parameter": key,
                "value": v if finite else None,
                "allowed": rule.allowed(),
                "unit": rule.unit,
                "likely_cause": rule.cause(float(v)) if finite else "the fit did not converge",
            }
        )
    return out
