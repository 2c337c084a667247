"""The torch-free parts of the learned driver that training and the torch components share:
observation names and scaling, reward shaping and the batched held-out evaluation.

(``training`` orchestrates and imports ``rl_components`` lazily; both import this module, so
neither imports the other at module level.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy only where used: the train CLI's parser reads RewardShaping
    import numpy as np

# per-channel precision scales (SI) of ObservationScaler: the steady state of a good driver at
# 120 km/h on the baseline car is ~0.5 mm, 0.3 mrad, 2 mrad/s, 0.03 m/s^2, 5 mrad, 0.3 N m
BASE_SCALE = {
    "y": 1e-3,
    "psi": 3e-4,
    "r": 2e-3,
    "a_y": 0.03,
    "theta_sw": 5e-3,
    "T_sw": 0.3,
    "U": 10.0,
}
OBS_NAMES_BASE = ("y", "psi", "r", "a_y", "theta_sw", "T_sw", "U")  # as aerohandling.envs.lane_keep


def observation_names(preview_distances: Sequence[float]) -> list[str]:
    return [*OBS_NAMES_BASE, *(f"preview_{d:g}m" for d in preview_distances)]


def observation_scaling(
    preview_distances: Sequence[float], speed: float
) -> tuple[list[float], list[float]]:
    """(offset, scale) per observation channel for ``ObservationScaler``."""
    offset = [0.0] * (len(OBS_NAMES_BASE) + len(preview_distances))
    offset[OBS_NAMES_BASE.index("U")] = float(speed)
    scale = [BASE_SCALE[n] for n in OBS_NAMES_BASE]
    # preview point k is -y - psi d_k: its typical size grows with the distance
    scale += [BASE_SCALE["y"] + BASE_SCALE["psi"] * float(d) for d in preview_distances]
    return offset, scale


@dataclass(frozen=True)
class RewardShaping:
    """Shaped per-step reward ``exp(-|y|/sigma_y - |psi|/sigma_psi) - w_action a^2``
    (y, psi: observation channels 0, 1 after the step; a: the clipped normalised action)."""

    sigma_y: float = 0.02  # m
    sigma_psi: float = 0.005  # rad
    w_action: float = 3.0

    def __post_init__(self) -> None:
        if not (self.sigma_y > 0 and self.sigma_psi > 0 and self.w_action >= 0):
            raise ValueError(
                f"reward shaping needs sigma_y > 0, sigma_psi > 0 and w_action >= 0, got {self}"
            )

    def reward(self, y: np.ndarray, psi: np.ndarray, action: np.ndarray) -> np.ndarray:
        import numpy as np

        y, psi, a = (np.abs(np.asarray(v, dtype=float)) for v in (y, psi, action))
        return np.exp(-y / self.sigma_y - psi / self.sigma_psi) - self.w_action * a * a


# -- evaluation -------------------------------------------------------------------------------
def evaluate_batched(
    act: Callable[[np.ndarray], np.ndarray],
    seeds: Sequence[int],
    duration: float = 60.0,
    **env_options: Any,
) -> dict[str, Any]:
    """Drive one car per seed for ``duration`` s in one batch (car i equals a single
    ``LaneKeepEnv`` with seed i, bit for bit; only the batched policy call may round
    differently). ``act`` maps observations (N, n_obs) to actions (N, 1). Returns per seed the
    SDLP (m, :func:`aerohandling.core.signals.sdlp` of y over the run), completion and the
    action RMS."""
    import numpy as np

    from aerohandling.core.signals import sdlp
    from aerohandling.envs.config import make_config
    from aerohandling.envs.vector import LaneKeepVectorEnv
    from aerohandling.vehicle import plant as pl

    n = len(seeds)
    opts = {k: v for k, v in env_options.items() if k != "max_episode_steps"}
    steps = int(round(duration / make_config(**opts).dt))
    env = LaneKeepVectorEnv(num_envs=n, max_episode_steps=steps + 1, **opts)
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    ys = np.empty((steps + 1, n))
    acts = np.empty((steps, n))
    ys[0] = env.state[:, pl.Y]
    alive = np.ones(n, dtype=bool)
    length = np.full(n, steps)
    for k in range(steps):
        a = np.clip(np.asarray(act(obs), dtype=float).reshape(n, 1), -1.0, 1.0)
        acts[k] = a[:, 0]
        obs, _, term, _, _ = env.step(a)
        newly = alive & term
        if newly.any():  # the env has reset these cars already
            length[newly] = k + 1
            alive &= ~term
        ys[k + 1] = env.state[:, pl.Y]
    # a car that left the lane counts up to its last state before the terminal step
    sdlps = [sdlp(ys[: length[i] + int(alive[i]), i]) for i in range(n)]
    rms = [float(np.sqrt(np.mean(acts[: length[i], i] ** 2))) for i in range(n)]
    return {
        "seeds": [int(s) for s in seeds],
        "sdlp": sdlps,
        "completed": alive.tolist(),
        "action_rms": rms,
    }
