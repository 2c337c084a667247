"""Gymnasium environments of aerohandling.

``import aerohandling.envs`` registers ``aerohandling/LaneKeep-v0``:
``gymnasium.make("aerohandling/LaneKeep-v0")`` gives the single env (:class:`LaneKeepEnv`),
``gymnasium.make_vec("aerohandling/LaneKeep-v0", num_envs=N)`` the natively batched
:class:`~aerohandling.envs.vector.LaneKeepVectorEnv` (N cars in one plant batch).
``gymnasium.make("aerohandling.envs:aerohandling/LaneKeep-v0")`` works without the import.
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "aerohandling/LaneKeep-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="aerohandling.envs.lane_keep:LaneKeepEnv",
        vector_entry_point="aerohandling.envs.vector:LaneKeepVectorEnv",
        max_episode_steps=6000,
    )

__all__ = ["ENV_ID"]
