"""The one place where the vehicle identification simulates its plant.

:func:`simulate_vehicle` takes a :class:`PlantParams` (per unit mass single track with the
effects as options) and a run's logged inputs at the rate they were sampled, and returns the
outputs at the same instants. It calls the project's shared model
``aerohandling.vehicle.single_track.simulate`` (the env's single track): the one vehicle
model of the project (issue #13 item 6); this function only maps the identification's
parameters onto it and picks the sub-step count.

Physics (ISO 8855, per unit mass; docs/physics.md for the shared model)::

    delta   = backlash(delta_sw, play) / i_s                  road-wheel angle
    alpha_f = delta - beta - a r / v,   alpha_r = -beta + b r / v   (kinematic slips)
    alpha_i' = v / sigma (alpha_i,kin - alpha_i)               (relaxation, sigma > 0)
    F_i     = MF(alpha_i; c_i(v), D_i = mu_i g l_i / L)        (linear c_i alpha_i if mu inf)
    c_f(v)  = c_f (1 + s_f (v - V_REF)),  c_r(v) = c_r (1 + s_r (v - V_REF))
    beta'   = (F_f + F_r) / v - r - g sin(bank) / v
    r'      = (a F_f - b F_r) / k^2
    ay      = F_f + F_r      (specific force: what an accelerometer reads)

Bank: positive when the road surface rises to the left; gravity then pulls the car to the
right (-g sin(bank) per unit mass on the body), the accelerometer reads tyre forces only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerohandling.vehicle import single_track as st

V_REF = st.SPEED_REF  # m/s, reference speed of the cornering-stiffness speed slopes
G = 9.80665
MF_C = 1.3  # Magic Formula shape factor (same meaning as Tyres.shape_factor) [est]: car tyre
#: units of the outputs a vehicle test may fit (docs/data_formats.md §1)
UNITS = {"r": "rad/s", "ay": "m/s^2", "beta": "rad"}
MF_E = -0.5  # Magic Formula curvature [est]: typical passenger-car value


@dataclass(frozen=True)
class PlantParams:
    """Per unit mass single track with the identification's vehicle-level effects."""

    wheelbase: float
    a: float
    k2: float
    steering_ratio: float
    cf: float
    cr: float
    relaxation_length: float = 0.0
    mu_f: float = math.inf
    mu_r: float = math.inf
    cf_speed_slope: float = 0.0
    cr_speed_slope: float = 0.0
    steering_play: float = 0.0

    def single_track(self):
        """These values as the project's model parameters
        (:class:`aerohandling.vehicle.single_track.SingleTrackParams`; tyre shape and gravity
        as this module states them)."""
        return st.SingleTrackParams(
            wheelbase=self.wheelbase,
            a=self.a,
            k2=self.k2,
            steering_ratio=self.steering_ratio,
            cf=self.cf,
            cr=self.cr,
            relaxation_length=self.relaxation_length,
            mu_f=self.mu_f,
            mu_r=self.mu_r,
            mf_c=MF_C,
            mf_e=MF_E,
            gravity=G,
            cf_speed_slope=self.cf_speed_slope,
            cr_speed_slope=self.cr_speed_slope,
            steering_play=self.steering_play,
        )

    @property
    def b(self) -> float:
        return self.wheelbase - self.a


HOLDS = ("linear", "zoh")


def simulate_vehicle(
    p: PlantParams,
    delta_sw: np.ndarray,
    v: np.ndarray,
    fs: float,
    bank: float = 0.0,
    hold: str = "linear",
    substeps: int | None = None,
) -> dict[str, np.ndarray]:
    """``{"r", "ay", "beta", "delta"}`` at the sample instants for the steering-wheel angle
    ``delta_sw`` (rad) and speed ``v`` (m/s) sampled at ``fs``.

    ``hold``: how the input runs between its samples. ``"linear"`` (default): the log
    samples a continuous signal (a steering wheel, a speed), reconstructed linearly between
    samples (error O(h^2)); ``"zoh"``: each sample held over its interval (a simulator's or a
    controller's output, constant between updates). Measured on a log sampled at 100 Hz from
    a 1 kHz simulation of a smooth steering input: ZOH fakes a 4 ms input delay and a 12 ms ay
    lag (dBIC -56 and -44, tests/test_identification_vehicle.py), linear fits to noise level.
    """
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")
    vv = np.asarray(v, float)
    vmax, vmin = float(np.max(vv)), max(float(np.min(vv)), 1.0)
    # RK4 sub-steps: h x (fastest rate) <= 1 (the shared model's default, 0.5, is tuned for
    # 1e-6 accuracy; the identification needs ~1e-4 of the output rms and runs it thousands
    # of times)
    rate = (p.cf + p.cr) / vmin + (vmax / p.relaxation_length if p.relaxation_length else 0.0)
    n_sub = max(1, int(np.ceil(rate / fs))) if substeps is None else int(substeps)
    sp = p.single_track()
    res = st.simulate(sp, delta_sw, vv, fs, bank=bank, hold=hold, substeps=n_sub)
    return {"r": res.r, "ay": res.ay, "beta": res.beta, "delta": res.delta}
