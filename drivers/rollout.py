"""Run a driver in a lane-keeping environment and record what the metrics need.

The environment always runs with privileged info so the record has the full state, but a
driver that is not ``privileged`` only ever sees the public keys of ``info``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerohandling.envs.info import PrivilegedInfo, public
from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.vehicle import plant as pl

from .base import Driver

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
        obs, reward, terminated, _, info = env.step(a.astype(np.float32).reshape(1))
        log_step(rec, k, info, float(a.reshape(-1)[0]), reward)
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
