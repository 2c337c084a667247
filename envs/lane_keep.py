"""``aerohandling/LaneKeep-v0``: hold the lane at 120 km/h under aerodynamic disturbances.

The environment composes three blocks that do not reach into each other: the vehicle plant
(``aerohandling.vehicle``), the aero loads (``aerohandling.envs.aero_block.AeroLoads``: wake
fluctuations of the selected configuration, quasi-steady lateral aero from the aero sideslip,
crosswind turbulence and gusts, mean loads, optional motion-induced vertical aero) and the scenario
(lane geometry, optional ISO 8608 road, open-loop weave). ``LaneKeepCore`` steps N cars at
once; ``LaneKeepEnv`` is the core with N = 1 and ``aerohandling.envs.vector.LaneKeepVectorEnv`` the
core with N cars, so both run the same arithmetic and car i of a batch equals a single env with
the same seed, bit for bit.

**Action** (Box [-1, 1], shape (1,), float32): with ``action_mode='angle_rate'`` the
steering-wheel rate, ``action * action_scale`` rad/s (default scale 1.5 rad/s); with
``'torque'`` the driver's steering-wheel torque, ``action * action_scale`` N m (default 8 N m).
Accepted: anything numpy turns into a real array (float or integer dtype) of exactly the
space's shape, (1,) here: ``np.array([0.3], np.float32)``, a float64 or int array, ``[0.3]``.
Refused with ValueError naming ``action``, the expected shape and what was got: any other
shape, a 0-d scalar or Python float included (wrap it, ``[a]``; gymnasium's ``Box.contains``
refuses it too), and bool, complex, string, bytes, object (dicts, None, ragged lists) dtypes (a
bool would be cast to full steering). NaN or infinite values raise ValueError; values outside
[-1, 1] are clipped (as gymnasium's ClipAction). A refused action leaves the env untouched. In
the open-loop scenarios the environment steers itself (angle interface) and ignores the action
(still checked): ``weave`` (ISO 13674-1 0.2 Hz sine of the steering-wheel angle),
``random_steer`` and ``step_steer`` (ISO 7401 random and repeated step inputs, see
:mod:`aerohandling.envs.scenarios`).

**Seed**: ``reset(seed=...)`` takes None (a fresh seed from the env's generator) or an int in
[0, 2**63) (Python or numpy integer; bool refused); anything else raises ValueError naming
``seed``.

**Observation** (float32, finite bounds; values are clipped to them)::

    0 y          lateral offset from the lane centre, m (left +)           [-5, 5]
    1 psi        heading error relative to the lane, rad                   [-1, 1]
    2 r          yaw rate, rad/s                                           [-2, 2]
    3 a_y        lateral acceleration, m/s^2                               [-20, 20]
    4 theta_sw   steering-wheel angle, rad                                 [-8, 8]
    5 T_sw       steering-wheel torque felt (angle mode) or applied, N m   [-30, 30]
    6 U          speed, m/s                                                [0, 80]
    7..          lane centre at each preview distance, relative to the car, m   [-50, 50]

**Reward** per step: ``alive - w_y (y/tol)^2 - w_psi (psi/0.05 rad)^2 - w_T (T_sw/5 N m)^2 -
w_a a^2`` (weights in ``LaneKeepConfig.reward``; tol = (lane_width - car_width)/2 = 0.85 m).

**Termination**: a wheel crosses the lane marking (|y| > tol; not in the open-loop
scenarios, which run on a wide test area), or instability (|r| > 1.5 rad/s,
|beta| > 0.3 rad, or a non-finite state). **Truncation**: ``max_episode_steps`` (registered:
6000 = 60 s, by gymnasium's TimeLimit; the vector env truncates itself, default 6000).

**Info** (typed in :mod:`aerohandling.envs.info`): ``time``, ``dt``, ``speed``,
``action_mode``, ``action_scale``, ``distance``; with ``privileged_info=True`` also ``state``
(plant state, order ``aerohandling.vehicle.STATES``), ``outputs`` (plant outputs, order
``aerohandling.vehicle.OUTPUTS``), ``aero_loads`` ([F_y, M_z, M_x, F_z, M_y] at the CG),
``aero_coefficients``,
``preview_distances`` and ``preview_curvature``, and at reset ``vehicle_params``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces

from aerohandling.aero_models.fluctuation import _refill
from aerohandling.core.threads import use_parallel as _use_parallel
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.analysis import steady_cornering
from aerohandling.vehicle.road import RoadProfile

from . import fused
from .aero_block import AeroLoads
from .config import LaneKeepConfig, make_config
from .info import PrivilegedInfo, PublicInfo
from .scenarios import (
    OPEN_LOOP_SCENARIOS,
    Lane,
    RandomSteer,
    StepSteer,
    make_lane,
    random_steer_lines,
    steering_wheel_response,
)

OBS_NAMES_BASE = ("y", "psi", "r", "a_y", "theta_sw", "T_sw", "U")
_OBS_LOW = np.array([-5.0, -1.0, -2.0, -20.0, -8.0, -30.0, 0.0])
_OBS_HIGH = np.array([5.0, 1.0, 2.0, 20.0, 8.0, 30.0, 80.0])
PREVIEW_BOUND = 50.0
PREVIEW_CURVATURE_POINTS = np.arange(0.0, 121.0, 2.0)  # m, for privileged drivers


@numba.njit(cache=True)
def _observe_reward(x, y, a, ahead, preview, speed, tol, term_tol, w, lo, hi, steps, limit, obs,
                    rew, term, trunc):  # fmt: skip
    """Observation, reward, termination and truncation of every car (see the class doc)."""
    for c in range(x.shape[0]):
        yy, psi, r = x[c, pl.Y], x[c, pl.PSI], x[c, pl.R]
        vals = (yy, psi, r, y[c, pl.O_AY], x[c, pl.TSW], y[c, pl.O_TSW], speed)
        for i in range(7):
            obs[c, i] = vals[i]
        for k in range(preview.size):
            obs[c, 7 + k] = -yy - psi * preview[k] + ahead[c, k]
        for i in range(obs.shape[1]):
            v = obs[c, i]
            if not np.isfinite(v):
                v = 0.0
            obs[c, i] = min(max(v, lo[i]), hi[i])
        t_sw = y[c, pl.O_TSW]
        rew[c] = (
            w[0] - w[1] * (yy / tol) ** 2 - w[2] * (psi / 0.05) ** 2
            - w[3] * (t_sw / 5.0) ** 2 - w[4] * a[c] * a[c]
        )  # fmt: skip
        finite = True
        for i in range(x.shape[1]):
            if not np.isfinite(x[c, i]):
                finite = False
        t = (abs(yy) > term_tol) or (abs(r) > 1.5) or (abs(y[c, pl.O_BETA]) > 0.3) or not finite
        term[c] = t
        trunc[c] = (limit > 0) and (steps[c] >= limit) and not t


_REAL_KINDS = "fiu"  # float, signed and unsigned int; not bool, complex, str, object
SEED_LIMIT = 2**63  # seeds are stored as int64


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as a finite real array of exactly ``shape``, else ValueError naming ``action``,
    the expected shape and dtype and what was got (values are not clipped here)."""
    if not (type(action) is np.ndarray and action.shape == shape and action.dtype.kind == "f"):
        action = _convert_action(action, shape)
    # one value (the single env): a scalar test, ~1 us cheaper than the array reduction
    if not (math.isfinite(action[0]) if shape == (1,) else np.isfinite(action).all()):
        at = tuple(int(i) for i in np.argwhere(~np.isfinite(action))[0])
        raise ValueError(
            f"action must be finite, got {float(action[at])} at index {at} of the action of "
            f"shape {shape}"
        )
    return action


def _convert_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    allowed = f"action must be a real (float or int, not bool) array of shape {shape}"
    try:
        a = np.asarray(action)
    except (TypeError, ValueError) as e:  # ragged lists, foreign tensors
        raise ValueError(
            f"{allowed}, got a {type(action).__name__} numpy cannot take ({e})"
        ) from None
    if a.shape == shape and a.dtype.kind in _REAL_KINDS:
        return a
    got = f"shape {a.shape} dtype {a.dtype}"
    if type(action) is not np.ndarray:
        got += f" (from {type(action).__name__})"
    hint = "; wrap a scalar as [a]" if a.shape == () and a.dtype.kind in _REAL_KINDS else ""
    raise ValueError(f"{allowed}, got {got}{hint}")


def check_seed(seed: Any) -> int | None:
    """``seed`` as an int in [0, 2**63) (None passes), else ValueError naming ``seed``."""
    if isinstance(seed, np.ndarray) and seed.ndim == 0:
        seed = seed.item()
    if seed is None or seed_int(seed):
        return seed if seed is None else int(seed)
    raise ValueError(
        f"seed must be None or an int in [0, 2**63) (bool refused), got {seed!r} "
        f"({type(seed).__name__})"
    )


def seed_int(seed: Any, limit: int = SEED_LIMIT) -> bool:
    """Whether ``seed`` is a Python or numpy int (not bool) in [0, limit)."""
    return isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and 0 <= seed < limit


def _child_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(int(seed)).spawn(n)


class LaneKeepCore:
    """N cars in one vectorised step; the single and vector envs are thin shells around it."""

    def __init__(self, config: LaneKeepConfig, n: int = 1) -> None:
        self.cfg = config
        self.n = n
        self.params = load_vehicle(config.vehicle)
        self.speed = config.speed
        self.dt = config.dt
        self.aero = AeroLoads(self.params, config, n)
        steering_mode = "torque" if config.action_mode == "torque" else "angle"
        self.open_loop = config.scenario in OPEN_LOOP_SCENARIOS
        if self.open_loop:
            steering_mode = "angle"
        self.plant = VehiclePlant(
            self.params,
            n,
            PlantOptions(
                speed=self.speed,
                steering_mode=steering_mode,
                tyre_model=config.tyre_model,
                dt=config.dt,
            ),
            ride_aero=self.aero.ride_coupling,
        )
        self.lane: Lane = make_lane(config.scenario, config.event_scale)
        self.preview = np.asarray(config.preview_distances, dtype=float)
        self.n_obs = len(OBS_NAMES_BASE) + self.preview.size
        self.obs_low = np.concatenate([_OBS_LOW, np.full(self.preview.size, -PREVIEW_BOUND)])
        self.obs_high = np.concatenate([_OBS_HIGH, np.full(self.preview.size, PREVIEW_BOUND)])
        self.tol = config.lateral_tolerance
        # the open-loop tests run on a wide test area: no lane-departure termination
        self._term_tol = np.inf if self.open_loop else self.tol
        self.scale = config.scale
        self.wheelbase = self.params.wheelbase
        self._u = np.zeros((n, pl.N_U))
        self._u[:, pl.U_FZ : pl.U_MY + 1] = self.aero.mean_vertical
        self._u0 = self._u.copy()  # a reset car's inputs: none left over from its last run
        self.t = np.zeros(n)
        self.s = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.road: RoadProfile | None = None
        self.seeds = np.zeros(n, dtype=np.int64)
        self._weave_amp = 0.0
        w = config.reward
        self._weights = np.array([w.alive, w.lateral, w.heading, w.torque, w.action])
        self._zero_ahead = np.zeros((n, self.preview.size))
        self._random: RandomSteer | None = None
        self._steps: StepSteer | None = None
        if config.scenario in ("weave", "step_steer"):
            # amplitudes from the linear steady-state a_y / steering-wheel angle gain
            sc = steady_cornering(self.params, 0.01, self.speed)
            self._weave_amp = 0.01 * config.weave_amplitude_ay / sc.lateral_acceleration
            if config.scenario == "step_steer":
                amp = 0.01 * config.step_steer_ay / sc.lateral_acceleration
                self._steps = StepSteer(amp, config.step_steer_period)
        elif config.scenario == "random_steer":
            h_ay = steering_wheel_response(self.params, self.speed, random_steer_lines(), "a_y")
            self._random = RandomSteer(n, config.random_steer_ay_rms, h_ay)
        if config.road_class is not None:  # every car's profile is redrawn at its reset
            self.road = RoadProfile(config.road_class, np.zeros(self.n, dtype=np.int64))
        self._action_mode = "angle_rate" if self.open_loop else config.action_mode
        self._bind()

    # -- the fused step's buffers ---------------------------------------------------------------
    def _bind(self) -> None:
        """Move every per-car array the step touches into the fused kernel's flat buffers
        (see :mod:`aerohandling.envs.fused`) and point the blocks' attributes at views of them,
        so the blocks (resets, info, observe) and the kernel share one copy."""
        n, a = self.n, self.aero
        wake = a.wake.bank if a.wake is not None else None
        turb = a.turbulence.bank if a.turbulence is not None else None
        lat, road, plant = a.lateral, self.road, self.plant

        def bank_parts(b, tag):
            if b is None:
                return {f"{tag}x": np.zeros((0, n)), f"{tag}xn": np.zeros((0, n)),
                        f"{tag}noise": np.zeros((n, 0, 0))}, {
                        f"{tag}phi": np.zeros((0, 1)), f"{tag}sq": np.zeros((0, 1)),
                        f"{tag}val": np.zeros(0), f"{tag}off": np.zeros(1)}, {
                        f"{tag}ptr": np.zeros(2, np.int64), f"{tag}idx": np.zeros(0, np.int64),
                        f"{tag}boff": np.zeros(0, np.int64), f"{tag}blen": np.zeros(0, np.int64),
                        f"{tag}k": np.zeros(1, np.int64)}  # fmt: skip
            return {f"{tag}x": b._x, f"{tag}xn": b._xn, f"{tag}noise": b._noise}, {
                f"{tag}phi": b._phi, f"{tag}sq": b._sq, f"{tag}val": b._val,
                f"{tag}off": b.offset}, {
                f"{tag}ptr": b._ptr, f"{tag}idx": b._idx, f"{tag}boff": b._off,
                f"{tag}blen": b._len, f"{tag}k": np.array([b._k], np.int64)}  # fmt: skip

        ws, wc, wi = bank_parts(wake, "w")
        ts, tc, ti = bank_parts(turb, "t")
        state = {
            "x": plant.x, "y": plant.y, "u": self._u, "t": self.t, "s": self.s,
            "a": np.zeros(n), "steer": np.zeros(n), "rew": np.zeros(n), "coef": a.coefficients,
            "loads": a.loads_cg, "wind": a.wind,
            "lwy": lat._wy if lat is not None else np.zeros(n),
            "lwx": lat._wx if lat is not None else np.zeros(n), **ws, **ts,
            "rz": road._z if road is not None else np.zeros((n, 0)),
            "rs0": road._s0 if road is not None else np.zeros(n),
        }  # fmt: skip
        zoh = getattr(plant, "_zoh", None)
        if zoh is None:
            zoh = tuple(np.zeros(sh) for sh in (
                (pl.N_X, pl.N_X), (pl.N_X, pl.N_U), (pl.N_Y, pl.N_X), (pl.N_Y, pl.N_U), pl.N_Y
            ))  # fmt: skip
        lane = self.lane
        ge, k1e, k2e = lane._lap2
        sc = dict.fromkeys(fused.FLOAT_SCALARS, 0.0)
        sc.update(
            dt=self.dt, speed=self.speed, sdt=self.speed * self.dt, scale=self.scale,
            rx=a.rx, rz=a.rz, sc0=a.scales[0], sc1=a.scales[1], sc2=a.scales[2],
            wb=self.wheelbase, tol=self.tol, ttol=self._term_tol, lanel=lane.length,
            dtp=plant.options.dt,
        )  # fmt: skip
        lag = False
        if lat is not None:
            k = lat.config.admittance.k.value
            lag = k > 0
            if lag:  # LateralAero.step's constant factor, computed as it does
                tau = k * lat.config.body.length.value / np.asarray(lat.U, dtype=float)
                lag_a = np.exp(-a.dt / tau)
                sc.update(laga=float(lag_a), lag1=float(1 - lag_a))
            sl = lat.config.slopes
            sc.update(xref=lat.config.body.x_ref.value, uair=lat.U, sl0=sl[0], sl1=sl[1],
                      sl2=sl[2])  # fmt: skip
        # the weave and step-steer schedules run in the kernel; random steer fills steer here
        self._schedule = 0
        if self.cfg.scenario == "weave":
            self._schedule = fused.WEAVE
            sc.update(wamp=self._weave_amp, ww=2 * np.pi * self.cfg.weave_frequency)
        elif self._steps is not None:
            self._schedule = fused.STEP_STEER
            sc.update(samp=self._steps.amplitude, sper=self._steps.period)
        if a.gust is not None:
            g = a.gust
            sc.update(gv=g.velocity, gstart=g.start, gramp=g.ramp_length, gzone=g.zone_length)
        if road is not None:
            sc.update(rsp=road.spacing)
        const = {
            "p": plant.p, "ad": zoh[0], "bd": zoh[1], "cc": zoh[2], "dd": zoh[3], "y0": zoh[4],
            **wc, **tc, "grid": lane.grid, "kappa": lane.kappa, "k1": lane.k1, "k2": lane.k2,
            "ge": ge, "k1e": k1e, "k2e": k2e, "prev": self.preview, "weights": self._weights,
            "lo": self.obs_low, "hi": self.obs_high,
            "sc": np.array([sc[k] for k in fused.FLOAT_SCALARS]),
        }  # fmt: skip
        ints = {"header": np.zeros(fused.N_HEADER, np.int64), "steps": self.steps, **wi, **ti}
        F, fv, fo = fused.pack(state, fused.STATE_FIELDS, np.float64)
        C, _, co = fused.pack(const, fused.CONST_FIELDS, np.float64)
        int_names = ("header",) + fused.INT_FIELDS
        I, iv, io = fused.pack(ints, int_names, np.int64)
        scalars = {
            "n": n, "nobs": self.n_obs, "npv": self.preview.size,
            "wns": ws["wx"].shape[0], "wnb": ws["wnoise"].shape[1], "wmm": wc["wphi"].shape[1],
            "wnout": wi["wptr"].size - 1, "wnblk": wi["wboff"].size,
            "tns": ts["tx"].shape[0], "tnb": ts["tnoise"].shape[1], "tmm": tc["tphi"].shape[1],
            "tnout": ti["tptr"].size - 1, "tnblk": ti["tboff"].size,
            "rw": state["rz"].shape[1], "ngrid": lane.grid.size, "nge": ge.size,
            "has_wake": wake is not None, "has_lat": lat is not None, "has_turb": turb is not None,
            "has_gust": a.gust is not None,
            "gust_cos": a.gust is not None and a.gust.shape == "cosine", "lag": lag,
            "sin2b": lat is not None and lat.config.shape == "sin2b",
            "has_road": road is not None, "curved": not lane.is_straight,
            "periodic": lane.periodic, "open_loop": self.open_loop,
            "schedule": self._schedule,
            "zoh": plant.integrator == "zoh", "angle": plant.options.steering_mode == "angle",
            "nsub": plant.options.substeps, "limit": self.cfg.max_episode_steps or 0,
        }  # fmt: skip
        I[: len(fused.STATE_FIELDS)] = fo
        I[fused.K_P : fused.K_P + len(fused.CONST_FIELDS)] = co
        I[fused.J_STEPS : fused.J_STEPS + len(fused.INT_FIELDS)] = io[1:]
        I[fused.H_N : fused.N_HEADER] = [int(scalars[k]) for k in fused.INT_SCALARS]
        self._F, self._C, self._I = F, C, I
        plant.x, plant.y, self._u, self.t, self.s = fv["x"], fv["y"], fv["u"], fv["t"], fv["s"]
        self._a, self._steer, self._rew = fv["a"], fv["steer"], fv["rew"]
        a.coefficients, a.loads_cg, a.wind = fv["coef"], fv["loads"], fv["wind"]
        if lat is not None:
            lat._wy, lat._wx = fv["lwy"], fv["lwx"]
        for b, tag in ((wake, "w"), (turb, "t")):
            if b is not None:
                b._x, b._xn, b._noise = fv[f"{tag}x"], fv[f"{tag}xn"], fv[f"{tag}noise"]
        if road is not None:
            road._z, road._s0 = fv["rz"], fv["rs0"]
        self.steps = iv["steps"]
        self._obs = np.zeros((n, self.n_obs), dtype=np.float32)
        self._flags = np.zeros((2, n), dtype=np.bool_)

    def _banks(self) -> tuple:
        a = self.aero
        return (a.wake.bank if a.wake is not None else None,
                a.turbulence.bank if a.turbulence is not None else None)  # fmt: skip

    def _sync_banks(self) -> None:
        """Tell the filter banks where the kernel is in their noise blocks (their resets
        draw the rest of the current block)."""
        for bank, j in zip(self._banks(), (fused.J_WK, fused.J_TK), strict=True):
            if bank is not None:
                bank._k = int(self._I[self._I[j]])

    def __getstate__(self) -> dict[str, Any]:
        self._sync_banks()
        return self.__dict__.copy()

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()  # unpickled views are copies: share one buffer again

    # -- reset --------------------------------------------------------------------------------
    def reset_cars(self, cars: np.ndarray, seeds: np.ndarray) -> None:
        """Reset the given car indices with the given seeds (common random numbers: the same
        seed gives the same turbulence, road and initial state for every configuration)."""
        cars = np.asarray(cars, dtype=np.int64)
        self.seeds[cars] = seeds
        self._sync_banks()
        x0 = np.zeros((cars.size, pl.N_X))
        for j, (car, seed) in enumerate(zip(cars, seeds, strict=True)):
            # a 4th child for the random steering input: the first three are unchanged
            ss_init, ss_aero, ss_road, ss_steer = _child_seeds(int(seed), 4)
            rng = np.random.default_rng(ss_init)
            x0[j, pl.Y] = self.cfg.initial_offset_std * rng.standard_normal()
            x0[j, pl.PSI] = self.cfg.initial_heading_std * rng.standard_normal()
            self.aero.reset_car(int(car), ss_aero)
            if self.road is not None:
                self.road.reset_car(int(car), ss_road)
            if self._random is not None:
                self._random.reset_car(int(car), ss_steer)
        self.plant.x[cars] = x0
        self.t[cars] = 0.0
        self.s[cars] = self.cfg.start_distance
        self.steps[cars] = 0
        self._u[cars] = self._u0[cars]
        self._refresh_outputs(cars)

    def _refresh_outputs(self, cars: np.ndarray) -> None:
        u = self._u[cars].copy()
        u[:, pl.U_STEER] = 0.0
        _, y = pl.evaluate(self.plant.x[cars], u, self.plant.p[cars])
        self.plant.y[cars] = y

    # -- step ---------------------------------------------------------------------------------
    def steer_input(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical steering input (rad/s or N m) and the clipped normalised action, (N,);
        ``action`` (N, 1), as :func:`check_action` passes it."""
        a = np.asarray(action, dtype=float).reshape(self.n, -1)[:, 0]
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        if self.cfg.scenario == "weave":  # kept as it was: weave runs stay bit-identical
            w = 2 * np.pi * self.cfg.weave_frequency
            rate = self._weave_amp * (np.sin(w * (self.t + self.dt)) - np.sin(w * self.t))
            return rate / self.dt, a
        if self.open_loop:
            # the rate that lands the wheel exactly on the scheduled angle at the next step
            nxt, now = self.scheduled_angle(self.t + self.dt), self.scheduled_angle(self.t)
            return (nxt - now) / self.dt, a
        return a * self.scale, a

    def scheduled_angle(self, t: np.ndarray) -> np.ndarray:
        """Steering-wheel angle (rad) an open-loop scenario imposes at each car's time ``t``
        (s), (N,)."""
        if self._random is not None:
            return self._random.angle(t)
        if self._steps is not None:
            return self._steps.angle(t)
        return self._weave_amp * np.sin(2 * np.pi * self.cfg.weave_frequency * t)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance all cars; returns (obs (N, n_obs) float32, reward, terminated, truncated)."""
        obs, rew, flags = self.step_views(action)
        return obs.copy(), rew.copy(), flags[0].copy(), flags[1].copy()

    def step_views(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`step` without the copies: the core's own (obs, reward, [terminated,
        truncated]) buffers, overwritten by the next step (for the env shells)."""
        act = action if type(action) is np.ndarray else np.asarray(action)
        if act.dtype != np.float64:  # one compiled signature (float32 -> float64 is exact)
            act = act.astype(np.float64)
        if act.ndim != 2:
            act = act.reshape(self.n, -1)
        if not act.flags.c_contiguous:
            act = np.ascontiguousarray(act)
        if self.open_loop and not self._schedule:
            self._steer[:] = self.steer_input(act)[0]
        parallel = self.n > 1 and _use_parallel(self.n, self.plant.integrator == "zoh")
        kernel = fused.step_parallel if parallel else fused.step_serial
        F, C, I, obs, flags = self._F, self._C, self._I, self._obs, self._flags
        while status := kernel(F, C, I, obs, flags, act):
            self._rare_work(status)
        return obs, self._rew, flags

    def _rare_work(self, status: int) -> None:
        """What a kernel call flagged: refill a noise block or extend a road window (then the
        step runs), or raise as the plant and the road do."""
        if status & fused.BAD_INPUT:
            self.plant._check_finite(self._u, "input")
        if status & fused.BAD_STATE:
            self.plant._check_finite(self.plant.x, "state (the integration diverged)")
        for bit, bank, j in zip((fused.REFILL_WAKE, fused.REFILL_TURB), self._banks(),
                                (fused.J_WK, fused.J_TK), strict=True):  # fmt: skip
            if status & bit:
                _refill(bank._rngs, bank._noise)
                self._I[self._I[j]] = 0
                bank._k = 0
        road = self.road
        if status & fused.ROAD_SHIFT:
            for car in range(self.n):
                while (self.s[car] - road._s0[car]) / road.spacing + 2 >= road._width:
                    road._shift(car)
        elif status & fused.ROAD_BEHIND:
            raise ValueError("road positions must not decrease by more than the kept history")

    def _post(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = self.n
        obs = np.empty((n, self.n_obs), dtype=np.float32)
        rew = np.empty(n)
        term = np.empty(n, dtype=np.bool_)
        trunc = np.empty(n, dtype=np.bool_)
        ahead = (
            None
            if self.lane.is_straight
            else self.lane.preview_offset(self.s, np.zeros(n), np.zeros(n), self.preview)
        )
        _observe_reward(
            self.plant.x, self.plant.y, a, self._zero_ahead if ahead is None else ahead,
            self.preview, self.speed, self.tol, self._term_tol, self._weights, self.obs_low,
            self.obs_high,
            self.steps, self.cfg.max_episode_steps or 0, obs, rew, term, trunc,
        )  # fmt: skip
        return obs, rew, term, trunc

    def observe(self) -> np.ndarray:
        """Observations (N, n_obs) float32 at the current state."""
        return self._post(np.zeros(self.n))[0]

    def info(
        self, car: int, privileged: bool, at_reset: bool = False
    ) -> PublicInfo | PrivilegedInfo:
        """``info`` of car ``car`` as :mod:`aerohandling.envs.info` defines it."""
        s = float(self.s[car])
        if not privileged:
            return {"time": float(self.t[car]), "dt": self.dt, "speed": self.speed,
                    "action_mode": self._action_mode, "action_scale": self.scale,
                    "distance": s}  # fmt: skip
        out: dict[str, Any] = {
            "time": float(self.t[car]), "dt": self.dt, "speed": self.speed,
            "action_mode": self._action_mode, "action_scale": self.scale, "distance": s,
            "state": self.plant.x[car].copy(), "outputs": self.plant.y[car].copy(),
            "aero_loads": self.aero.loads_cg[car].copy(),
            "aero_coefficients": self.aero.coefficients[car].copy(),
            "preview_distances": PREVIEW_CURVATURE_POINTS.copy(),
            # a straight lane's curvature is zero everywhere: no lookup
            "preview_curvature": np.zeros(PREVIEW_CURVATURE_POINTS.size)
            if self.lane.is_straight
            else self.lane.curvature(s + PREVIEW_CURVATURE_POINTS),
        }  # fmt: skip
        if at_reset:
            out["vehicle_params"] = self.params
        return out  # type: ignore[return-value]


class LaneKeepEnv(gym.Env):
    """Lane keeping at highway speed under aero disturbances (see the module docstring).

    **Action**: shape (1,), real dtype (``[0.3]`` or any float/int array of that shape); other
    shapes (0-d scalars included), bool, complex, str and object dtypes, NaN and inf raise
    ValueError naming ``action``; values outside [-1, 1] are clipped. **Seed**: None or an int
    in [0, 2**63), else ValueError naming ``seed``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = make_config(**options)
        self.render_mode = render_mode
        self.core = LaneKeepCore(self.config, 1)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(
            self.core.obs_low.astype(np.float32),
            self.core.obs_high.astype(np.float32),
            dtype=np.float32,
        )
        self._history: list[np.ndarray] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        seed = check_seed(seed)
        super().reset(seed=seed)
        if options:
            raise ValueError(
                f"LaneKeep-v0 reset takes no options (got {sorted(options)}); "
                "pass environment options to gymnasium.make"
            )
        episode_seed = int(self.np_random.integers(0, 2**63 - 1)) if seed is None else int(seed)
        self.core.reset_cars(np.array([0]), np.array([episode_seed]))
        self._history = []
        return self.core.observe()[0], self.core.info(0, self.config.privileged_info, True)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, rew, flags = self.core.step_views(check_action(action, (1,)).reshape(1, 1))
        if self.render_mode is not None:
            self._record()
        info = self.core.info(0, self.config.privileged_info)
        return obs[0].copy(), float(rew[0]), bool(flags[0, 0]), bool(flags[1, 0]), info

    def _record(self) -> None:
        c = self.core
        self._history.append(
            np.array(
                [c.t[0], c.plant.x[0, pl.Y], c.plant.x[0, pl.PSI], c.plant.x[0, pl.TSW],
                 c.plant.y[0, pl.O_TSW], *c.aero.loads_cg[0, :3]]
            )
        )  # fmt: skip

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        from .render import VIEW_AHEAD, render_top_view

        core = self.core
        centre = core.lane.preview_offset(
            np.array([core.s[0]]), np.zeros(1), np.zeros(1), np.maximum(VIEW_AHEAD, 1e-3)
        )[0]
        return render_top_view(
            core.plant.x[0], float(core.t[0]), centre, core.cfg.lane_width, core.cfg.car_width,
            np.array(self._history),
        )  # fmt: skip
