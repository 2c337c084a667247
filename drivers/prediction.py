"""Prediction models for the MPC driver: the plant's lateral part, discretised and condensed.

The model is derived from the plant, never re-derived: :func:`lateral_model` takes the
Jacobians of ``aerohandling.vehicle.plant.derivatives`` (``aerohandling.vehicle.linearize``) at an
operating point and keeps the lateral states (the ride states 12-19 are decoupled in the linear
model; in a linearisation of the nonlinear plant they are frozen at the operating point)::

    lateral state (index in the plant state): vy (0), r (1), phi (2), p (3), y (4), psi (5),
    alpha_f (6), alpha_r (7), theta_sw (8), theta_p (10), omega_p (11)
    [+ omega_sw, the applied steering-wheel rate, when a neuromuscular lag is modelled]

In angle mode the steering-wheel rate omega_sw (plant state 9) is the input u. The known
inputs w = [F_y (N), M_z (N m), kappa (1/m)] enter through E; what the operating point leaves
over (non-equilibrium point, frozen roll moment, lift, road) is the affine term c::

    x' = A x + B u + E w + c,        outputs o = C x + D u + F w + c_o  (plant OUTPUTS order)

With a first-order neuromuscular lag T the model input becomes the commanded rate and the
applied rate is a state: omega_sw' = (u - omega_sw) / T.

:class:`DiscreteModel` is the exact zero-order-hold discretisation
(:func:`aerohandling.vehicle.linear.zoh`, inputs held over the step); :class:`Condensed`
eliminates the states over a horizon, X = Px x0 + Pu U + Pw W + pc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.linear import zoh
from aerohandling.vehicle.params import VehicleParams

LATERAL_INDEX = (pl.VY, pl.R, pl.PHI, pl.P, pl.Y, pl.PSI, pl.AF, pl.AR, pl.TSW, pl.TP, pl.WP)
LATERAL_STATES = tuple(pl.STATES[i] for i in LATERAL_INDEX)
KNOWN_INPUTS = ("F_y", "M_z", "kappa")
_W_INDEX = (pl.U_FY, pl.U_MZ, pl.U_KAPPA)
# position of some states in the lateral vector
LY, LPSI, LR, LTSW = (LATERAL_STATES.index(n) for n in ("y", "psi", "r", "theta_sw"))


def lateral_state(state: np.ndarray) -> np.ndarray:
    """The lateral part (11,) of a full plant state (20,); a lateral state passes through."""
    s = np.asarray(state, dtype=float).reshape(-1)
    if s.shape[0] == pl.N_X:
        return s[list(LATERAL_INDEX)].copy()
    if s.shape[0] == len(LATERAL_INDEX):
        return s.copy()
    raise ValueError(
        f"state must have {pl.N_X} (plant state) or {len(LATERAL_INDEX)} (lateral) entries, "
        f"got {s.shape[0]}"
    )


@dataclass(frozen=True)
class LateralModel:
    """Continuous-time lateral model x' = A x + B u + E w + c, o = C x + D u + F w + co."""

    A: np.ndarray
    B: np.ndarray  # (n, 1)
    E: np.ndarray  # (n, 3): F_y, M_z, kappa
    c: np.ndarray  # (n,)
    C: np.ndarray  # (N_Y, n) plant outputs
    D: np.ndarray  # (N_Y, 1)
    F: np.ndarray  # (N_Y, 3)
    co: np.ndarray  # (N_Y,)
    states: tuple[str, ...]
    speed: float
    lag: float = 0.0  # neuromuscular time constant, s (0: no lag state)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def output_row(self, name: str) -> tuple[np.ndarray, float, np.ndarray, float]:
        """(C row, D, F row, offset) of one plant output, e.g. 'steering_torque'."""
        i = pl.OUTPUTS.index(name)
        return self.C[i], float(self.D[i, 0]), self.F[i], float(self.co[i])

    def discretize(self, dt: float) -> DiscreteModel:
        """Exact ZOH discretisation (u, w and the affine term held over ``dt``)."""
        ad, gd = zoh(self.A, np.hstack([self.B, self.E, self.c[:, None]]), dt)
        return DiscreteModel(
            ad, gd[:, :1].copy(), gd[:, 1:4].copy(), gd[:, 4].copy(), self, float(dt)
        )


@dataclass(frozen=True)
class DiscreteModel:
    """x+ = Ad x + Bd u + Ed w + cd (exact ZOH of a :class:`LateralModel`)."""

    Ad: np.ndarray
    Bd: np.ndarray
    Ed: np.ndarray
    cd: np.ndarray
    model: LateralModel
    dt: float

    def step(self, x: np.ndarray, u: float, w: np.ndarray) -> np.ndarray:
        return self.Ad @ x + self.Bd[:, 0] * u + self.Ed @ w + self.cd


def lateral_model(
    params: VehicleParams | None = None,
    speed: float | None = None,
    lag: float = 0.0,
    row: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    u0: np.ndarray | None = None,
) -> LateralModel:
    """The plant's lateral model, angle mode, linearised at (x0, u0) (default: straight run).

    ``row`` is a packed parameter row (``pack_parameters``); by default the linear
    configuration ``pack_parameters(params, speed, 'angle', 'linear', linear=True)``. Give a
    nonlinear row (Magic Formula tyres, friction, deadband) with a state x0 (20,) and input
    u0 (9,) for a successive linearisation of the nonlinear plant.
    """
    if row is None:
        if params is None:
            raise ValueError("lateral_model needs params or a packed parameter row")
        row = pl.pack_parameters(params, speed, "angle", "linear", linear=True)
    if row[pl.P_TORQUE] > 0.5:
        raise ValueError("the MPC prediction model needs the angle steering mode")
    if lag < 0:
        raise ValueError(f"lag must be >= 0 s, got {lag}")
    x0 = np.zeros(pl.N_X) if x0 is None else np.array(x0, dtype=float)
    u0 = np.zeros(pl.N_U) if u0 is None else np.array(u0, dtype=float)
    x0[pl.WSW] = u0[pl.U_STEER]  # angle mode: the wheel turns at the commanded rate
    ss = pl.linearize(row, x0, u0)
    f0, o0 = pl.evaluate(x0[None], u0[None], row)
    li = list(LATERAL_INDEX)
    wi = list(_W_INDEX)
    A = ss.A[np.ix_(li, li)]
    A[np.abs(A) < 1e-12] = 0.0  # central-difference round-off on structural zeros
    B = ss.B[li][:, [pl.U_STEER]]
    E = ss.B[li][:, wi]
    xr, ur, wr = x0[li], u0[pl.U_STEER], u0[wi]
    # affine remainder: what the frozen states/inputs and a non-equilibrium point leave over
    c = f0[0][li] - A @ xr - B[:, 0] * ur - E @ wr
    C = ss.C[:, li]
    D = ss.D[:, [pl.U_STEER]]
    F = ss.D[:, wi]
    co = o0[0] - C @ xr - D[:, 0] * ur - F @ wr
    model = LateralModel(A, B, E, c, C, D, F, co, LATERAL_STATES, float(row[pl.P_SPEED]))
    return with_lag(model, lag) if lag > 0 else model


def with_lag(model: LateralModel, lag: float) -> LateralModel:
    """The model with a first-order lag T on its input: omega_sw' = (u - omega_sw) / T, the
    applied rate omega_sw a new (last) state, the commanded rate u the new input."""
    if not lag > 0:
        raise ValueError(f"lag must be > 0 s, got {lag}")
    if model.lag > 0:
        raise ValueError("the model already has a lag state")
    A, B, n = model.A, model.B, model.n
    A2 = np.block([[A, B], [np.zeros((1, n)), np.array([[-1.0 / lag]])]])
    B2 = np.vstack([np.zeros((n, 1)), [[1.0 / lag]]])
    return LateralModel(
        A2, B2, np.vstack([model.E, np.zeros((1, 3))]), np.append(model.c, 0.0),
        np.hstack([model.C, model.D]), np.zeros_like(model.D), model.F, model.co,
        model.states + ("omega_sw",), model.speed, float(lag),
    )  # fmt: skip


@dataclass(frozen=True)
class Condensed:
    """States eliminated over a horizon of N steps.

    X = [x_1 .. x_N] (N n,) = Px x0 + Pu U + Pw W + pc with U = [u_0 .. u_{N-1}] and
    W = [w_0 .. w_{N-1}] (N 3,), w_k = [F_y, M_z, kappa] held over step k. The start-of-step
    states [x_0 .. x_{N-1}] are S0 = Qx x0 + Qu U + Qw W + qc (the same blocks shifted).
    """

    Px: np.ndarray
    Pu: np.ndarray
    Pw: np.ndarray
    pc: np.ndarray
    N: int
    n: int

    def stage(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows of x_k (k = 0..N) as maps of (x0, U, W) plus offset."""
        n, N = self.n, self.N
        if k == 0:
            return np.eye(n), np.zeros((n, N)), np.zeros((n, 3 * N)), np.zeros(n)
        s = slice((k - 1) * n, k * n)
        return self.Px[s], self.Pu[s], self.Pw[s], self.pc[s]


def condense(dm: DiscreteModel, N: int) -> Condensed:
    """Stack the predictions of ``dm`` over ``N`` steps (dense block lower triangular)."""
    n = dm.Ad.shape[0]
    G = np.column_stack([dm.Bd, dm.Ed, dm.cd])  # (n, 5): u, F_y, M_z, kappa, affine
    AG = np.zeros((N + 1, n, 5))  # Ad^j G; entry N stays zero (the upper triangle)
    powers = np.empty((N, n, n))  # Ad^(j+1)
    AG[0] = G
    powers[0] = dm.Ad
    for j in range(1, N):
        AG[j] = dm.Ad @ AG[j - 1]
        powers[j] = dm.Ad @ powers[j - 1]
    pc = np.cumsum(AG[:N, :, 4], axis=0)  # sum_{i<=j} Ad^i cd
    k = np.arange(N)
    lag = k[:, None] - k[None, :]
    lag[lag < 0] = N  # x_{k+1} gets Ad^(k-j) (B u_j + E w_j) for j <= k
    blocks = AG[lag]  # (N, N, n, 5)
    Pu = blocks[..., 0].transpose(0, 2, 1).reshape(N * n, N)
    Pw = blocks[..., 1:4].transpose(0, 2, 1, 3).reshape(N * n, 3 * N)
    return Condensed(powers.reshape(N * n, n), Pu, Pw, pc.reshape(N * n), N, n)
