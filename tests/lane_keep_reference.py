"""Pinned recipe of the lane-keeping reference trajectories, ``tests/data/lane_keep_reference.npz``.

The file was written by the step before the fused kernel (base commit b32cbc4): the fused step
must reproduce it bit for bit. Regenerate (only when the physics is meant to change) with
``python tests/lane_keep_reference.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).resolve().parent / "data" / "lane_keep_reference.npz"
STEPS = 150
PRIV = {"privileged_info": True}
CAMPAIGN = {**PRIV, "road_class": "A", "turbulence_intensity": 0.05}
#: name -> (options, number of cars, seed)
SETUPS: dict[str, tuple[dict, int, int]] = {
    "bare": ({}, 1, 3),
    "campaign_baseline": ({**CAMPAIGN, "configuration": "baseline"}, 1, 11),
    "campaign_vg": ({**CAMPAIGN, "configuration": "combi_lamp_vg"}, 1, 11),
    "campaign_no_turbulence": ({**PRIV, "road_class": "A"}, 1, 5),
    "crosswind_gust": ({**PRIV, "scenario": "crosswind_gust", "start_distance": 95.0}, 1, 2),
    "lane_change": ({**PRIV, "scenario": "lane_change", "start_distance": 190.0}, 1, 4),
    "oval": ({**PRIV, "scenario": "oval", "start_distance": 1400.0, "road_class": "B"}, 1, 6),
    "torque": ({**CAMPAIGN, "action_mode": "torque"}, 1, 7),
    "linear_tyres": ({**CAMPAIGN, "tyre_model": "linear"}, 1, 8),
    "aero_vertical": ({**PRIV, "road_class": "C", "aero_vertical": "B"}, 1, 9),
    "weave": ({**PRIV, "scenario": "weave", "road_class": "A"}, 1, 10),
    "step_steer": ({**PRIV, "scenario": "step_steer", "step_steer_period": 1.0}, 1, 12),
    "random_steer": ({**PRIV, "scenario": "random_steer"}, 1, 13),
    "no_wake_gust_torque": (
        {
            **PRIV,
            "wake_fluctuations": False,
            "gust": True,
            "start_distance": 95.0,
            "action_mode": "torque",
            "initial_offset_std": 0.2,
            "initial_heading_std": 0.01,
        },
        1,
        14,
    ),  # fmt: skip
    "batch7": ({**CAMPAIGN, "max_episode_steps": 100}, 7, 20),
    "batch7_linear_lane_change": (
        {
            "tyre_model": "linear",
            "scenario": "lane_change",
            "start_distance": 190.0,
            "road_class": "A",
            "max_episode_steps": 120,
        },
        7,
        30,
    ),  # fmt: skip
}


def actions(name: str, n: int, steps: int = STEPS) -> np.ndarray:
    """The fixed action sequence of a setup, (steps, n, 1) float32: a smoothed random input
    (large enough that some batched cars leave the lane and are reset)."""
    rng = np.random.default_rng(sum(name.encode()))
    w = rng.uniform(-1.0, 1.0, size=(steps, n, 1))
    a = np.cumsum(w, axis=0) * 0.15
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def run_setup(name: str) -> dict[str, np.ndarray]:
    """Trajectory of one setup: obs, reward, terminated, truncated and the privileged info
    (state, outputs, aero_loads, aero_coefficients, preview_curvature, time, distance)."""
    from aerohandling.envs.lane_keep import LaneKeepEnv
    from aerohandling.envs.vector import LaneKeepVectorEnv

    opts, n, seed = SETUPS[name]
    acts = actions(name, n)
    rec: dict[str, list] = {k: [] for k in ("obs", "reward", "terminated", "truncated")}
    if n == 1:
        env = LaneKeepEnv(**opts)
        obs, info = env.reset(seed=seed)
        extra = ("state", "outputs", "aero_loads", "aero_coefficients", "preview_curvature")
        extra = extra if opts.get("privileged_info") else ()
        for k in extra + ("time", "distance"):
            rec[k] = []
        rec["obs"].append(obs)
        for a in acts:
            obs, r, term, trunc, info = env.step(a[0])
            for k, v in zip(rec, (obs, r, term, trunc), strict=False):
                rec[k].append(v)
            for k in extra + ("time", "distance"):
                rec[k].append(info[k])
    else:
        venv = LaneKeepVectorEnv(n, **opts)
        obs, _ = venv.reset(seed=seed)
        rec["state"] = []
        rec["obs"].append(obs)
        for a in acts:
            obs, r, term, trunc, _ = venv.step(a)
            for k, v in zip(rec, (obs, r, term, trunc), strict=False):
                rec[k].append(v)
            rec["state"].append(venv.state)
    return {k: np.asarray(v) for k, v in rec.items()}


def record(path: Path = REFERENCE) -> None:
    import io

    from aerohandling.core.files import atomic_write_bytes

    data = {}
    for name in SETUPS:
        for k, v in run_setup(name).items():
            data[f"{name}/{k}"] = v
    buf = io.BytesIO()
    np.savez_compressed(buf, **data)
    atomic_write_bytes(path, buf.getvalue())


if __name__ == "__main__":
    record()
    print(REFERENCE, REFERENCE.stat().st_size)
