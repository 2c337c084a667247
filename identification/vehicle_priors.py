"""Stated priors of the vehicle-test family (issue #13 item 7), registered in the shared
prior table (:mod:`.priors`) under ``"vehicle.<key>"`` when this light module is imported
(:mod:`.api` imports it, so the table that ``identify(..., priors=...)`` resolves holds them).

The vehicle family applies them as stated ranges: a candidate whose fitted value leaves a
range is not accepted and the report says the prior decided (a prior the baseline model
already violates does not decide; ``plausibility`` reports that value).
"""

from __future__ import annotations

import math

from . import priors as _priors

#: stated priors: parameter -> (lower, upper, why). A candidate outside is not accepted
#: and the report says the prior decided. Overridable per call (``priors=``).
PRIORS: dict[str, tuple[float, float, str]] = {
    "cf": (5.0, 400.0, "axle cornering stiffness / mass, m/s^2/rad: cars, SUVs, trucks [est]"),
    "cr": (5.0, 400.0, "axle cornering stiffness / mass, m/s^2/rad [est]"),
    "steering_ratio": (5.0, 40.0, "steering-wheel / road-wheel angle (vehicle.params)"),
    "k2_ratio": (
        0.6,
        1.4,
        "yaw dynamic index k^2 / (a b) (k^2 = Iz / m), free when the sidecar declares no yaw "
        "inertia: road cars ~0.8-1.1 (domain notes), widened for vans and sports cars [est]",
    ),
    "a_share": (
        0.35,
        0.6,
        "front axle distance / wheelbase a / L: rear-heavy sports cars to front-heavy vans [est]",
    ),
    "understeer_gradient": (
        0.0,
        0.03,
        "rad/(m/s^2): road cars understeer (K_us > 0; 0.03 = 17 deg/g, a truck) [est]",
    ),
    "time_delay.tau_s": (-1.0, 1.0, "CAN-IMU skew, s: logs misaligned beyond this [est]"),
    "first_order_lag.tau_s": (0.0, 1.0, "sensor filter time constant, s [est]"),
    "tire_relaxation.sigma_m": (0.0, 5.0, "relaxation length, m: ~0.3-1.5 for car tyres [est]"),
    "tire_saturation.mu": (0.2, 2.0, "peak friction coefficient: ice to slicks [est]"),
    "road_bank.bank_rad": (-0.15, 0.15, "road crossfall, rad: roads up to ~8 deg [est]"),
    "steering_friction.play_rad": (0.0, 0.2, "on-centre play at the steering wheel, rad [est]"),
    "speed_dependent_understeer.cf_speed_slope": (
        -0.05,
        0.05,
        "relative change of c_f per m/s [est]",
    ),
    "sensor_bias/r.bias": (-0.2, 0.2, "yaw-rate bias, rad/s [est]"),
    "sensor_bias/ay.bias": (-3.0, 3.0, "lateral-acceleration bias, m/s^2 [est]"),
    "sensor_bias/delta_sw.bias": (-0.35, 0.35, "steering-angle offset, rad (20 deg) [est]"),
    "imu_misalignment.e": (-0.5, 0.5, "roll/pitch rate leaking into the yaw gyro [est]"),
    "coupling/ax.kappa": (-0.6, 0.6, "ax in ay: mount yaw misalignment up to ~30 deg [est]"),
    "coloured_disturbance.ratio": (1.5, 40.0, "band peak over the background [est]"),
    "steering_compliance.k_c": (0.0, 0.05, "road-wheel angle lost per N m, rad/(N m) [est]"),
}

PRIOR_PREFIX = "vehicle."  # the vehicle family's keys in the shared table (.priors)
for _k, (_lo, _hi, _why) in PRIORS.items():
    _priors.register(
        PRIOR_PREFIX + _k, _priors.Prior(_lo, _hi, max((_hi - _lo) / 2, 1e-12), "", _why)
    )


def active_priors() -> dict[str, tuple[float, float, str]]:
    """The vehicle priors of the active table (``identify(..., priors=...)`` overrides them
    under ``"vehicle.<key>"``, e.g. ``"vehicle.tire_relaxation.sigma_m": (0.0, 0.5)``; None
    drops one); an unknown ``vehicle.`` key is a ValueError naming the allowed ones."""
    table = _priors.active()
    out = {}
    for key, pr in table.items():
        if not key.startswith(PRIOR_PREFIX):
            continue
        k = key[len(PRIOR_PREFIX) :]
        if k not in PRIORS:
            raise ValueError(
                f"priors: unknown prior {key!r}: allowed "
                + ", ".join(PRIOR_PREFIX + n for n in PRIORS)
            )
        out[k] = (pr.lo, pr.hi, pr.why)
    for k in PRIORS:  # dropped (None) by the caller: no prior
        if PRIOR_PREFIX + k not in table:
            out[k] = (-math.inf, math.inf, "dropped by the caller")
    return out
