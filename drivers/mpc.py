"""Lane-keeping model predictive control driver (steering-wheel rate, angle interface).

Formulation (details, weights and figures in ``docs/mpc.md``):

- prediction model: the plant's lateral part (``aerohandling.drivers.prediction``), exact ZOH at
the MPC
  step; ``model='linear'`` linearises the linear configuration once (LTI, the QP matrices are
  built once), ``model='successive'`` re-linearises the nonlinear plant (Magic Formula tyres,
  friction, EPS deadband) at the current state and input every ``relinearize_every`` solves;
- decision variables: the steering-wheel rates u_0..u_{N-1} (rad/s) of the N MPC steps, plus
  two slack variables of the soft torque constraint; the states are eliminated (condensed,
  dense QP), solved by a CasADi conic solver (qpOASES by default), warm-started;
- cost: sum_k dt [q_y y^2 + q_psi (psi - psi_ss)^2 + q_r (r - r_ss)^2 + q_T (T - T_ss)^2
  + q_u u^2] + terminal (x_N - x_ss)' P (x_N - x_ss), where x_ss(kappa_k, F_y, M_z) is the
  steady state that holds the lane centre for stage k (r_ss = U kappa, psi_ss the crab angle,
  T_ss the torque needed), T the felt steering torque and P the discrete Riccati solution of
  the same stage cost;
- constraints: |u| <= rate limit (hard), |theta_sw| <= angle limit (hard; relaxed only to
  what is reachable), |T| <= torque limit - margin at every MPC step and one control step
  ahead (soft: exact L1 penalty);
- known inputs over the horizon: the lane curvature preview and the disturbance (F_y, M_z:
  given, from the Kalman observer, or zero);
- human options: processing delay (the state is predicted over the delay with the commands
  already committed; the command computed now is applied exactly ``delay`` later),
  neuromuscular first-order lag on the command (modelled as a state), limited preview
  distance, perception dead zones on the lateral error and heading, and a remnant
  (first-order filtered noise on the steering-wheel angle, seeded per episode); the named
  profile ``human_like`` (``configs/drivers/mpc/human_like.yaml``) sets them, calibrated to
  published highway SDLP and reversal rates (:meth:`MPCDriver.from_profile`).

A solver failure (exception, non-success status, non-finite result) never stops a run: the
previous plan, shifted by the time elapsed since it was computed, is applied instead, and
``stats`` counts it.

Per control step the QP is often unconstrained at its optimum (a straight, small errors): the
unconstrained minimiser U = Kx x0 + Kw W + k0 (precomputed from a Cholesky factorisation of
the Hessian, slacks at 0) is tried first and used when it satisfies every constraint, which
makes it the QP's unique optimum (``qp_shortcut``; ``stats['shortcuts']`` counts them); the
solver runs otherwise, as before. The delay prediction is one precomputed affine map, the
preview is sampled with precomputed interpolation indices, and the observer runs at its
steady-state gain (``observer_gain``).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict
from scipy.linalg import cho_factor, cho_solve, solve_discrete_are

from aerohandling.core.config import (
    ConfigError,
    Quantity,
    Section,
    build_from_sections,
    config_path,
    load_config,
)
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.params import VehicleParams

from .observer import (
    DEFAULT_NOISE,
    DEFAULT_SENSORS,
    SENSORS,
    STATE_SENSORS,
    DisturbanceObserver,
)
from .prediction import (
    LATERAL_INDEX,
    LPSI,
    LR,
    LTSW,
    LY,
    DiscreteModel,
    LateralModel,
    condense,
    lateral_model,
    lateral_state,
    with_lag,
)

_LATERAL = np.array(LATERAL_INDEX)
_ONE = np.ones(1)
SOLVERS = ("qpoases", "daqp", "osqp", "proxqp", "qrqp", "highs")
_SOLVER_DEFAULTS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none", "sparse": False, "hessian_type": "posdef"},
    "daqp": {},
    "osqp": {
        "osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "polish": True},
        "warm_start_primal": True,
    },
    "proxqp": {"proxqp": {"eps_abs": 1e-7}},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "highs": {"highs": {"output_flag": False}},
}
Preview = float | tuple[np.ndarray, np.ndarray] | Callable[[np.ndarray], np.ndarray]
REMNANT_SPAWN_KEY = 0x6D7063  # "mpc": the remnant stream, apart from the env's seed children
PROFILE_DIR = ("drivers", "mpc")  # configs/drivers/mpc/<name>.yaml


def _check(name: str, value: float, lo: float, hi: float, lo_open=False, hi_open=False):
    """Raise ValueError naming ``name`` and the allowed range unless lo <= value <= hi."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = isinstance(value, int | float | np.number) and not isinstance(value, bool)
    ok = ok and math.isfinite(v) and (v > lo if lo_open else v >= lo)
    ok = ok and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must be a number within {lb}{lo:g}, {hi:g}{rb}, got {value!r}")


@dataclass(frozen=True)
class MPCOptions:
    """Options of :class:`LaneKeepingMPC`. SI units, rad. Validated on construction.

    Weights are per second of horizon (the stage cost is integrated with the MPC step), so
    they do not change with ``dt_mpc``; their units make each term dimensionless.
    """

    # cost weights
    weight_lateral: float = 40.0  # 1/(m^2 s), lateral offset from the lane centre
    weight_heading: float = 2000.0  # 1/(rad^2 s), heading error against the lane
    weight_yaw_rate: float = 200.0  # s/rad^2, yaw-rate error against the lane's
    weight_rate: float = 2.0  # s/rad^2, steering-wheel rate (effort)
    weight_torque: float = 0.5  # 1/(N^2 m^2 s), felt steering torque (effort)
    terminal_cost: Literal["riccati", "none"] = "riccati"
    # limits (None: the parameter file's steering section)
    max_rate: float | None = None  # rad/s
    max_angle: float | None = None  # rad
    max_torque: float | None = None  # N m
    torque_margin: float | None = None  # N m kept from the limit; None: column friction
    slack_weight: float = 1e3  # cost per N m of torque-limit violation (exact penalty)
    # human-like behaviour
    delay: float = 0.0  # processing delay, s (a multiple of the control step)
    lag: float = 0.0  # neuromuscular first-order time constant, s (0: none)
    preview_distance: float | None = None  # m of lane preview (None: the whole horizon)
    threshold_lateral: float = 0.0  # m, dead zone on the perceived lateral offset
    threshold_heading: float = 0.0  # rad, dead zone on the perceived heading
    remnant_rms: float = 0.0  # rad, stationary RMS of the steering-wheel angle remnant
    remnant_time_constant: float = 0.5  # s, its first-order filter
    # disturbance: 'observer' (Kalman filter), 'privileged' (the true loads, driver only)
    # or 'none'; an explicit disturbance given to solve() always wins
    disturbance: Literal["observer", "privileged", "none"] = "observer"
    observer_sensors: tuple[str, ...] = DEFAULT_SENSORS
    observer_force_rate: float = 400.0  # N/sqrt(s), random walk of the side force
    observer_moment_rate: float = 400.0  # N m/sqrt(s), random walk of the yaw moment
    observer_noise: dict[str, float] = field(default_factory=dict)  # sensor std, SI
    # prediction model and solver
    # observer gain: 'steady' (the DARE's, one per model), 'time_varying' (the covariance
    # recursion) or 'auto' (steady with the fixed linear model, time-varying with 'successive')
    observer_gain: Literal["auto", "steady", "time_varying"] = "auto"
    model: Literal["linear", "successive"] = "linear"
    relinearize_every: int = 1  # solves between re-linearisations ('successive')
    solver: str = "qpoases"
    solver_options: dict[str, Any] = field(default_factory=dict)
    qp_shortcut: bool = True  # the unconstrained minimiser where it is feasible (no solver)

    def __post_init__(self) -> None:
        for name in (
            "weight_lateral", "weight_heading", "weight_yaw_rate", "weight_torque",
        ):  # fmt: skip
            _check(name, getattr(self, name), 0.0, 1e9)
        _check("weight_rate", self.weight_rate, 0.0, 1e9, lo_open=True)
        if self.terminal_cost not in ("riccati", "none"):
            raise ValueError(
                f"terminal_cost must be 'riccati' or 'none', got {self.terminal_cost!r}"
            )
        for name, hi in (("max_rate", 100.0), ("max_angle", 20.0), ("max_torque", 200.0)):
            v = getattr(self, name)
            if v is not None:
                _check(name, v, 0.0, hi, lo_open=True)
        if self.torque_margin is not None:
            _check("torque_margin", self.torque_margin, 0.0, 10.0)
        _check("slack_weight", self.slack_weight, 0.0, 1e9, lo_open=True)
        _check("delay", self.delay, 0.0, 1.0)
        _check("lag", self.lag, 0.0, 1.0)
        if self.preview_distance is not None:
            _check("preview_distance", self.preview_distance, 0.0, 1e4, lo_open=True)
        _check("threshold_lateral", self.threshold_lateral, 0.0, 1.0)
        _check("threshold_heading", self.threshold_heading, 0.0, 0.2)
        _check("remnant_rms", self.remnant_rms, 0.0, 0.5)
        _check("remnant_time_constant", self.remnant_time_constant, 0.0, 10.0, lo_open=True)
        if self.disturbance not in ("observer", "privileged", "none"):
            raise ValueError(
                f"disturbance must be 'observer', 'privileged' or 'none', got {self.disturbance!r}"
            )
        object.__setattr__(self, "observer_sensors", tuple(self.observer_sensors))
        if not self.observer_sensors:
            raise ValueError(f"observer_sensors must name at least one of {list(SENSORS)}")
        for s in self.observer_sensors:
            if s not in SENSORS:
                raise ValueError(f"observer_sensors: unknown sensor {s!r}, allowed {SENSORS}")
        _check("observer_force_rate", self.observer_force_rate, 0.0, 1e6, lo_open=True)
        _check("observer_moment_rate", self.observer_moment_rate, 0.0, 1e6, lo_open=True)
        for k, v in self.observer_noise.items():
            if k not in DEFAULT_NOISE:
                raise ValueError(f"observer_noise: unknown sensor {k!r}, allowed {SENSORS}")
            _check(f"observer_noise[{k!r}]", v, 0.0, 1e3, lo_open=True)
        if self.observer_gain not in ("auto", "steady", "time_varying"):
            raise ValueError(
                "observer_gain must be 'auto', 'steady' or 'time_varying', got "
                f"{self.observer_gain!r}"
            )
        if not isinstance(self.qp_shortcut, bool):
            raise ValueError(f"qp_shortcut must be true or false, got {self.qp_shortcut!r}")
        if self.model not in ("linear", "successive"):
            raise ValueError(f"model must be 'linear' or 'successive', got {self.model!r}")
        if not (isinstance(self.relinearize_every, int) and 1 <= self.relinearize_every):
            raise ValueError(
                f"relinearize_every must be an integer >= 1, got {self.relinearize_every!r}"
            )
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {list(SOLVERS)}, got {self.solver!r}")


@dataclass
class _QP:
    """Condensed QP in z = [U (N), s0, s1] as affine maps of (x0, W)."""

    H: np.ndarray
    Gx: np.ndarray
    Gw: np.ndarray
    g0: np.ndarray
    A: np.ndarray
    Ax: np.ndarray
    Aw: np.ndarray
    a0: np.ndarray
    lim: np.ndarray  # |row - offset| <= lim for the angle rows; torque rows one-sided
    n_angle: int
    reach: np.ndarray  # per constraint row: max |A_u U| over the rate box
    # maps of v = [x0, F_y, M_z, kappa_0 .. kappa_{N-1}] (the disturbance held over the
    # horizon): [constraint-row offsets; U_free; A_u U_free] = Ms v + ms, with U_free =
    # -H_uu^-1 g_u the minimiser with the slacks at 0; the linear term g = Mg v + g0
    Ms: np.ndarray | None = None
    ms: np.ndarray | None = None
    Mg: np.ndarray | None = None
    # row bounds lba = min(lo - offset, relax_lo), uba = max(hi - offset, relax_hi)
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    relax_lo: np.ndarray | None = None
    relax_hi: np.ndarray | None = None


@contextmanager
def _quiet_stdout():
    """Silence C-level stdout (qpOASES prints a licence banner per instance)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured or replaced stdout
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


class _Solver:
    """A CasADi conic solver on dense sparsities, called through a ``FunctionBuffer``.

    The QP data live in preallocated numpy arrays that CasADi reads in place (no conversion
    per call): write ``h`` and ``a`` (column-major) when the matrices change, the vectors
    every call, then :meth:`solve`. Matrices may change between calls (qpOASES hot-starts
    with the new matrices).
    """

    def __init__(self, name: str, nz: int, m: int, options: Mapping[str, Any]) -> None:
        self.name, self.nz, self.m = name, nz, m
        self._opts = {**_SOLVER_DEFAULTS.get(name, {}), **dict(options), "error_on_fail": False}
        self.h = np.zeros(nz * nz)
        self.a = np.zeros(m * nz)
        self.g, self.lbx, self.ubx, self.x0 = (np.zeros(nz) for _ in range(4))
        self.lba, self.uba = np.zeros(m), np.zeros(m)
        self._lam_x, self._lam_a = np.zeros(nz), np.zeros(m)
        self.x = np.zeros(nz)
        self._cost = np.zeros(1)
        self._out_lam_a, self._out_lam_x = np.zeros(m), np.zeros(nz)
        self.rebuild()

    def rebuild(self) -> None:
        """A fresh solver instance (forgets the active set of a failed hot start)."""
        sp = {"h": ca.Sparsity.dense(self.nz, self.nz), "a": ca.Sparsity.dense(self.m, self.nz)}
        with _quiet_stdout():
            self.fn = ca.conic("lane_mpc_qp", self.name, sp, self._opts)
            self._buf, self._eval = self.fn.buffer()
        args = {
            "h": self.h, "g": self.g, "a": self.a, "lba": self.lba, "uba": self.uba,
            "lbx": self.lbx, "ubx": self.ubx, "x0": self.x0, "lam_x0": self._lam_x,
            "lam_a0": self._lam_a,
        }  # fmt: skip
        for i, n in enumerate(self.fn.name_in()):
            if n in args:
                self._buf.set_arg(i, memoryview(args[n]))
        res = {"x": self.x, "cost": self._cost, "lam_a": self._out_lam_a, "lam_x": self._out_lam_x}
        for i, n in enumerate(self.fn.name_out()):
            self._buf.set_res(i, memoryview(res[n]))

    def set_matrices(self, H: np.ndarray, A: np.ndarray) -> None:
        self.h[:] = H.ravel(order="F")
        self.a[:] = A.ravel(order="F")

    def solve(self) -> tuple[bool, str]:
        """Solve with the current data; the solution is in ``x``. Returns (success, status)."""
        self._eval()
        st = self._buf.stats()
        return bool(st.get("success", False)), str(st.get("return_status", ""))


def _dead_zone(v: float, threshold: float) -> float:
    if threshold <= 0:
        return v
    return math.copysign(max(abs(v) - threshold, 0.0), v)


class LaneKeepingMPC:
    """Lane-keeping MPC on the steering-wheel rate.

    ``params`` the vehicle, ``speed`` (m/s; None: the parameter file's), ``dt_control`` the
    period at which :meth:`solve` is called and its result held (s), ``horizon`` the number
    of MPC steps of ``dt_mpc`` (s) each. The preview covers delay + horizon * dt_mpc.
    """

    def __init__(
        self,
        params: VehicleParams,
        speed: float | None = None,
        dt_control: float = 0.01,
        horizon: int = 40,
        dt_mpc: float = 0.05,
        options: MPCOptions | None = None,
    ) -> None:
        o = options or MPCOptions()
        if not isinstance(o, MPCOptions):
            raise ValueError(f"options must be an MPCOptions, got {type(o).__name__}")
        _check("dt_control", dt_control, 0.0, 1.0, lo_open=True)
        if not (isinstance(horizon, int | np.integer) and 1 <= horizon <= 500):
            raise ValueError(f"horizon must be an integer within [1, 500] steps, got {horizon!r}")
        _check("dt_mpc", dt_mpc, 0.0, 1.0, lo_open=True)
        n_delay = o.delay / dt_control
        if abs(n_delay - round(n_delay)) > 1e-6:
            raise ValueError(
                f"delay must be a multiple of dt_control = {dt_control:g} s within [0, 1] s, "
                f"got {o.delay:g} s"
            )
        self.params, self.options = params, o
        self.dt, self.horizon, self.dt_mpc = float(dt_control), int(horizon), float(dt_mpc)
        self.n_delay = int(round(n_delay))
        self._linear_row = pl.pack_parameters(params, speed, "angle", "linear", linear=True)
        self.speed = float(self._linear_row[pl.P_SPEED])
        st = params.steering
        self.max_rate = o.max_rate if o.max_rate is not None else st.max_wheel_rate.value
        self.max_angle = o.max_angle if o.max_angle is not None else st.max_wheel_angle.value
        self.max_torque = o.max_torque if o.max_torque is not None else st.max_wheel_torque.value
        margin = o.torque_margin if o.torque_margin is not None else st.column_friction.value
        if margin >= self.max_torque:
            raise ValueError(
                f"torque_margin must be within [0, max_torque = {self.max_torque:g}) N m, "
                f"got {margin:g}"
            )
        self.torque_limit = self.max_torque - margin  # what the QP enforces
        self._nonlinear_row = (
            pl.pack_parameters(params, speed, "angle", "magic_formula")
            if o.model == "successive"
            else None
        )
        self._alpha = math.exp(-self.dt / o.lag) if o.lag > 0 else 0.0
        self.solver: _Solver | None = None
        self._terminal: np.ndarray | None = None
        self._build(lateral_model(row=self._linear_row, lag=o.lag))
        self.observer: DisturbanceObserver | None = None
        if o.disturbance == "observer":
            gain = o.observer_gain
            if gain == "auto":
                gain = "time_varying" if o.model == "successive" else "steady"
            self._observer_dm = lateral_model(row=self._linear_row).discretize(self.dt)
            self.observer = DisturbanceObserver(
                self._observer_dm,
                o.observer_sensors,
                o.observer_force_rate,
                o.observer_moment_rate,
                o.observer_noise,
                gain=gain,
            )
        self.solver = _Solver(o.solver, self.horizon + 2, self._qp.A.shape[0], o.solver_options)
        self.solver.set_matrices(self._qp.H, self._qp.A)
        self._times: list[float] = []
        self._stats = {
            "solves": 0, "shortcuts": 0, "failures": 0, "fallbacks": 0, "relinearizations": 0,
        }  # fmt: skip
        self._preview_key: bytes | None = None
        self._s_all: np.ndarray | None = None
        self.last_status = ""
        self.reset()

    # -- model and QP ------------------------------------------------------------------------
    def _build(self, model: LateralModel) -> None:
        self.model = model
        self._dm = model.discretize(self.dt_mpc)
        self._dmc = model.discretize(self.dt)
        self._qp = self._qp_matrices(self._dm, self._dmc)
        self._delay_map(self._dmc)
        if getattr(self, "solver", None) is not None:
            self.solver.set_matrices(self._qp.H, self._qp.A)

    def _steady_state(self, model: LateralModel) -> tuple[np.ndarray, np.ndarray]:
        """x_ss = M w + m: the equilibrium (zero rate) holding y = 0 for constant w."""
        n = model.n
        lhs = np.vstack([model.A, np.eye(n)[LY]])
        rhs = np.vstack([-np.column_stack([model.E, model.c]), np.zeros((1, 4))])
        sol = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        return sol[:, :3], sol[:, 3]

    def _qp_matrices(self, dm: DiscreteModel, dmc: DiscreteModel) -> _QP:
        o, N, model = self.options, self.horizon, dm.model
        n, dt = model.n, self.dt_mpc
        cd = condense(dm, N)
        # end-of-step states X_k (k = 1..N) as maps of (x0, U, W) + offset, shapes (N, n, .);
        # the start-of-step state of step k >= 1 is X_{k-1}, that of step 0 is x0
        Xx, Xu = cd.Px.reshape(N, n, n), cd.Pu.reshape(N, n, N)
        Xw, Xc = cd.Pw.reshape(N, n, 3 * N), cd.pc.reshape(N, n)
        Mss, mss = self._steady_state(model)
        rows = np.arange(N)
        wcols = 3 * rows[:, None] + np.arange(3)  # columns of w_k in W
        Ct, Dt, Ft, ct = model.output_row("steering_torque")
        eye = np.eye(N)
        # felt torque at the start of each step: T_k = Ct S_k + Dt u_k + Ft w_k + ct
        Tx = np.vstack([Ct, Xx[:-1].transpose(0, 2, 1) @ Ct])
        Tu = np.vstack([np.zeros(N), Xu[:-1].transpose(0, 2, 1) @ Ct]) + Dt * eye
        Tw = np.vstack([np.zeros(3 * N), Xw[:-1].transpose(0, 2, 1) @ Ct])
        Tw[rows[:, None], wcols] += Ft
        Tc = np.concatenate([[0.0], Xc[:-1] @ Ct]) + ct
        # residual r = Rx x0 + Ru U + Rw W + r0, cost r'r; tracking of steps k = 1..N-1
        # against the steady state of w_k
        Rx, Ru, Rw, r0 = [], [], [], []
        for idx, q in ((LY, o.weight_lateral), (LPSI, o.weight_heading), (LR, o.weight_yaw_rate)):
            if q > 0:
                s = math.sqrt(q * dt)
                Rx.append(s * Xx[:-1, idx])
                Ru.append(s * Xu[:-1, idx])
                rw = s * Xw[:-1, idx]
                rw[rows[:-1, None], wcols[1:]] -= s * Mss[idx]
                Rw.append(rw)
                r0.append(s * (Xc[:-1, idx] - mss[idx]))
        if o.weight_torque > 0:  # the torque beyond the steady-state torque of w_k
            s = math.sqrt(o.weight_torque * dt)
            Rx.append(s * Tx)
            Ru.append(s * Tu)
            tw = s * Tw
            tw[rows[:, None], wcols] -= s * (Ct @ Mss + Ft)
            Rw.append(tw)
            r0.append(s * (Tc - (Ct @ mss + ct)))
        s = math.sqrt(o.weight_rate * dt)
        Rx.append(np.zeros((N, n)))
        Ru.append(s * eye)
        Rw.append(np.zeros((N, 3 * N)))
        r0.append(np.zeros(N))
        if o.terminal_cost == "riccati":
            if self._terminal is None:  # from the first (nominal) model, then kept
                self._terminal = self._terminal_factor(dm, Ct, Dt)
            L = self._terminal
            Rx.append(L @ Xx[-1])
            Ru.append(L @ Xu[-1])
            tw = Xw[-1].copy()
            tw[:, wcols[-1]] -= Mss
            Rw.append(L @ tw)
            r0.append(L @ (Xc[-1] - mss))
        Rx, Ru, Rw, r0 = np.vstack(Rx), np.vstack(Ru), np.vstack(Rw), np.concatenate(r0)
        nz = N + 2
        H = np.zeros((nz, nz))
        H[:N, :N] = 2.0 * Ru.T @ Ru
        H[N, N] = H[N + 1, N + 1] = o.slack_weight  # quadratic part of the slack penalty
        H = 0.5 * (H + H.T)
        Gx = np.zeros((nz, n))
        Gw = np.zeros((nz, 3 * N))
        g0 = np.zeros(nz)
        Gx[:N], Gw[:N], g0[:N] = 2.0 * Ru.T @ Rx, 2.0 * Ru.T @ Rw, 2.0 * Ru.T @ r0
        g0[N:] = o.slack_weight  # linear (exact) part
        # constraints: angle rows (k = 1..N, hard); torque rows (soft, one-sided pairs
        # T - s <= lim and T + s >= -lim) at the start of each MPC step (k = 0..N-1) and one
        # control step ahead (what the plant meets before the next re-plan: the MPC step is
        # longer than the control step, and the ~11 Hz rack mode can overshoot in between);
        # slack s0 for the torque now and one control step ahead, s1 for k >= 1
        Tn_x = Ct @ dmc.Ad
        Tn_u = np.zeros(N)
        Tn_u[0] = Ct @ dmc.Bd[:, 0] + Dt
        Tn_w = np.zeros(3 * N)
        Tn_w[:3] = Ct @ dmc.Ed + Ft
        Tn_c = Ct @ dmc.cd + ct
        Tx, Tu = np.vstack([Tx, Tn_x]), np.vstack([Tu, Tn_u])
        Tw, Tc = np.vstack([Tw, Tn_w]), np.append(Tc, Tn_c)
        sl_col = np.zeros((N + 1, 2))
        sl_col[[0, N], 0] = 1.0
        sl_col[1:N, 1] = 1.0
        A = np.vstack(
            [
                np.hstack([Xu[:, LTSW], np.zeros((N, 2))]),
                np.hstack([Tu, -sl_col]),
                np.hstack([Tu, sl_col]),
            ]
        )
        Ax = np.vstack([Xx[:, LTSW], Tx, Tx])
        Aw = np.vstack([Xw[:, LTSW], Tw, Tw])
        a0 = np.concatenate([Xc[:, LTSW], Tc, Tc])
        lim = np.full(N, self.max_angle)
        reach = self.max_rate * np.abs(A[:, :N]).sum(axis=1)

        def reduced(Mx: np.ndarray, Mw: np.ndarray) -> np.ndarray:  # W -> [F_y, M_z, kappa_k]
            return np.hstack([Mx, Mw[:, 0::3].sum(axis=1, keepdims=True),
                              Mw[:, 1::3].sum(axis=1, keepdims=True), Mw[:, 2::3]])  # fmt: skip

        Mg = reduced(Gx, Gw)
        chol = cho_factor(H[:N, :N])
        K, k0 = -cho_solve(chol, Mg[:N]), -cho_solve(chol, g0[:N])
        Au = A[:, :N]
        Ms = np.vstack([reduced(Ax, Aw), K, Au @ K])
        ms = np.concatenate([a0, k0, Au @ k0])
        nt = N + 1
        inf = np.full(nt, np.inf)
        lo = np.concatenate([-lim, -inf, np.full(nt, -self.torque_limit)])
        hi = np.concatenate([lim, np.full(nt, self.torque_limit), inf])
        relax_lo = np.concatenate([reach[:N], inf, inf])
        relax_hi = np.concatenate([-reach[:N], -inf, -inf])
        return _QP(
            H, Gx, Gw, g0, A, Ax, Aw, a0, lim, N, reach, Ms, ms, Mg, lo, hi, relax_lo,
            relax_hi,
        )  # fmt: skip

    def _delay_map(self, dmc: DiscreteModel) -> None:
        """The state after the committed commands as one affine map: x_d = Phi x + Gu c +
        Gd d + Gk k_delay + gc (c: the delay buffer, d: [F_y, M_z], k_delay: curvature)."""
        nd, n = self.n_delay, dmc.Ad.shape[0]
        powers = [np.eye(n)]
        for _ in range(nd):
            powers.append(dmc.Ad @ powers[-1])
        # command i (0 = oldest) is followed by nd - 1 - i more steps
        self._dl_phi = powers[nd]
        self._dl_u, self._dl_k = np.zeros((n, nd)), np.zeros((n, nd))
        for i in range(nd):
            self._dl_u[:, i] = powers[nd - 1 - i] @ dmc.Bd[:, 0]
            self._dl_k[:, i] = powers[nd - 1 - i] @ dmc.Ed[:, 2]
        acc = sum((powers[i] for i in range(nd)), np.zeros((n, n)))
        # one product: x_d = [Phi Gu Gk Gd gc] [x; c; k_delay; d; 1]
        self._dl = np.hstack([self._dl_phi, self._dl_u, self._dl_k, acc @ dmc.Ed[:, :2],
                              (acc @ dmc.cd)[:, None]])  # fmt: skip

    def _terminal_factor(self, dm: DiscreteModel, Ct, Dt) -> np.ndarray:
        """L with L'L = P, the Riccati cost-to-go of the stage cost (per MPC step)."""
        o, dt, n = self.options, self.dt_mpc, dm.Ad.shape[0]
        Q = np.zeros((n, n))
        Q[LY, LY], Q[LPSI, LPSI], Q[LR, LR] = (
            o.weight_lateral * dt, o.weight_heading * dt, o.weight_yaw_rate * dt,
        )  # fmt: skip
        Q += o.weight_torque * dt * np.outer(Ct, Ct)
        S = (o.weight_torque * dt * Dt) * Ct[:, None]
        R = np.array([[o.weight_rate * dt + o.weight_torque * dt * Dt * Dt]])
        Q = Q + 1e-9 * np.eye(n)  # the integrator chain (theta_sw) needs no weight of its own
        try:
            P = solve_discrete_are(dm.Ad, dm.Bd, Q, R, s=S)
        except (np.linalg.LinAlgError, ValueError):
            P = Q  # the stage cost as a terminal cost
        w, V = np.linalg.eigh(0.5 * (P + P.T))
        return (V * np.sqrt(np.clip(w, 0.0, None))).T

    # -- episode state -------------------------------------------------------------------------
    def reset(self, state: np.ndarray | None = None, seed: int | None = None) -> None:
        """Start an episode: clear the delay buffer, lag, plan and observer (stats are kept);
        ``seed`` seeds the remnant (``SeedSequence(seed, spawn_key=(REMNANT_SPAWN_KEY,))``:
        the same seed gives the same remnant in every configuration; None: fresh entropy)."""
        self._buffer: deque[float] = deque([0.0] * self.n_delay)
        seq = np.random.SeedSequence(None if seed is None else int(seed),
                                     spawn_key=(REMNANT_SPAWN_KEY,))  # fmt: skip
        self._rng = np.random.default_rng(seq)
        a = math.exp(-self.dt / self.options.remnant_time_constant)
        self._a_rem, self._b_rem = a, self.options.remnant_rms * math.sqrt(1.0 - a * a)
        self._remnant = 0.0  # the wheel starts at rest; stationary after a few time constants
        self._lag_state = 0.0
        self._applied = 0.0  # rate applied over the last control step
        self._kappa_now = 0.0
        self._plan = np.zeros(self.horizon)
        self._plan_age = 0  # control steps since the plan was computed
        self._have_plan = False
        self._n_calls = 0
        if self.options.model == "successive":
            self._build(lateral_model(row=self._linear_row, lag=self.options.lag))
        if self.observer is not None:
            self.observer.set_model(self._observer_dm)
            self.observer.reset(state)
            self._observer_started = state is not None

    def reset_stats(self) -> None:
        self._times.clear()
        for k in self._stats:
            self._stats[k] = 0

    @property
    def stats(self) -> dict[str, float]:
        """solves (QPs answered), shortcuts (of them, by the unconstrained minimiser without
        the solver), failures, fallbacks, relinearizations and QP solve-time percentiles (ms,
        shortcut or solver)."""
        t = np.asarray(self._times) * 1e3
        out: dict[str, float] = dict(self._stats)
        for name, q in (("median", 50), ("p90", 90), ("p99", 99)):
            out[f"solve_time_{name}_ms"] = float(np.percentile(t, q)) if t.size else math.nan
        out["solve_time_max_ms"] = float(t.max()) if t.size else math.nan
        return out

    @property
    def plan(self) -> np.ndarray:
        """The last successful plan: steering-wheel rates (rad/s) of the N MPC steps, starting
        ``delay`` after the solve that computed it."""
        return self._plan.copy()

    # -- preview -----------------------------------------------------------------------------
    def preview_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Distances ahead (m) at which the curvature is sampled: over the delay (one per
        control step) and over the horizon (one per MPC step), at the interval midpoints."""
        U = self.speed
        s_delay = U * (np.arange(self.n_delay) + 0.5) * self.dt
        s_mpc = U * (self.n_delay * self.dt + (np.arange(self.horizon) + 0.5) * self.dt_mpc)
        return s_delay, s_mpc

    def _sample_preview(self, preview: Preview) -> tuple[np.ndarray, np.ndarray, float]:
        s_all = self._s_all
        if s_all is None:  # fixed by the speed and the steps: computed once
            s_delay, s_mpc = self.preview_points()
            s_all = np.concatenate([[0.0], s_delay, s_mpc])
            if self.options.preview_distance is not None:
                s_all = np.minimum(s_all, self.options.preview_distance)
            self._s_all = s_all
        if callable(preview):
            k = np.asarray(preview(s_all), dtype=float).reshape(-1)
        elif isinstance(preview, tuple):
            if len(preview) != 2:
                raise ValueError("preview must be (distances, curvature), a constant or a "
                                 f"callable; got a tuple of {len(preview)}")  # fmt: skip
            dist = np.asarray(preview[0], dtype=float).reshape(-1)
            curv = np.asarray(preview[1], dtype=float).reshape(-1)
            if dist.shape != curv.shape or dist.size == 0:
                raise ValueError("preview (distances, curvature) must be equal, non-empty arrays")
            key = dist.tobytes()
            if key != self._preview_key:
                self._interp_weights(dist, s_all)
                self._preview_key = key
            j0, j1, den, dx = self._interp
            k = (curv[j1] - curv[j0]) / den * dx + curv[j0]  # np.interp, held at the ends
        else:
            k = np.full(s_all.shape, float(preview))
        if k.shape != s_all.shape:
            raise ValueError(f"preview curvature must give {s_all.size} values, got {k.shape}")
        return k[1 : 1 + self.n_delay], k[1 + self.n_delay :], float(k[0])

    def _interp_weights(self, dist: np.ndarray, s: np.ndarray) -> None:
        """Indices and weights with which ``(c[j1] - c[j0]) / den * dx + c[j0]`` equals
        ``np.interp(s, dist, c)`` bit for bit (its formula; exact nodes and points beyond
        the ends take the node value) for any curvature c on these distances."""
        if np.any(np.diff(dist) <= 0):
            raise ValueError(f"preview distances must increase strictly, got {dist.tolist()}")
        j = np.clip(np.searchsorted(dist, s, side="right") - 1, 0, dist.size - 1)
        inner = (s > dist[0]) & (s < dist[-1]) & (dist[j] != s)
        j0 = np.where(s >= dist[-1], dist.size - 1, j)
        j1 = np.where(inner, np.minimum(j + 1, dist.size - 1), j0)
        den = np.where(inner, dist[j1] - dist[j0], 1.0)
        dx = np.where(inner, s - dist[j0], 0.0)
        self._interp = (j0, j1, den, dx)

    # -- the controller ------------------------------------------------------------------------
    def solve(
        self,
        state: np.ndarray,
        preview: Preview = 0.0,
        disturbance: Sequence[float] | None = None,
        measurement: Mapping[str, float] | np.ndarray | None = None,
    ) -> float:
        """Steering-wheel rate (rad/s) to apply over the next control step.

        ``state``: the plant state (20,) or its lateral part (11,). ``preview``: the lane
        curvature ahead (1/m), a constant, a pair (distances (m), curvature) or a callable
        of the distance ahead. ``disturbance``: known [F_y (N), M_z (N m)] over the horizon;
        None takes the observer's estimate (updated first with ``measurement``, the sensor
        values after the last step) or zero.
        """
        o = self.options
        s = np.asarray(state, dtype=float)
        x = s[_LATERAL] if s.shape == (pl.N_X,) else lateral_state(s)
        k_delay, k_mpc, k_now = self._sample_preview(preview)
        # disturbance
        if self.observer is not None:
            if not self._observer_started:
                self.observer.reset(state)
                self._observer_started = True
            elif measurement is not None:
                self.observer.update(measurement, self._applied, self._kappa_now)
        if disturbance is not None:
            d = np.asarray(disturbance, dtype=float).reshape(-1)[:2]
            if d.shape != (2,):
                raise ValueError(f"disturbance must be [F_y, M_z], got {disturbance!r}")
        elif self.observer is not None:
            d = self.observer.estimate
        else:
            d = np.zeros(2)
        self._kappa_now = k_now
        if o.model == "successive" and self._n_calls % o.relinearize_every == 0:
            self._relinearize(state, d, k_now)
        self._n_calls += 1
        # perception: dead zones on what the driver sees of the lane
        x[LY] = _dead_zone(x[LY], o.threshold_lateral)
        x[LPSI] = _dead_zone(x[LPSI], o.threshold_heading)
        # delay: predict over the commands already committed (one affine map)
        if self.n_delay:
            lag = (self._lag_state,) if o.lag > 0 else ()
            x = self._dl @ np.concatenate([x, lag, self._buffer, k_delay, d, _ONE])
        elif o.lag > 0:
            x = np.append(x, self._lag_state)
        command = self._solve_qp(x, d, k_mpc)
        if self.n_delay:
            self._buffer.append(command)
            command = self._buffer.popleft()
        if o.remnant_rms > 0:  # motor noise after the delay, before the neuromuscular lag
            n = self._remnant
            self._remnant = self._a_rem * n + self._b_rem * float(self._rng.standard_normal())
            command += (self._remnant - n) / self.dt
        # neuromuscular lag: the mean of the lagged rate over the step (exact for theta_sw)
        if o.lag > 0:
            a0, al = self._lag_state, self._alpha
            applied = command + (a0 - command) * o.lag * (1.0 - al) / self.dt
            self._lag_state = al * a0 + (1.0 - al) * command
        else:
            applied = command
        applied = min(max(float(applied), -self.max_rate), self.max_rate)
        self._applied = applied
        return applied

    def _relinearize(self, state: np.ndarray, d: np.ndarray, kappa: float) -> None:
        s = np.asarray(state, dtype=float).reshape(-1)
        x0 = np.zeros(pl.N_X)
        if s.shape[0] == pl.N_X:
            x0[:] = s
        else:
            x0[list(LATERAL_INDEX)] = lateral_state(s)
        u0 = np.zeros(pl.N_U)
        u0[pl.U_STEER], u0[pl.U_FY], u0[pl.U_MZ], u0[pl.U_KAPPA] = self._applied, *d, kappa
        base = lateral_model(row=self._nonlinear_row, x0=x0, u0=u0)
        if not (np.isfinite(base.A).all() and np.isfinite(base.c).all()):
            return  # keep the previous model
        lag = self.options.lag
        self._build(with_lag(base, lag) if lag > 0 else base)
        if self.observer is not None:
            self.observer.set_model(base.discretize(self.dt))
        self._stats["relinearizations"] += 1

    def _solve_qp(self, x0: np.ndarray, d: np.ndarray, k_mpc: np.ndarray) -> float:
        """Plan for the initial state ``x0`` (after the delay), the disturbance ``d`` held
        over the horizon and the curvature ``k_mpc`` per MPC step; returns the rate to
        apply now (the plan's first, or the fallback)."""
        qp, N, sv = self._qp, self.horizon, self.solver
        t0 = time.perf_counter()
        v = np.concatenate([x0, d, k_mpc])
        self._last_v = v  # the QP's initial state and known inputs (see last_qp_inputs)
        m = sv.m
        # offsets of the constraint rows, the unconstrained minimiser, its row values
        ouA = qp.Ms @ v + qp.ms
        off, u_free = ouA[:m], ouA[m : m + N]
        # angle rows hard, a limit already out of reach relaxed to the nearest reachable;
        # torque rows soft (T - s <= lim, T + s >= -lim): lba = min(lo - off, relax_lo)
        np.minimum(np.subtract(qp.lo, off, out=sv.lba), qp.relax_lo, out=sv.lba)
        np.maximum(np.subtract(qp.hi, off, out=sv.uba), qp.relax_hi, out=sv.uba)
        self._stats["solves"] += 1
        if self.options.qp_shortcut and self._feasible(u_free, ouA[m + N :]):
            sv.x[:N], sv.x[N:] = u_free, 0.0
            self._times.append(time.perf_counter() - t0)
            self._stats["shortcuts"] += 1
            self._plan = u_free.copy()
            self._plan_age = 0
            self._have_plan = True
            return float(self._plan[0])
        g = qp.Mg @ v + qp.g0
        sv.g[:] = g
        sv.lbx[:N], sv.ubx[:N] = -self.max_rate, self.max_rate
        sv.lbx[N:], sv.ubx[N:] = 0.0, np.inf
        # warm start: the previous plan shifted by the time elapsed since it was computed
        sv.x0[:N] = self._shifted_plan(self._plan_age + 1)
        sv.x0[N:] = 0.0
        ok = False
        try:
            if not (np.isfinite(g).all() and np.isfinite(off).all()):
                raise FloatingPointError("non-finite QP data (state, preview or disturbance)")
            ok, self.last_status = sv.solve()
            ok = ok and bool(np.isfinite(sv.x).all())
        except Exception as e:  # a failed solve must never end the run
            self.last_status = f"{type(e).__name__}: {e}"
            ok = False
        self._times.append(time.perf_counter() - t0)
        if ok:
            self._plan = np.clip(sv.x[:N], -self.max_rate, self.max_rate)
            self._plan_age = 0
            self._have_plan = True
            return float(self._plan[0])
        self._stats["failures"] += 1
        self._stats["fallbacks"] += 1
        self._plan_age += 1
        if self.options.solver == "qpoases" and not self.last_status.startswith("Floating"):
            sv.rebuild()  # a failed active-set hot start is not reused
        return self.fallback_command(self._plan_age)

    def _feasible(self, u: np.ndarray, au: np.ndarray) -> bool:
        """Whether the unconstrained minimiser ``u`` (slacks 0; ``au`` its constraint row
        values) meets the rate box and every row: then it is the QP's optimum (strictly
        convex; the slacks' multipliers are their positive linear weights). NaN fails."""
        sv, rate = self.solver, self.max_rate
        if not (-rate <= u.min() and u.max() <= rate):
            return False
        return bool((au >= sv.lba).all() and (au <= sv.uba).all())

    @property
    def last_qp_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """(x0, W) of the last QP: the initial state after the delay and the known inputs
        W = [F_y, M_z, kappa] per MPC step, flattened (3 N,)."""
        n, N = self._dm.Ad.shape[0], self.horizon
        v = getattr(self, "_last_v", None)
        if v is None:
            raise RuntimeError("last_qp_inputs: no QP solved yet")
        W = np.empty((N, 3))
        W[:, 0], W[:, 1], W[:, 2] = v[n], v[n + 1], v[n + 2 :]
        return v[:n].copy(), W.ravel()

    def fallback_command(self, age: int) -> float:
        """The last plan's rate for ``age`` control steps after it was computed (0 beyond
        its horizon or without a plan): what a failed solve applies."""
        j = int(math.floor(age * self.dt / self.dt_mpc + 1e-9))
        return float(self._plan[j]) if self._have_plan and j < self.horizon else 0.0

    def _shifted_plan(self, age: int) -> np.ndarray:
        """The last plan resampled on an MPC grid that starts ``age`` control steps after it
        was computed (at the step midpoints; 0 beyond its horizon): the warm start."""
        if not self._have_plan:
            return np.zeros(self.horizon)
        t = age * self.dt + (np.arange(self.horizon) + 0.5) * self.dt_mpc
        idx = np.floor(t / self.dt_mpc).astype(int)
        out = np.zeros(self.horizon)
        ok = idx < self.horizon
        out[ok] = self._plan[idx[ok]]
        return out


# -- named profiles (configs/drivers/mpc/*.yaml) -------------------------------------------------
PROFILE_UNITS: dict[str, str] = {
    "delay": "s", "lag": "s", "threshold_lateral": "m", "threshold_heading": "rad",
    "remnant_rms": "rad", "remnant_time_constant": "s", "preview_distance": "m",
    "weight_lateral": "1/(m^2 s)", "weight_heading": "1/(rad^2 s)", "weight_yaw_rate": "s/rad^2",
    "weight_rate": "s/rad^2", "weight_torque": "1/(N^2 m^2 s)",
}  # fmt: skip
"""Unit of every :class:`MPCOptions` field a profile file may set (checked on load)."""


class _HumanLikeSection(Section):
    delay: Quantity
    lag: Quantity
    threshold_lateral: Quantity
    threshold_heading: Quantity
    remnant_rms: Quantity
    remnant_time_constant: Quantity
    preview_distance: Quantity | None = None


class _WeightSection(Section):
    weight_lateral: Quantity | None = None
    weight_heading: Quantity | None = None
    weight_yaw_rate: Quantity | None = None
    weight_rate: Quantity | None = None
    weight_torque: Quantity | None = None


class _TargetSection(Section):
    """Published ranges the profile is calibrated to: ``<metric>_min`` / ``<metric>_max``."""

    sdlp_min: Quantity
    sdlp_max: Quantity
    steering_reversal_rate_min: Quantity
    steering_reversal_rate_max: Quantity
    steering_reversal_rate_3deg_min: Quantity | None = None
    steering_reversal_rate_3deg_max: Quantity | None = None
    steering_reversal_rate_2hz_min: Quantity | None = None
    steering_reversal_rate_2hz_max: Quantity | None = None


class _MPCProfileFile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str
    human_like: _HumanLikeSection
    weights: _WeightSection = _WeightSection()
    targets: _TargetSection | None = None


@dataclass(frozen=True)
class MPCProfile:
    """A named MPC driver: its :class:`MPCOptions` and the published ranges it is calibrated
    to (``targets``: metric name -> (low, high), in the metric's unit)."""

    name: str
    description: str
    options: MPCOptions
    targets: dict[str, tuple[float, float]] = field(default_factory=dict)
    path: Path | None = None


def mpc_profile_names() -> list[str]:
    """Names of the shipped MPC profiles (``configs/drivers/mpc/<name>.yaml``)."""
    return sorted(p.stem for p in config_path(*PROFILE_DIR).glob("*.yaml"))


def _targets(section: _TargetSection | None, src: str) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    if section is None:
        return out
    for key, q in section:
        unit = "m" if key.startswith("sdlp") else "1/min"
        if q is not None and q.unit != unit:
            raise ConfigError(f"{src}: field 'targets.{key}': unit must be {unit!r}, "
                              f"got {q.unit!r}")  # fmt: skip
    vals = section.values()
    for key in vals:
        if key.endswith("_min"):
            metric = key[: -len("_min")]
            if f"{metric}_max" not in vals:
                raise ConfigError(f"{src}: field 'targets.{metric}_max': missing (a target "
                                  f"range needs both {metric}_min and {metric}_max)")  # fmt: skip
            lo, hi = vals[key], vals[f"{metric}_max"]
            if not lo <= hi:
                raise ConfigError(f"{src}: field 'targets.{metric}_min' = {lo:g} must not "
                                  f"exceed targets.{metric}_max = {hi:g}")  # fmt: skip
            out[metric] = (lo, hi)
        elif f"{key[: -len('_max')]}_min" not in vals:
            raise ConfigError(f"{src}: field 'targets.{key[: -len('_max')]}_min': missing (a "
                              "target range needs both ends)")  # fmt: skip
    return out


def load_mpc_profile(profile: str | Path) -> MPCProfile:
    """An MPC profile by name (one of :func:`mpc_profile_names`) or from a YAML path.
    ConfigError naming the file and the field for a bad file; ValueError listing the shipped
    names for an unknown name."""
    p = Path(profile)
    if p.suffix not in (".yaml", ".yml"):
        names = mpc_profile_names()
        if str(profile) not in names:
            raise ValueError(f"unknown MPC profile {str(profile)!r}: allowed {names}")
        p = config_path(*PROFILE_DIR, f"{profile}.yaml")
    f = load_config(p, _MPCProfileFile)
    options = build_from_sections(MPCOptions, PROFILE_UNITS, str(p), f.human_like, f.weights)
    return MPCProfile(f.name, f.description, options, _targets(f.targets, str(p)), p)


class MPCDriver:
    """Driver-protocol wrapper of :class:`LaneKeepingMPC` (privileged: reads ``info``).

    ``reset(info)`` builds the MPC from ``info['vehicle_params']`` (or ``params``),
    ``info['speed']`` and ``info['dt']``; ``act`` reads ``info['state']``, the lane preview
    (``preview_distances``/``preview_curvature``), for the observer the sensors
    (``info['outputs']``, the plant outputs, if the environment gives them; otherwise the
    sensors that the state alone determines) and, with ``disturbance='privileged'``,
    ``info['aero_loads']``. It returns ``rate / info['action_scale']`` clipped to [-1, 1].
    """

    privileged = True

    def __init__(
        self,
        params: VehicleParams | None = None,
        options: MPCOptions | None = None,
        horizon: int = 40,
        dt_mpc: float = 0.05,
        name: str = "mpc",
    ) -> None:
        self.params = params
        self.options = options or MPCOptions()
        if not isinstance(self.options, MPCOptions):
            raise ValueError(f"options must be an MPCOptions, got {type(options).__name__}")
        self.horizon, self.dt_mpc, self.name = horizon, dt_mpc, name
        self.profile: MPCProfile | None = None  # set by from_profile
        self.mpc: LaneKeepingMPC | None = None
        self._key: tuple | None = None
        self._scale = 1.0

    @classmethod
    def from_profile(
        cls, profile: str | Path | MPCProfile = "human_like", **overrides: Any
    ) -> MPCDriver:
        """The MPC driver of a named profile (or a loaded one, or a YAML path), with
        :class:`MPCOptions` fields overridden; named ``mpc:<profile>``."""
        prof = profile if isinstance(profile, MPCProfile) else load_mpc_profile(profile)
        allowed = sorted(f.name for f in fields(MPCOptions))
        unknown = sorted(set(overrides) - set(allowed))
        if unknown:
            raise ValueError(f"unknown MPCOptions fields {unknown}: allowed {allowed}")
        drv = cls(options=replace(prof.options, **overrides), name=f"mpc:{prof.name}")
        drv.profile = prof
        return drv

    def reset(self, info: dict[str, Any], seed: int | None = None) -> None:
        """Build (or reuse) the MPC for ``info`` and start an episode; ``seed`` seeds the
        remnant (:meth:`LaneKeepingMPC.reset`)."""
        mode = info.get("action_mode", "angle_rate")
        if mode != "angle_rate":
            raise ValueError(f"MPCDriver steers by steering-wheel rate: action_mode must be "
                             f"'angle_rate', got {mode!r}")  # fmt: skip
        params = self.params if self.params is not None else info.get("vehicle_params")
        if params is None:
            raise ValueError("MPCDriver needs params or info['vehicle_params'] at reset")
        scale = float(info.get("action_scale", 1.0))
        _check("info['action_scale']", scale, 0.0, 1e3, lo_open=True)
        self._scale = scale
        opts = self.options
        if "outputs" not in info and opts.disturbance == "observer":
            # without plant outputs, a_y is not measurable (it needs the aero side force);
            # the torque is computed from the state and the applied rate
            sensors = tuple(s for s in opts.observer_sensors if s != "a_y") or ("r", "y")
            opts = replace(opts, observer_sensors=sensors)
        max_rate = opts.max_rate if opts.max_rate is not None else (
            params.steering.max_wheel_rate.value
        )  # fmt: skip
        opts = replace(opts, max_rate=min(max_rate, scale))  # the action saturates at 1
        key = (id(params), float(info["speed"]), float(info["dt"]), opts)
        if self.mpc is None or key != self._key:
            self.mpc = LaneKeepingMPC(
                params, float(info["speed"]), float(info["dt"]), self.horizon, self.dt_mpc, opts
            )
            self._key = key
            self._row = pl.pack_parameters(params, float(info["speed"]), "angle")
        self._has_outputs = "outputs" in info
        if self.mpc.observer is not None:  # where each sensor is read: state or outputs
            sensors = self.mpc.observer.sensors
            pos_s = [i for i, n in enumerate(sensors) if n in STATE_SENSORS]
            pos_o = [i for i, n in enumerate(sensors) if n not in STATE_SENSORS]
            self._z_pos_s, self._z_pos_o = np.array(pos_s, int), np.array(pos_o, int)
            self._z_idx_s = np.array([pl.STATES.index(sensors[i]) for i in pos_s], int)
            self._z_idx_o = np.array([pl.OUTPUTS.index(sensors[i]) for i in pos_o], int)
        self.mpc.reset(info.get("state"), seed)

    def _measurement(self, state: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The observer's sensors (its ``sensors`` order) from the state and the plant
        outputs (computed from the state and the applied rate where info has none)."""
        outputs = info.get("outputs")
        if outputs is None:
            u = np.zeros((1, pl.N_U))
            u[0, pl.U_STEER] = self.mpc._applied
            outputs = pl.evaluate(np.asarray(state, float)[None], u, self._row)[1][0]
        z = np.empty(len(self.mpc.observer.sensors))
        z[self._z_pos_s] = state[self._z_idx_s]
        z[self._z_pos_o] = np.asarray(outputs, dtype=float)[self._z_idx_o]
        return z

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self.mpc is None:
            raise RuntimeError("MPCDriver.act called before reset")
        state = np.asarray(info["state"], dtype=float)
        if "preview_curvature" in info:
            preview: Preview = (info["preview_distances"], info["preview_curvature"])
        else:
            preview = 0.0
        disturbance = None
        if self.options.disturbance == "privileged":
            disturbance = np.asarray(info["aero_loads"], dtype=float)[:2]
        meas = self._measurement(state, info) if self.mpc.observer is not None else None
        rate = self.mpc.solve(state, preview, disturbance, meas)
        return np.array([min(max(rate / self._scale, -1.0), 1.0)], dtype=np.float32)

    @property
    def stats(self) -> dict[str, float]:
        return self.mpc.stats if self.mpc is not None else {}

    def diagnostics(self) -> dict[str, float]:
        """Solver figures of the MPC since it was built (:attr:`MPC.stats`), for the store."""
        return {k: float(v) for k, v in self.stats.items() if np.isscalar(v)}
