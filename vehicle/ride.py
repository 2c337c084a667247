"""Four-DOF half-car ride model of the seed paper, Eqs. (1)-(4).

Coordinates q = [z, theta, z_f, z_r]: body heave (m, up), body pitch (rad, **nose up**, the
seed's sign; ISO 8855 pitch is the opposite), front and rear wheel hop (m, up). Springs and
dampers are per corner; the body sees two corners per axle. Road inputs z_f0, z_r0 (m); the
rear input is the front one delayed by wheelbase / U.

Motion-induced aero loads enter as a :class:`RideAeroCoupling`: the generalised aero force on
[z, theta] is ``-(M_a q'' + C_a q' + K_a q)``, so the s^2 terms of the full-unsteady model are
added mass and inertia in the mass matrix, the s terms aero damping, the constants aero
stiffness (no improper transfer functions, no numerical differentiation). Mean aero loads and
any other aero forces enter as inputs F_z (N, up) and M_y (N m, nose up) at the CG.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .linear import StateSpace
from .params import Ride

RIDE_STATES = ("z", "theta", "z_f", "z_r", "z_dot", "theta_dot", "z_f_dot", "z_r_dot")
RIDE_INPUTS = ("z_f0", "z_r0", "F_z", "M_y")
RIDE_OUTPUTS = ("z", "theta", "z_f", "z_r", "F_tyre_f", "F_tyre_r")


def _zeros() -> np.ndarray:
    return np.zeros((2, 2))


@dataclass(frozen=True)
class RideAeroCoupling:
    """Motion-dependent aero on [z, theta]: force -(mass q'' + damping q' + stiffness q).

    Units: mass [[kg, kg m], [kg m, kg m^2]], damping per second, stiffness per metre/radian.
    A negative stiffness entry is a destabilising (negative) aero stiffness.
    """

    mass: np.ndarray = field(default_factory=_zeros)
    damping: np.ndarray = field(default_factory=_zeros)
    stiffness: np.ndarray = field(default_factory=_zeros)

    def __post_init__(self) -> None:
        for name in ("mass", "damping", "stiffness"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (2, 2) or not np.isfinite(a).all():
                raise ValueError(f"RideAeroCoupling.{name} must be a finite 2x2 array, got {a}")
            object.__setattr__(self, name, a)


class HalfCar:
    """Linear half-car: mass, damping and stiffness matrices and the state-space model."""

    def __init__(self, ride: Ride, aero: RideAeroCoupling | None = None) -> None:
        self.ride = ride
        self.aero = aero or RideAeroCoupling()

    @property
    def wheelbase(self) -> float:
        return self.ride.cg_to_front_axle.value + self.ride.cg_to_rear_axle.value

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, K, G): M q'' + C q' + K q = G [z_f0, z_r0, F_z, M_y]."""
        r = self.ride.values()
        lf, lr = r["cg_to_front_axle"], r["cg_to_rear_axle"]
        kf, kr, cf, cr = r["spring_front"], r["spring_rear"], r["damper_front"], r["damper_rear"]
        kt, m = r["tyre_stiffness"], r["unsprung_mass"]
        # suspension deflections: front z + lf theta - z_f, rear z - lr theta - z_r
        ef = np.array([1.0, lf, -1.0, 0.0])
        er = np.array([1.0, -lr, 0.0, -1.0])
        # body forces/moments: each axle has two corners
        Ks = np.zeros((4, 4))
        Cs = np.zeros((4, 4))
        # row z: -2 kf ef - 2 kr er ; row theta: -2 lf kf ef + 2 lr kr er
        # row zf: +kf ef ; row zr: +kr er  (Eqs. 1-4 moved to the left-hand side)
        Ks[0] = 2 * kf * ef + 2 * kr * er
        Ks[1] = 2 * lf * kf * ef - 2 * lr * kr * er
        Ks[2] = -kf * ef
        Ks[3] = -kr * er
        Cs[0] = 2 * cf * ef + 2 * cr * er
        Cs[1] = 2 * lf * cf * ef - 2 * lr * cr * er
        Cs[2] = -cf * ef
        Cs[3] = -cr * er
        Ks[2, 2] += kt
        Ks[3, 3] += kt
        M = np.diag([r["sprung_mass"], r["pitch_inertia"], m, m])
        M[:2, :2] += self.aero.mass
        Cs[:2, :2] += self.aero.damping
        Ks[:2, :2] += self.aero.stiffness
        G = np.zeros((4, 4))
        G[2, 0] = kt
        G[3, 1] = kt
        G[0, 2] = 1.0
        G[1, 3] = 1.0
        return M, Cs, Ks, G

    def state_space(self) -> StateSpace:
        """x = [q, q'], u = [z_f0, z_r0, F_z, M_y], y = [q, tyre forces]."""
        M, C, K, G = self.matrices()
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ C]])
        B = np.vstack([np.zeros((4, 4)), Minv @ G])
        kt = self.ride.tyre_stiffness.value
        Cy = np.zeros((6, 8))
        Cy[:4, :4] = np.eye(4)
        Dy = np.zeros((6, 4))
        # dynamic tyre force (compression +) per corner: kt (z_0 - z_wheel)
        Cy[4, 2], Dy[4, 0] = -kt, kt
        Cy[5, 3], Dy[5, 1] = -kt, kt
        return StateSpace(A, B, Cy, Dy, RIDE_STATES, RIDE_INPUTS, RIDE_OUTPUTS)

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) from the generalised eigenproblem K v = w^2 M v."""
        M, _, K, _ = self.matrices()
        w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
        return np.sort(np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi))

    def road_response(self, f_hz: np.ndarray, speed: float, output: str = "z") -> np.ndarray:
        """Complex response of ``output`` to a front road input z_f0, the rear following
        wheelbase / speed later (the seed's Fig. 7 quantity for output 'z')."""
        ss = self.state_space()
        f = np.asarray(f_hz, dtype=float)
        hf = ss.frequency_response(f, "z_f0", output)
        hr = ss.frequency_response(f, "z_r0", output)
        return hf + hr * np.exp(-2j * np.pi * f * self.wheelbase / speed)


def two_mass_estimates(ride: Ride) -> dict[str, float]:
    """Classic quarter-car estimates per axle (Hz): body bounce with spring and tyre in series,
    and wheel hop with spring and tyre in parallel; the sprung mass is shared by static load."""
    r = ride.values()
    lf, lr = r["cg_to_front_axle"], r["cg_to_rear_axle"]
    wb = lf + lr
    out = {}
    for axle, k, share in (
        ("front", r["spring_front"], lr / wb),
        ("rear", r["spring_rear"], lf / wb),
    ):
        ms = r["sprung_mass"] * share / 2
        kt = r["tyre_stiffness"]
        keff = k * kt / (k + kt)
        out[f"body_{axle}"] = float(np.sqrt(keff / ms) / (2 * np.pi))
        out[f"wheel_hop_{axle}"] = float(np.sqrt((k + kt) / r["unsprung_mass"]) / (2 * np.pi))
    return out
