"""Run a driver in a lane-keeping environment and record what the metrics need.

The environment always runs with privileged info so the record has the full state, but a
driver that is not ``privileged`` only ever sees the public keys of ``info``.

:func:`rollout` drives one car through ``LaneKeepEnv``; :func:`rollout_batch` drives N cars
(seeds and configurations) through ``LaneKeepCore`` directly, one core per distinct set of
env options stepped in lock step, and returns for every car the Rollout that :func:`rollout`
gives for the same driver, seed and options, bit for bit.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerohandling.envs.config import make_config
from aerohandling.envs.info import PrivilegedInfo, public
from aerohandling.envs.lane_keep import LaneKeepCore, LaneKeepEnv, check_action
from aerohandling.vehicle import plant as pl

from .base import BatchDriver, Driver, DriverInfo, PerCarDriver

# record channels (SI): name -> what it is
CHANNELS = {
    "t": "time, s",
    "y": "lateral offset from the lane centre, m (left +)",
    "psi": "heading relative to the lane, rad",
    "r": "yaw rate, rad/s",
    "a_y": "lateral acceleration, m/s^2",
    "phi": "roll angle, rad",
    "delta_sw": "steering-wheel angle, rad",
    "steer_rate": "steering-wheel rate, rad/s",
    "T_sw": "steering-wheel torque, N m",
    "delta": "road-wheel angle, rad",
    "F_y_aero": "aero side force at the CG, N",
    "M_z_aero": "aero yawing moment about the CG, N m",
    "M_x_aero": "aero rolling moment about the CG, N m",
    "action": "normalised action",
    "reward": "reward",
}


@dataclass
class Rollout:
    """One episode: ``signals`` maps the names of :data:`CHANNELS` to arrays (n,)."""

    signals: dict[str, np.ndarray]
    fs: float
    seed: int
    terminated: bool
    steps: int
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    @property
    def completed(self) -> bool:
        return not self.terminated


def log_step(
    rec: dict[str, np.ndarray], k: int, info: PrivilegedInfo, action: float, reward: float
) -> None:
    """Write row ``k`` of a record (arrays per :data:`CHANNELS`) from a privileged ``info``."""
    x, y, loads = info["state"], info["outputs"], info["aero_loads"]
    rec["t"][k] = info["time"]
    rec["y"][k] = x[pl.Y]
    rec["psi"][k] = x[pl.PSI]
    rec["r"][k] = x[pl.R]
    rec["a_y"][k] = y[pl.O_AY]
    rec["phi"][k] = x[pl.PHI]
    rec["delta_sw"][k] = x[pl.TSW]
    rec["steer_rate"][k] = x[pl.WSW]
    rec["T_sw"][k] = y[pl.O_TSW]
    rec["delta"][k] = y[pl.O_DELTA]
    rec["F_y_aero"][k] = loads[0]
    rec["M_z_aero"][k] = loads[1]
    rec["M_x_aero"][k] = loads[2]
    rec["action"][k] = action
    rec["reward"][k] = reward


def rollout(
    driver: Driver,
    seed: int,
    duration: float = 60.0,
    env: LaneKeepEnv | None = None,
    **env_options: Any,
) -> Rollout:
    """Drive one episode of ``duration`` seconds (or until termination) and record it."""
    if env is None:
        env_options = {**env_options, "privileged_info": True}
        env = LaneKeepEnv(**env_options)
    elif not env.config.privileged_info:
        raise ValueError("rollout needs an env built with privileged_info=True")
    obs, info = env.reset(seed=int(seed))
    driver.reset(info if driver.privileged else public(info), seed=int(seed))
    n = int(round(duration / env.config.dt))
    rec = {k: np.empty(n + 1) for k in CHANNELS}

    log_step(rec, 0, info, 0.0, 0.0)
    terminated = False
    k = 0
    for k in range(1, n + 1):
        a = np.asarray(driver.act(obs, info if driver.privileged else public(info)))
        a = a.astype(np.float32).reshape(1)  # what the env gets, and what is recorded
        obs, reward, terminated, _, info = env.step(a)
        log_step(rec, k, info, float(a[0]), reward)
        if terminated:
            break
    signals = {key: v[: k + 1].copy() for key, v in rec.items()}
    return Rollout(
        signals,
        1.0 / env.config.dt,
        int(seed),
        bool(terminated),
        k,
        {
            "configuration": env.config.configuration,
            "scenario": env.config.scenario,
            "driver": driver.name,
        },
    )


def _takes_active(driver: BatchDriver) -> bool:
    """Whether ``driver.act_batch`` takes the ``active`` mask (a BatchDriver written before it
    existed does not: it keeps being asked for every car, finished ones included)."""
    try:
        params = inspect.signature(driver.act_batch).parameters
    except (TypeError, ValueError):
        return False
    return "active" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


class _Group:
    """The cars of a batch that share one set of env options: one core, its record."""

    def __init__(self, options: Mapping[str, Any], cars: list[int], seeds: list[int],
                 duration: float, privileged: bool) -> None:  # fmt: skip
        self.cfg = make_config(**{**options, "privileged_info": True})
        self.cars = np.array(cars, dtype=np.int64)
        self.seeds = np.array(seeds, dtype=np.int64)
        m = len(cars)
        self.core = LaneKeepCore(self.cfg, m)
        self.n_steps = int(round(duration / self.cfg.dt))
        self.privileged = privileged
        n1 = self.n_steps + 1
        core = self.core
        self.x = np.empty((n1, m, core.plant.x.shape[1]))
        self.y = np.empty((n1, m, core.plant.y.shape[1]))
        self.loads = np.empty((n1, m, 3))
        self.t = np.empty((n1, m))
        self.action = np.empty((n1, m))
        self.reward = np.empty((n1, m))
        self.active = np.ones(m, dtype=bool)
        self.n_active = m
        self.steps = np.zeros(m, dtype=np.int64)
        self.terminated = np.zeros(m, dtype=bool)

    def reset(self) -> tuple[np.ndarray, list[DriverInfo]]:
        core = self.core
        core.reset_cars(np.arange(self.cars.size), self.seeds)
        self.log(0, np.zeros(self.cars.size), np.zeros(self.cars.size))
        if self.n_steps == 0:
            self.active[:] = False
            self.n_active = 0
        infos = [core.info(j, self.privileged, at_reset=True) for j in range(self.cars.size)]
        return core.observe(), infos

    def log(self, k: int, action: np.ndarray, reward: np.ndarray) -> None:
        core = self.core
        self.x[k] = core.plant.x
        self.y[k] = core.plant.y
        self.loads[k] = core.aero.loads_cg[:, :3]
        self.t[k] = core.t
        self.action[k] = action
        self.reward[k] = reward

    def step(self, k: int, action: np.ndarray, infos: list[DriverInfo]) -> np.ndarray:
        """Step every car with ``action`` (m, 1) float32 (a finished car's row is ignored),
        record row ``k``, update ``infos`` of the cars still running; the observations."""
        core = self.core
        every = self.n_active == self.cars.size
        if not every:
            action = np.where(self.active[:, None], action, np.float32(0.0))
        obs, rew, term, _ = core.step(check_action(action, (self.cars.size, 1)))
        self.log(k, action[:, 0], rew)
        if k >= self.n_steps or term.any():
            ended = self.active.copy() if k >= self.n_steps else self.active & term
            self.terminated |= self.active & term
            self.steps[ended] = k
            self.active &= ~ended
            self.n_active = int(self.active.sum())
            every = False
            if ended.any() and self.n_active:
                # a finished car restarts so that its state stays finite; its record has ended
                core.reset_cars(np.flatnonzero(ended), self.seeds[ended])
                obs = core.observe()
        privileged = self.privileged
        for j in range(self.cars.size) if every else np.flatnonzero(self.active).tolist():
            infos[j] = core.info(j, privileged)
        return obs

    def rollout(self, j: int, driver_name: str) -> Rollout:
        k = int(self.steps[j]) + 1
        x, y, loads = self.x[:k, j], self.y[:k, j], self.loads[:k, j]
        columns = {
            "t": self.t[:k, j], "y": x[:, pl.Y], "psi": x[:, pl.PSI], "r": x[:, pl.R],
            "a_y": y[:, pl.O_AY], "phi": x[:, pl.PHI], "delta_sw": x[:, pl.TSW],
            "steer_rate": x[:, pl.WSW], "T_sw": y[:, pl.O_TSW], "delta": y[:, pl.O_DELTA],
            "F_y_aero": loads[:, 0], "M_z_aero": loads[:, 1], "M_x_aero": loads[:, 2],
            "action": self.action[:k, j], "reward": self.reward[:k, j],
        }  # fmt: skip
        signals = {c: np.ascontiguousarray(columns[c], dtype=float).copy() for c in CHANNELS}
        meta = {"configuration": self.cfg.configuration, "scenario": self.cfg.scenario,
                "driver": driver_name}  # fmt: skip
        return Rollout(signals, 1.0 / self.cfg.dt, int(self.seeds[j]),
                       bool(self.terminated[j]), k - 1, meta)  # fmt: skip


def rollout_batch(
    driver: BatchDriver | Sequence[Driver],
    seeds: Sequence[int],
    duration: float = 60.0,
    env_options: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
) -> list[Rollout]:
    """Drive N cars for ``duration`` seconds (each until its termination) and record each.

    ``driver``: a :class:`~aerohandling.drivers.base.BatchDriver` for the N cars or one
    :class:`~aerohandling.drivers.base.Driver` per car; ``seeds``: one per car;
    ``env_options``: the LaneKeep options of every car (one mapping) or of each car (N
    mappings). Cars with equal options share one ``LaneKeepCore``; the cores step in lock
    step and the driver acts on all N cars at once. Returns one Rollout per car, in order,
    equal (every signal bit for bit) to ``rollout(driver_i, seeds[i], duration,
    **env_options[i])``; a car that terminates stops recording there, as a single run does.
    """
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    if n == 0:
        raise ValueError("rollout_batch needs at least one seed (one per car), got none")
    if isinstance(driver, BatchDriver):
        drv: BatchDriver = driver
    else:
        drv = PerCarDriver(list(driver))
        if len(drv) != n:
            raise ValueError(f"rollout_batch: {len(drv)} drivers for {n} seeds; give one per car")
    if env_options is None or isinstance(env_options, Mapping):
        per_car: list[Mapping[str, Any]] = [dict(env_options or {})] * n
    else:
        per_car = list(env_options)
        if len(per_car) != n:
            raise ValueError(
                f"rollout_batch: env_options has {len(per_car)} entries for {n} seeds; give one "
                "mapping for every car or one per car"
            )
    by_options: dict[str, list[int]] = {}
    for i, o in enumerate(per_car):
        by_options.setdefault(repr(sorted(o.items())), []).append(i)
    privileged = bool(drv.privileged)
    groups = [_Group(per_car[c[0]], c, [seeds[i] for i in c], duration, privileged)
              for c in by_options.values()]  # fmt: skip
    n_obs = {g.core.n_obs for g in groups}
    if len(n_obs) > 1:
        raise ValueError(
            f"rollout_batch: the cars' env options give observations of different sizes "
            f"{sorted(n_obs)} (preview_distances); one driver cannot act on them together"
        )
    obs = np.empty((n, n_obs.pop()), dtype=np.float32)
    infos: list[Any] = [None] * n
    ginfos: list[list[DriverInfo]] = []
    for g in groups:
        o, gi = g.reset()
        obs[g.cars] = o
        ginfos.append(gi)
        for j, car in enumerate(g.cars):
            infos[car] = gi[j]
    drv.reset_batch(infos, seeds)
    single = len(groups) == 1  # the cars in order in one core: its arrays are the batch's
    if single:
        infos = ginfos[0]
    takes_active = _takes_active(drv)
    active = np.ones(n, dtype=bool)
    for k in range(1, max(g.n_steps for g in groups) + 1):
        if not any(g.n_active for g in groups):
            break
        if takes_active and sum(g.n_active for g in groups) < n:
            for g in groups:
                active[g.cars] = g.active
            actions = np.asarray(drv.act_batch(obs, infos, active=active))
        else:
            actions = np.asarray(drv.act_batch(obs, infos))
        if actions.shape != (n, 1):
            raise ValueError(
                f"driver {drv.name!r}: act_batch returned shape {actions.shape}; allowed "
                f"({n}, 1), one action per car"
            )
        actions = actions.astype(np.float32)
        for g, gi in zip(groups, ginfos, strict=True):
            if not g.n_active:
                continue
            if single:
                obs = g.step(k, actions, gi)
                continue
            obs[g.cars] = g.step(k, actions[g.cars], gi)
            for j, car in enumerate(g.cars.tolist()):
                infos[car] = gi[j]
    names = [d.name for d in drv.drivers] if isinstance(drv, PerCarDriver) else [drv.name] * n
    out: list[Any] = [None] * n
    for g in groups:
        for j, car in enumerate(g.cars):
            out[car] = g.rollout(j, names[car])
    return out
