"""Gymnasium environments and the vehicle plant of aerohandling.

``import aerohandling.envs`` registers ``aerohandling/LaneKeep-v0``; ``gymnasium.make(
"aerohandling.envs:aerohandling/LaneKeep-v0")`` works without the import.
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "aerohandling/LaneKeep-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID, entry_point="aerohandling.envs.lane_keep:LaneKeepEnv", max_episode_steps=6000
    )

__all__ = ["ENV_ID"]
