"""The effect library: the FORMAT.md §2 vocabulary as a registry of augmentations.

Each :class:`EffectSpec` says which bundle kinds it applies to, which residual findings call
for it (diagnostic *families*: ``forcing`` = structure at the input / forcing frequencies,
``mean``, ``trend``, ``spectral`` = residual PSD peak, ``whiteness`` = Ljung-Box on the whitened
residual), its parameters and what it does. A model module implements the augmentation itself:
``problem.make_terms(effect, fit, diagnosis)`` returns the candidate :class:`~.core.Term` s and
``problem.design`` knows how each term changes the prediction.
"""

from __future__ import annotations

from dataclasses import dataclass

FO, VT, LT = "forced_oscillation", "vehicle_test", "load_time_series"


@dataclass(frozen=True)
class EffectSpec:
    name: str
    kinds: tuple[str, ...]
    families: tuple[str, ...]
    parameters: tuple[str, ...]
    description: str


_SPECS = (
    EffectSpec(
        "added_mass",
        (FO,),
        ("forcing", "mean"),
        ("c_m", "c_j"),
        "s^2 term of Eq. 14 (heave, c_m) or Eq. 15 (pitch, c_j): G2 = -2 c_m V/(A L), "
        "-2 c_j IV/(A L^3)",
    ),
    EffectSpec(
        "aero_stiffness",
        (FO,),
        ("forcing", "mean"),
        ("dG0",),
        "dynamic stiffness different from the static derivative: G0 += dG0 in the dynamic runs",
    ),
    EffectSpec(
        "aero_damping",
        (FO,),
        ("forcing", "mean"),
        ("dG1",),
        "extra rate term: G1 += dG1 (heave; pitch damping is already free through R*)",
    ),
    EffectSpec(
        "time_delay",
        (FO, VT),
        ("forcing",),
        ("tau_s",),
        "pure delay e^{-s tau} of the measurement chain (FO) or of the CAN input against the "
        "IMU outputs (vehicle, either sign)",
    ),
    EffectSpec(
        "first_order_lag",
        (FO, VT),
        ("forcing",),
        ("tau_s",),
        "1/(1 + tau s) on the measured output (sensor filter)",
    ),
    EffectSpec(
        "sensor_resonance",
        (FO, VT, LT),
        ("forcing", "spectral", "whiteness"),
        ("fn_hz", "zeta"),
        "second-order mode of the balance / mount in cascade with the output (also colours "
        "the noise: PSD peak at fn, fixed in Hz across speeds)",
    ),
    EffectSpec(
        "nonlinear_stiffness",
        (FO,),
        ("forcing", "mean"),
        ("k2", "k3"),
        "k2 q^2 or k3 q^3 on the motion input (2nd / 3rd harmonics, static curvature)",
    ),
    EffectSpec("offset", (FO, LT), ("mean",), ("offset",), "constant added in the dynamic runs"),
    EffectSpec("drift", (FO, VT, LT), ("trend",), ("rate_per_s",), "linear drift within each run"),
    EffectSpec(
        "coupling",
        (FO, VT, LT),
        ("forcing", "mean"),
        ("kappa",),
        "crosstalk from another channel (balance interaction; phone-frame yaw misalignment "
        "putting ax into ay; coherent load channels)",
    ),
    EffectSpec(
        "periodic_disturbance",
        (FO, LT),
        ("spectral", "whiteness"),
        ("f_hz", "amplitude"),
        "sinusoid at a frequency not a forcing harmonic (narrow PSD line)",
    ),
    EffectSpec(
        "coloured_disturbance",
        (FO, VT, LT),
        ("spectral", "whiteness"),
        ("fn_hz", "zeta"),
        "band-limited random disturbance (broad PSD bump, noise-model factor); for loads it "
        "collapses on the Strouhal number across speeds",
    ),
    EffectSpec(
        "tire_relaxation",
        (VT,),
        ("forcing",),
        ("sigma_m",),
        "first-order lag of the slip angles with time constant sigma / v",
    ),
    EffectSpec(
        "steering_compliance",
        (VT,),
        ("forcing",),
        ("k_c",),
        "road-wheel angle reduced in proportion to the front lateral force",
    ),
    EffectSpec(
        "sensor_bias",
        (VT,),
        ("mean", "forcing"),
        ("bias",),
        "constant bias of an output (yaw rate, lateral acceleration) or of the steering angle",
    ),
)

#: name -> specification
EFFECTS: dict[str, EffectSpec] = {s.name: s for s in _SPECS}

#: extra families per (kind, effect): on a vehicle test the base model's free cornering
#: stiffnesses absorb most of a lag or skew, whose remaining trace is a coloured residual
EXTRA_FAMILIES: dict[tuple[str, str], tuple[str, ...]] = {
    (VT, "time_delay"): ("whiteness",),
    (VT, "first_order_lag"): ("whiteness",),
    (VT, "tire_relaxation"): ("whiteness",),
}


def effects_for(kind: str, families: set[str]) -> list[EffectSpec]:
    """Effects applicable to ``kind`` that one of the diagnosed ``families`` calls for."""
    return [
        s
        for s in _SPECS
        if kind in s.kinds
        and (set(s.families) | set(EXTRA_FAMILIES.get((kind, s.name), ()))) & families
    ]
