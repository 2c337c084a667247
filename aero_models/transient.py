"""Transient (motion-induced) aerodynamic loads in the vertical plane, seed paper Eqs. (5)-(15).

The transfer matrix G maps the normalised motion (z/L, theta) to the transient coefficients
(dCZ, dCMY), Eq. (5)::

    [dCZ, dCMY]^T = G(s) [z/L, theta]^T

Signs follow the seed: z up (m), theta nose up (rad), CZ lift up, CMY nose up. Every entry of
G is a quadratic polynomial in the dimensionless Laplace variable ``p = s L / U``::

    G(p) = G0 + G1 p + G2 p^2,    at s = j omega:  p = j 2 pi f*,  f* = f L / U

with (QUM = quasi-unsteady model, Eqs. 6-9; FUM = full-unsteady model, Eqs. 14-15)::

    G0 = [[dCZ/d(z/L),  dCZ/dtheta],       G1 = -[[Z,          R*12 Z],
          [dCMY/d(z/L), dCMY/dtheta]]              [dCMY/dth,   R*22 dCMY/dth]]
    Z  = dCZ/dtheta + CX   (the rate of z or theta acts as a change of inflow angle)
    G2 = 0 (QUM);  G2 = -[[2 c_m V / (A L), 0], [0, 2 c_j IV / (A L^3)]] (FUM)

The FUM s^2 coefficients of Eqs. (14)-(15), -2 c_m V L / (U^2 A) and -2 c_j IV / (U^2 A L),
are exactly these G2 entries times (L/U)^2 and the inverse of the (L/U)^2 (1/L) scaling of the
input z/L. IV is the integral of (x^2 + z^2) dV over the body (m^5).

Coupled to the half-car (:mod:`aerohandling.vehicle.ride`), lift = q A (CZbar + dCZ) and pitching
moment = q A L (CMYbar + dCMY), q = rho U^2 / 2; the motion-dependent part becomes added mass,
aero damping and aero stiffness in :class:`~aerohandling.vehicle.ride.RideAeroCoupling`
(see :func:`coupling_matrices`), the mean part the inputs F_z, M_y (see :func:`mean_loads`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from aerohandling.aero_models.coefficients import load_scales

Kind = Literal["qum", "fum"]
Level = Literal["A", "B", "C", "D"]
KINDS: tuple[str, ...] = ("qum", "fum")
LEVELS: tuple[str, ...] = ("A", "B", "C", "D")
OUTPUTS: tuple[str, ...] = ("CZ", "CMY")
INPUTS: tuple[str, ...] = ("z", "theta")  # z means z/L (dimensionless), theta in rad


@dataclass(frozen=True)
class TransientAeroParams:
    """Body geometry and aerodynamic derivatives of one car (or wind-tunnel model). SI units.

    Geometry: ``L`` overall length (m, also the moment reference length), ``A`` frontal area
    (m^2), ``V`` body volume (m^3), ``IV`` = integral of (x^2 + z^2) dV (m^5).
    Mean coefficients at z = 0, theta = 0: ``CX`` drag, ``CZ_mean`` lift (up +), ``CMY_mean``
    pitching moment (nose up +). Static derivatives (per unit z/L, per rad): ``dCZ_dzL``,
    ``dCZ_dtheta``, ``dCMY_dzL``, ``dCMY_dtheta``. Unsteady: ``R12_star``, ``R22_star``
    (characteristic radii R/L, signed), ``c_m`` added-mass and ``c_j`` added moment-of-inertia
    coefficients (dimensionless).
    """

    L: float
    A: float
    V: float
    IV: float
    CX: float
    CZ_mean: float
    CMY_mean: float
    dCZ_dzL: float
    dCZ_dtheta: float
    dCMY_dzL: float
    dCMY_dtheta: float
    R12_star: float
    R22_star: float
    c_m: float
    c_j: float

    def __post_init__(self) -> None:
        for name in ("L", "A", "V", "IV"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"TransientAeroParams.{name} must be finite and > 0, got {v}")
        for name, v in self.__dict__.items():
            if not np.isfinite(v):
                raise ValueError(f"TransientAeroParams.{name} must be finite, got {v}")


def full_scale(params: TransientAeroParams, factor: float = 4.0) -> TransientAeroParams:
    """Geometrically similar body ``factor`` times larger: same coefficients (Reynolds number
    effects neglected), L x factor, A x factor^2, V x factor^3, IV x factor^5.

    Frequencies map by equal f* = f L / U (see :func:`equivalent_frequency`).
    """
    if not factor > 0:
        raise ValueError(f"factor must be > 0, got {factor}")
    k = float(factor)
    return replace(
        params, L=params.L * k, A=params.A * k**2, V=params.V * k**3, IV=params.IV * k**5
    )


def f_star(f_hz: np.ndarray | float, L: float, U: float) -> np.ndarray | float:
    """Non-dimensional frequency f* = f L / U."""
    return np.asarray(f_hz) * L / U


def equivalent_frequency(
    f_hz: np.ndarray | float, L_from: float, U_from: float, L_to: float, U_to: float
) -> np.ndarray | float:
    """Frequency (Hz) on body/speed ``to`` with the same f* as ``f_hz`` on ``from``."""
    return np.asarray(f_hz) * (L_from / U_from) * (U_to / L_to)


@dataclass(frozen=True)
class PrescribedMotion:
    """Prescribed heave and pitch with analytic rates, arrays of one shape (time samples).

    ``z`` m (up), ``z_dot`` m/s, ``z_ddot`` m/s^2, ``theta`` rad (nose up), ``theta_dot``
    rad/s, ``theta_ddot`` rad/s^2. Supply the derivatives analytically: the load model never
    differentiates numerically.
    """

    z: np.ndarray
    z_dot: np.ndarray
    z_ddot: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray

    @classmethod
    def sinusoid(
        cls,
        t: np.ndarray,
        motion: Literal["heave", "pitch"],
        amplitude: float,
        f_hz: float,
        phase: float = 0.0,
    ) -> PrescribedMotion:
        """x = amplitude sin(2 pi f t + phase) in heave (m) or pitch (rad), the other zero."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * np.pi * f_hz
        x = amplitude * np.sin(w * t + phase)
        xd = amplitude * w * np.cos(w * t + phase)
        xdd = -(w**2) * x
        zero = np.zeros_like(t)
        if motion == "heave":
            return cls(x, xd, xdd, zero, zero, zero)
        if motion == "pitch":
            return cls(zero, zero, zero, x, xd, xdd)
        raise ValueError(f"motion must be 'heave' or 'pitch', got {motion!r}")


@dataclass(frozen=True)
class TransientAeroModel:
    """Transfer matrix G of Eq. (5), QUM (Eqs. 6-9) or FUM (Eqs. 14-15 on top of the QUM)."""

    params: TransientAeroParams
    kind: Kind = "fum"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(G0, G1, G2), each 2x2 real: G(p) = G0 + G1 p + G2 p^2 with p = s L / U.

        Rows (dCZ, dCMY), columns (z/L, theta).
        """
        P = self.params
        zc = P.dCZ_dtheta + P.CX  # inflow-angle derivative of the lift incl. drag tilt
        G0 = np.array([[P.dCZ_dzL, P.dCZ_dtheta], [P.dCMY_dzL, P.dCMY_dtheta]])
        G1 = -np.array([[zc, P.R12_star * zc], [P.dCMY_dtheta, P.R22_star * P.dCMY_dtheta]])
        G2 = np.zeros((2, 2))
        if self.kind == "fum":
            G2[0, 0] = -2.0 * P.c_m * P.V / (P.A * P.L)
            G2[1, 1] = -2.0 * P.c_j * P.IV / (P.A * P.L**3)
        return G0, G1, G2

    def evaluate(self, p: np.ndarray | complex) -> np.ndarray:
        """G at dimensionless Laplace variable(s) ``p`` = s L / U; shape ``p.shape + (2, 2)``."""
        G0, G1, G2 = self.coefficients()
        p = np.asarray(p, dtype=complex)[..., None, None]
        return G0 + G1 * p + G2 * p**2

    def frequency_response(self, f_star: np.ndarray | float) -> np.ndarray:
        """Complex G(j 2 pi f*) for f* = f L / U; shape ``np.shape(f_star) + (2, 2)``."""
        return self.evaluate(2j * np.pi * np.asarray(f_star, dtype=float))

    def gain_phase(
        self, f_star: np.ndarray | float, output: str = "CZ", input: str = "z", deg: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gain |G_io| and phase angle G_io (rad, or deg) of one entry.

        ``output`` in ("CZ", "CMY"), ``input`` in ("z", "theta"); the z input is z/L. For the
        QUM, (CZ, z) and (CZ, theta) are Eqs. (10)-(11) and (12)-(13); the phase is the
        four-quadrant angle, which equals the seed's arctan while the real part is positive.
        """
        if output not in OUTPUTS or input not in INPUTS:
            raise ValueError(
                f"output must be in {OUTPUTS} and input in {INPUTS}, got {output!r}, {input!r}"
            )
        g = self.frequency_response(f_star)[..., OUTPUTS.index(output), INPUTS.index(input)]
        ph = np.angle(g)
        return np.abs(g), (np.degrees(ph) if deg else ph)

    def time_response(self, motion: PrescribedMotion, U: float) -> tuple[np.ndarray, np.ndarray]:
        """(dCZ(t), dCMY(t)) for a prescribed motion at speed ``U`` (m/s).

        dC = G0 [z/L, th] + (L/U) G1 [z'/L, th'] + (L/U)^2 G2 [z''/L, th'']: the s terms
        multiply the velocities, the s^2 terms the accelerations.
        """
        if not U > 0:
            raise ValueError(f"U must be > 0, got {U}")
        G0, G1, G2 = self.coefficients()
        L, tau = self.params.L, self.params.L / U
        q0 = np.stack([np.asarray(motion.z) / L, np.asarray(motion.theta)])
        q1 = np.stack([np.asarray(motion.z_dot) / L, np.asarray(motion.theta_dot)])
        q2 = np.stack([np.asarray(motion.z_ddot) / L, np.asarray(motion.theta_ddot)])
        dc = (
            np.tensordot(G0, q0, axes=1)
            + tau * np.tensordot(G1, q1, axes=1)
            + tau**2 * np.tensordot(G2, q2, axes=1)
        )
        return dc[0], dc[1]

    def with_body(
        self,
        L: float | None = None,
        A: float | None = None,
        V: float | None = None,
        IV: float | None = None,
    ) -> TransientAeroModel:
        """Same coefficients on another body geometry (None keeps the current value)."""
        P = self.params
        return replace(
            self,
            params=replace(
                P,
                L=P.L if L is None else L,
                A=P.A if A is None else A,
                V=P.V if V is None else V,
                IV=P.IV if IV is None else IV,
            ),
        )


@dataclass(frozen=True)
class CouplingMatrices:
    """Generalised aero force on q = [z, theta]: -(mass q'' + damping q' + stiffness q).

    Units: mass [[kg, kg m], [kg m, kg m^2]], damping [[N s/m, N s/rad], [N s, N m s/rad]],
    stiffness [[N/m, N/rad], [N, N m/rad]]; each (2, 2).
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray


def coupling_matrices(
    model: TransientAeroModel,
    U: float,
    rho: float,
    A: float | None = None,
    L: float | None = None,
    V: float | None = None,
    IV: float | None = None,
    level: Level = "D",
) -> CouplingMatrices:
    """Motion-dependent aero matrices on q = [z (m), theta (rad)] from the transfer matrix.

    The vehicle side (:func:`aerohandling.envs.coupling.ride_coupling`) wraps them into the
    half-car's ``RideAeroCoupling``.

    ``A``, ``L``, ``V``, ``IV`` (None: from ``model.params``) give the vehicle's geometry; the
    coefficients stay those of ``model``. ``level`` picks the seed's Fig. 7 aero models:
    "A" mean only (zero coupling), "B" + stiffness (G0), "C" + damping (G1), "D" + added mass
    and inertia (G2; equals the FUM when ``model.kind == "fum"``).

    Derivation. With q = rho U^2 / 2, the motion-induced lift and pitching moment on the CG are
    [F, M] = q A diag(1, L) dC and dC = G(p) [z/L, theta], p = s L / U, so
    [F, M] = q A diag(1, L) (G0 + G1 (L/U) s + G2 (L/U)^2 s^2) diag(1/L, 1) [z, theta].
    The half-car takes the generalised aero force as -(M_a q'' + C_a q' + K_a q), hence::

        K_a = -q A     diag(1, L) G0 diag(1/L, 1) = -q A [[dCZ/d(z/L)/L, dCZ/dth],
                                                          [dCMY/d(z/L), L dCMY/dth]]
        C_a = -q A L/U diag(1, L) G1 diag(1/L, 1) = rho U A / 2 [[Z,         L R*12 Z],
                                                                 [L dCMY/dth, L^2 R*22 dCMY/dth]]
        M_a = -q A (L/U)^2 diag(1, L) G2 diag(1/L, 1) = [[rho c_m V, 0], [0, rho c_j IV]]

    with Z = dCZ/dtheta + CX. Units: K_a [[N/m, N/rad], [N, N m/rad]], C_a [[N s/m, N s/rad],
    [N s, N m s/rad]], M_a [[kg, kg m], [kg m, kg m^2]]. Signs: a positive dCZ/d(z/L) (lift
    grows with ride height) gives K_a[0, 0] < 0, a negative (destabilising) aero stiffness in
    heave; a positive dCMY/dtheta likewise in pitch. Z > 0 gives positive heave damping (rising
    lowers the relative inflow angle). The added mass rho c_m V (kg) and inertia rho c_j IV
    (kg m^2) are independent of U. The mean loads are not part of the coupling; see
    :func:`mean_loads`.
    """
    if level not in LEVELS:
        raise ValueError(f"level must be one of {LEVELS}, got {level!r}")
    if not (U > 0 and rho > 0):
        raise ValueError(f"U and rho must be > 0, got U={U}, rho={rho}")
    zero = np.zeros((2, 2))
    if level == "A":
        return CouplingMatrices(zero, zero.copy(), zero.copy())
    m = model.with_body(L=L, A=A, V=V, IV=IV)
    P = m.params
    G0, G1, G2 = m.coefficients()
    qA, _ = load_scales(U, rho, P.A, P.L)
    d_out = np.diag([1.0, P.L])  # [dCZ, dCMY] -> [F (N), M (N m)] per q A
    d_in = np.diag([1.0 / P.L, 1.0])  # [z, theta] -> [z/L, theta]
    tau = P.L / U

    def phys(G: np.ndarray, scale: float) -> np.ndarray:
        return -qA * scale * (d_out @ G @ d_in)

    K = phys(G0, 1.0)
    C = phys(G1, tau) if level in ("C", "D") else zero
    M = phys(G2, tau**2) if level == "D" else zero
    # + 0.0 turns the -0.0 of negated zero entries into 0.0 (cosmetic, for printing)
    return CouplingMatrices(mass=M + 0.0, damping=C + 0.0, stiffness=K + 0.0)


def mean_loads(params: TransientAeroParams, U: float, rho: float) -> tuple[float, float]:
    """Mean aero inputs of the half-car: F_z = q A CZbar (N, up), M_y = q A L CMYbar (N m,
    nose up), q = rho U^2 / 2."""
    qA, qAL = load_scales(U, rho, params.A, params.L)
    return qA * params.CZ_mean, qAL * params.CMY_mean
