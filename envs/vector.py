"""Natively batched lane keeping: N cars stepped in one vectorised call.

``LaneKeepVectorEnv`` is a ``gymnasium.vector.VectorEnv`` around ``LaneKeepCore`` with N cars.
Car i with seed s_i is bitwise equal to ``LaneKeepEnv`` reset with seed s_i. Autoreset is
same-step (gymnasium's ``AutoresetMode.SAME_STEP``): a finished car is reset inside ``step``,
the returned observation is its first one of the next episode, and the last observation of
the finished episode is in ``infos["final_obs"]`` (with ``infos["_final_obs"]`` marking which
cars). Seeds for later episodes come from the vector env's own generator (seeded by
``reset(seed=...)``), so a run is reproducible from that one seed.

``SB3VecEnv`` adapts it to stable-baselines3's ``VecEnv`` API (which does not take gymnasium
vector envs as they are).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from .config import make_config
from .lane_keep import SEED_LIMIT, LaneKeepCore, check_action, seed_int


class LaneKeepVectorEnv(VectorEnv):
    """N lane-keeping cars in one plant batch (options as ``LaneKeepEnv``).

    **Action**: shape (N, 1), one row per car, with the single env's rules (real float or int
    dtype, NaN/inf refused, values outside [-1, 1] clipped): shape (N,), (N, 2), (1,) or
    (N - 1, 1) raise ValueError naming ``action``, the expected shape and what was got; a
    refused action leaves every car untouched.

    **Seed**: ``reset(seed=...)`` takes None, an int s in [0, 2**63 - N] (car i gets s + i) or a
    sequence (list, tuple, 1-d integer array) of exactly N ints in [0, 2**63); bool is refused.
    Anything else raises ValueError naming ``seed``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, **options: Any) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        options.setdefault("max_episode_steps", 6000)
        self.config = make_config(**options)
        self.num_envs = int(num_envs)
        self.core = LaneKeepCore(self.config, self.num_envs)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.single_observation_space = spaces.Box(
            self.core.obs_low.astype(np.float32),
            self.core.obs_high.astype(np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.num_envs, 1), dtype=np.float32)
        self.observation_space = spaces.Box(
            np.tile(self.core.obs_low.astype(np.float32), (self.num_envs, 1)),
            np.tile(self.core.obs_high.astype(np.float32), (self.num_envs, 1)),
            dtype=np.float32,
        )
        self._seed_rng = np.random.default_rng()
        self.render_mode = None

    @property
    def state(self) -> np.ndarray:
        """Plant state of every car after the last step, (N, 20), order
        ``aerohandling.vehicle.STATES`` (a copy: writing to it does not change the cars)."""
        return self.core.plant.x.copy()

    def _new_seeds(self, k: int) -> np.ndarray:
        return self._seed_rng.integers(0, 2**63 - 1, size=k)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """``seed``: an int (car i gets seed + i, like gymnasium's vector envs) or one per car."""
        if options:
            raise ValueError(f"reset takes no options (got {sorted(options)})")
        seeds = self.check_seed(seed)
        if seeds is None:
            seeds = self._new_seeds(self.num_envs)
        elif np.ndim(seed) == 0:
            self._seed_rng = np.random.default_rng(int(seeds[0]))
        else:
            self._seed_rng = np.random.default_rng(seeds.tolist())
        self.core.reset_cars(np.arange(self.num_envs), seeds)
        return self.core.observe(), {"seed": seeds.copy()}

    def check_seed(self, seed: Any) -> np.ndarray | None:
        """The N car seeds (int64) ``reset(seed=seed)`` uses, None for None; ValueError naming
        ``seed`` and what is allowed otherwise (see the class docstring)."""
        n = self.num_envs
        allowed = (
            f"seed must be None, an int in [0, 2**63 - {n}] (car i gets seed + i) or a "
            f"sequence of exactly {n} ints in [0, 2**63), one per car"
        )
        if isinstance(seed, np.ndarray) and seed.ndim == 0:
            seed = seed.item()
        if seed is None:
            return None
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            if not seed_int(seed, SEED_LIMIT - n + 1):
                raise ValueError(f"{allowed}, got {seed!r}")
            return int(seed) + np.arange(n, dtype=np.int64)
        if not (
            isinstance(seed, (list, tuple, range))
            or (isinstance(seed, np.ndarray) and seed.ndim == 1)
        ):
            raise ValueError(f"{allowed}, got {seed!r} ({type(seed).__name__})")
        if len(seed) != n:
            raise ValueError(f"{allowed}, got {len(seed)} seeds for {n} cars")
        for i, s in enumerate(seed):
            if not seed_int(s):
                raise ValueError(f"{allowed}; seed[{i}] is {s!r} ({type(s).__name__})")
        return np.array([int(s) for s in seed], dtype=np.int64)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, rew, term, trunc = self.core.step(check_action(actions, (self.num_envs, 1)))
        infos: dict[str, Any] = {}
        done = term | trunc
        if done.any():
            cars = np.flatnonzero(done)
            final = np.zeros_like(obs)
            final[cars] = obs[cars]
            infos["final_obs"] = final
            infos["_final_obs"] = done.copy()
            self.core.reset_cars(cars, self._new_seeds(cars.size))
            obs = self.core.observe()
        return obs, rew, term, trunc, infos

    def close_extras(self, **kwargs: Any) -> None:
        return None
