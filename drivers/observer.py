"""Disturbance observer: a Kalman filter for slowly varying aero side force and yaw moment.

The plant's lateral model (:mod:`aerohandling.drivers.prediction`) is augmented with two
random-walk states, the aero side force F_y (N) and yaw moment M_z (N m) at the CG::

    x_{k+1} = Ad x_k + Bd u_k + Ed_d d_k + Ed_kappa kappa_k + cd,      d_{k+1} = d_k + v_k
    z_k     = Cm x_k + Dm u_{k-1} + Fm_d d_k + Fm_kappa kappa_{k-1} + cm + n_k

with u the applied steering-wheel rate. The measurements z are what an onboard sensor set
gives: yaw rate, lateral acceleration, lateral offset and heading (camera), steering-wheel
angle and torque. The outputs (a_y, torque) are those of the plant after a step, i.e. with the
input held during that step. The gain is the steady-state Kalman gain of the discrete algebraic
Riccati equation (``gain='steady'``, the default: one DARE per model, then a single affine
update per step, x+ = F x + G [u, kappa, 1] + K z), or a standard time-varying Kalman filter
(``gain='time_varying'``) that starts from the steady-state covariance: with a fixed model the
two agree to rounding (the recursion stays at its fixed point); with a successively
re-linearised model the time-varying filter follows the changing matrices, and the steady
one re-solves the DARE whenever :meth:`DisturbanceObserver.set_model` changes them. Anything
the linear model misses (tyre nonlinearity, the EPS deadband, friction) is lumped into the
disturbance estimate, which is what an offset-free MPC wants.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import solve_discrete_are

from aerohandling.vehicle import plant as pl

from .prediction import LATERAL_STATES, DiscreteModel, lateral_state

STATE_SENSORS = ("vy", "r", "y", "psi", "theta_sw")
OUTPUT_SENSORS = ("a_y", "steering_torque")
SENSORS = STATE_SENSORS + OUTPUT_SENSORS
DEFAULT_SENSORS = ("r", "a_y", "y", "psi", "theta_sw", "steering_torque")
# standard deviations of the measurement noise (SI): the filter's R, also its tuning
DEFAULT_NOISE = {
    "vy": 0.02,  # m/s
    "r": 0.002,  # rad/s
    "y": 0.02,  # m
    "psi": 0.002,  # rad
    "theta_sw": 0.002,  # rad
    "a_y": 0.05,  # m/s^2
    "steering_torque": 1.0,  # N m: the linear model misses friction and the EPS deadband
}


def sensor_measurements(
    state: np.ndarray, outputs: np.ndarray | None, names: Sequence[str] = DEFAULT_SENSORS
) -> dict[str, float]:
    """The sensor set ``names`` read from a plant state (20,) and plant outputs (11,)."""
    s = np.asarray(state, dtype=float).reshape(-1)
    out: dict[str, float] = {}
    for n in names:
        if n in STATE_SENSORS:
            out[n] = float(s[pl.STATES.index(n)])
        elif n in OUTPUT_SENSORS:
            if outputs is None:
                raise ValueError(f"sensor '{n}' needs the plant outputs")
            out[n] = float(np.asarray(outputs, dtype=float).reshape(-1)[pl.OUTPUTS.index(n)])
        else:
            raise ValueError(f"unknown sensor '{n}': allowed {list(SENSORS)}")
    return out


class DisturbanceObserver:
    """Kalman filter on the lateral model augmented with [F_y, M_z] (random walks).

    ``dm`` is the lateral model discretised at the control step (no lag state: the input is
    the applied steering-wheel rate). ``force_rate`` (N/sqrt(s)) and ``moment_rate``
    (N m/sqrt(s)) are the random-walk intensities of the disturbance states: larger values
    track faster and filter less. ``state_noise`` (SI/sqrt(s)) covers model error on the
    vehicle states.
    """

    def __init__(
        self,
        dm: DiscreteModel,
        sensors: Sequence[str] = DEFAULT_SENSORS,
        force_rate: float = 400.0,
        moment_rate: float = 400.0,
        noise: Mapping[str, float] | None = None,
        state_noise: float = 1e-3,
        gain: str = "steady",
    ) -> None:
        if gain not in ("steady", "time_varying"):
            raise ValueError(f"observer gain must be 'steady' or 'time_varying', got {gain!r}")
        self.gain = gain
        model = dm.model
        if model.lag > 0:
            raise ValueError("the observer model takes the applied rate: build it without lag")
        if not sensors:
            raise ValueError("the observer needs at least one sensor")
        for s in sensors:
            if s not in SENSORS:
                raise ValueError(f"unknown sensor '{s}': allowed {list(SENSORS)}")
        noise = {**DEFAULT_NOISE, **(noise or {})}
        for k, v in noise.items():
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"sensor noise '{k}' must be a positive std, got {v}")
        self.sensors = tuple(sensors)
        self.dt = dm.dt
        self._matrices(dm)
        n = model.n
        q = np.concatenate([np.full(n, state_noise), [force_rate, moment_rate]]) ** 2 * self.dt
        self._Q = np.diag(q)
        self._R = np.diag([noise[s] ** 2 for s in self.sensors])
        self._steady()
        self.covariance = self._P0.copy()
        self.x = np.zeros(n + 2)

    def _steady(self) -> None:
        """Steady-state gain and covariance of the current matrices, and the one-step affine
        update of the steady filter."""
        A, C = self._A, self._C
        try:
            P = solve_discrete_are(A.T, C.T, self._Q, self._R)  # a priori, steady state
        except (np.linalg.LinAlgError, ValueError) as e:
            raise ValueError(
                f"disturbance observer: sensors {list(self.sensors)} do not make the side "
                f"force and yaw moment observable ({e})"
            ) from None
        K = P @ C.T @ np.linalg.inv(C @ P @ C.T + self._R)
        self.steady_gain = K
        self._P0 = P - K @ C @ P  # a posteriori, steady state
        self._gain_for = (A.copy(), C.copy())
        self._affine()

    def _affine(self) -> None:
        """The steady filter as one affine step: x+ = F x + G [u, kappa, 1] + K z."""
        K = self.steady_gain
        IKC = np.eye(self._A.shape[0]) - K @ self._C
        G = [IKC @ self._Bu - K @ self._Du, IKC @ self._Bk - K @ self._Dk,
             IKC @ self._c - K @ self._c0]  # fmt: skip
        self._FGK = np.column_stack([IKC @ self._A, *G, K])  # acts on [x; u; kappa; 1; z]

    def _matrices(self, dm: DiscreteModel) -> None:
        model = dm.model
        n = model.n
        na = n + 2
        A = np.zeros((na, na))
        A[:n, :n] = dm.Ad
        A[:n, n:] = dm.Ed[:, :2]
        A[n:, n:] = np.eye(2)
        self._A = A
        self._Bu = np.concatenate([dm.Bd[:, 0], [0.0, 0.0]])
        self._Bk = np.concatenate([dm.Ed[:, 2], [0.0, 0.0]])
        self._c = np.concatenate([dm.cd, [0.0, 0.0]])
        m = len(self.sensors)
        C = np.zeros((m, na))
        Du, Dk, c0 = np.zeros(m), np.zeros(m), np.zeros(m)
        for i, s in enumerate(self.sensors):
            if s in STATE_SENSORS:
                C[i, LATERAL_STATES.index(s)] = 1.0
            else:
                cr, d, f, co = model.output_row(s)
                C[i, :n] = cr
                C[i, n:] = f[:2]
                Du[i], Dk[i], c0[i] = d, f[2], co
        self._C, self._Du, self._Dk, self._c0 = C, Du, Dk, c0

    def reset(self, state: np.ndarray | None = None, disturbance=(0.0, 0.0)) -> None:
        """Start from a (lateral or full plant) state and a disturbance guess [F_y, M_z]."""
        self.x[:] = 0.0
        if state is not None:
            self.x[:-2] = lateral_state(state)
        self.x[-2:] = disturbance
        self.covariance = self._P0.copy()

    def set_model(self, dm: DiscreteModel) -> None:
        """Swap the model (successive linearisation at the control step); the time-varying
        filter's covariance recursion carries on with the new matrices, the steady filter
        re-solves its DARE if the dynamics (A, C) changed."""
        if dm.model.lag > 0 or abs(dm.dt - self.dt) > 1e-12:
            raise ValueError("the observer model must be lag-free and at the observer's dt")
        self._matrices(dm)
        if self.gain == "steady":
            A0, C0 = self._gain_for
            if not (np.array_equal(A0, self._A) and np.array_equal(C0, self._C)):
                self._steady()  # only when the matrices changed: a DARE per model
            else:  # the same dynamics: the offsets may still differ
                self._affine()

    def update(
        self, measurement: Mapping[str, float] | np.ndarray, u: float, kappa: float = 0.0
    ) -> np.ndarray:
        """One filter step: predict with the rate ``u`` and curvature ``kappa`` applied over
        the last control step, correct with ``measurement`` (a mapping by sensor name or an
        array in ``sensors`` order). Returns the estimate [F_y, M_z]."""
        if isinstance(measurement, Mapping):
            try:
                z = np.array([measurement[s] for s in self.sensors], dtype=float)
            except KeyError as e:
                raise ValueError(
                    f"measurement lacks sensor {e}: needs {list(self.sensors)}"
                ) from None
        else:
            z = np.asarray(measurement, dtype=float).reshape(-1)
            if z.shape[0] != len(self.sensors):
                raise ValueError(f"measurement must have {len(self.sensors)} entries, got {z}")
        A, C = self._A, self._C
        if self.gain == "steady":
            if math.isfinite(z.sum()):  # (a NaN or inf anywhere makes the sum non-finite)
                self.x = self._FGK @ np.concatenate([self.x, (u, kappa, 1.0), z])
            else:  # a lost measurement: prediction only
                self.x = A @ self.x + self._Bu * u + self._Bk * kappa + self._c
            return self.x[-2:].copy()
        xp = A @ self.x + self._Bu * u + self._Bk * kappa + self._c
        Pp = A @ self.covariance @ A.T + self._Q
        innov = z - (C @ xp + self._Du * u + self._Dk * kappa + self._c0)
        if np.isfinite(innov).all():
            PCt = Pp @ C.T
            K = np.linalg.solve(C @ PCt + self._R, PCt.T).T
            self.x = xp + K @ innov
            P = Pp - K @ PCt.T
            self.covariance = 0.5 * (P + P.T)
        else:  # a lost measurement: prediction only
            self.x = xp
            self.covariance = Pp
        return self.estimate

    @property
    def estimate(self) -> np.ndarray:
        """[F_y (N), M_z (N m)]."""
        return self.x[-2:].copy()
