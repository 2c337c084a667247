"""stable-baselines3 adapter for the natively batched lane-keeping env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from .lane_keep import check_action
from .vector import LaneKeepVectorEnv


class SB3VecEnv(VecEnv):
    """``LaneKeepVectorEnv`` as an SB3 ``VecEnv`` (auto-reset, ``terminal_observation`` and
    ``TimeLimit.truncated`` in the per-car infos, as SB3 expects). Actions and seeds follow
    ``LaneKeepVectorEnv``'s rules (actions (N, 1)) and are checked where they come in:
    ``step_async`` and ``seed``."""

    def __init__(self, venv: LaneKeepVectorEnv) -> None:
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_action(actions, (self.num_envs, 1))

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        assert self._actions is not None, "step_async first"
        obs, rew, term, trunc, infos = self.venv.step(self._actions)
        done = term | trunc
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            final = infos["final_obs"]
            for i in np.flatnonzero(done):
                out[i]["terminal_observation"] = final[i]
                out[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
        return obs, rew.astype(np.float32), done, out

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        self.venv.check_seed(seed)
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        return None

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
        return [getattr(self.venv, method_name)(*args, **kw)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)
