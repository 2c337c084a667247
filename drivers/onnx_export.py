"""The learned driver as an ONNX graph, for runtimes outside Python (C++, C#, Rust, a
real-time target): ``export_onnx(policy, "lane_keep_ppo.onnx")``.

The graph is the deterministic action of :class:`~aerohandling.drivers.learned.LearnedDriver`:
input ``observation``, float32 (N, n_obs), the environment's observation channels in SI units
(:data:`OBSERVATION_UNITS`; the observation scaling ``ObservationScaler`` is inside the
graph); output ``action``, float32 (N, 1), the mean action of the policy (PPO; SAC: tanh of
the mean) clipped to [-1, 1], the same as ``LearnedDriver.act`` row by row. N is a dynamic
axis (1 for one car). The model's metadata (``metadata_props``) carries the policy's
observation names, units, environment options and action interface as JSON strings
(:func:`onnx_metadata`). Needs the optional extra ``onnx`` (onnx, onnxscript for torch's
exporter, onnxruntime to run it). docs/learned_driver.md shows how to run it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerohandling.core.files import atomic_write_bytes

if TYPE_CHECKING:
    import torch as th

    from .learned import LearnedDriver

INPUT_NAME = "observation"
OUTPUT_NAME = "action"
# SI units of the observation channels (aerohandling.envs.lane_keep); preview_* channels: m
OBSERVATION_UNITS = {
    "y": "m",
    "psi": "rad",
    "r": "rad/s",
    "a_y": "m/s^2",
    "theta_sw": "rad",
    "T_sw": "N m",
    "U": "m/s",
}
ACTION_UNITS = {"angle_rate": "rad/s", "torque": "N m"}


def _require_onnx() -> None:
    missing = []
    for mod in ("onnx", "onnxscript"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise ImportError(
            f"ONNX export needs {' and '.join(missing)}, which "
            f"{'is' if len(missing) == 1 else 'are'} not installed: "
            "pip install 'aerohandling[onnx]'"
        )


def _driver(policy: LearnedDriver | str | Path | None) -> LearnedDriver:
    from .learned import LearnedDriver

    return policy if isinstance(policy, LearnedDriver) else LearnedDriver(policy)


def _deterministic_module(driver: LearnedDriver) -> th.nn.Module:
    """A torch module obs (N, n_obs) -> clipped deterministic action (N, 1) built from the
    policy's own layers (the distribution objects of SB3 do not export)."""
    import torch as th
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel

    policy = driver.policy
    if driver.algo == "ppo":
        if not isinstance(policy, ActorCriticPolicy) or not isinstance(
            policy.action_dist, DiagGaussianDistribution
        ):
            raise ValueError(
                f"ONNX export: a PPO policy with a Gaussian action was expected, got "
                f"{type(policy).__name__} with {type(policy.action_dist).__name__}"
            )
        if policy.squash_output:
            raise ValueError("ONNX export: squashed PPO actions (use_sde) are not supported")

        def mean(obs: th.Tensor) -> th.Tensor:
            f = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
            return policy.action_net(policy.mlp_extractor.forward_actor(f))

    else:  # SAC: LearnedDriver.act takes tanh(mu), then unscales to the action space
        actor = policy.actor
        if actor.use_sde:
            raise ValueError("ONNX export: SAC with gSDE is not supported")
        low = th.as_tensor(np.asarray(policy.action_space.low, dtype=np.float32))
        high = th.as_tensor(np.asarray(policy.action_space.high, dtype=np.float32))
        identity = bool(th.all(low == -1.0) and th.all(high == 1.0))

        def mean(obs: th.Tensor) -> th.Tensor:
            f = BaseModel.extract_features(actor, obs, actor.features_extractor)
            a = th.tanh(actor.mu(actor.latent_pi(f)))
            return a if identity else low + 0.5 * (a + 1.0) * (high - low)

    class Deterministic(th.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.policy = policy  # registers the weights with the module

        def forward(self, observation: th.Tensor) -> th.Tensor:
            return th.clamp(mean(observation), -1.0, 1.0)

    return Deterministic().eval()


def onnx_metadata(driver: LearnedDriver) -> dict[str, str]:
    """The string metadata written into the ONNX model (JSON for lists and dicts)."""
    from aerohandling import __version__

    meta = driver.meta
    names = list(driver.observation_names) or [f"obs_{i}" for i in range(driver.n_obs)]
    units = [OBSERVATION_UNITS.get(n, "m" if n.startswith("preview_") else "") for n in names]
    mode = meta.get("action_mode")
    out = {
        "observation_names": json.dumps(names),
        "observation_units": json.dumps(units),
        "env_options": json.dumps(meta.get("env_options", {}), sort_keys=True),
        "algo": driver.algo,
        "action": (
            "normalised command in [-1, 1]; physical = action * action_scale "
            f"({ACTION_UNITS.get(str(mode), '?')}, action_mode {mode})"
        ),
        "source_policy": driver.path.name,
        "source_policy_sha256": hashlib.sha256(driver.path.read_bytes()).hexdigest(),
        "aerohandling_version": __version__,
        "aerohandling_meta": json.dumps(meta, sort_keys=True, default=str),
    }
    for key in ("action_mode", "action_scale", "dt", "speed"):
        if meta.get(key) is not None:
            out[key] = str(meta[key])
    return out


@contextlib.contextmanager
def _quiet_exporter() -> Iterator[None]:
    """torch's exporter logs progress and optional-dependency notes (torchvision): hide them."""
    log = logging.getLogger("torch.onnx")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        log.setLevel(level)


def export_onnx(
    policy: LearnedDriver | str | Path | None, out_path: str | Path, opset: int | None = None
) -> Path:
    """Write the learned driver ``policy`` (a ``LearnedDriver``, the path of a policy .zip, or
    None for the shipped policy) as an ONNX model at ``out_path``; returns the path.

    Graph: ``observation`` float32 (N, n_obs) -> ``action`` float32 (N, 1), N dynamic (see
    the module docstring). ``opset``: ONNX opset (default: the exporter's, 20 with torch
    2.13). The file is written atomically.
    """
    _require_onnx()
    import onnx
    import torch as th

    driver = _driver(policy)
    module = _deterministic_module(driver)
    example = th.zeros((2, driver.n_obs), dtype=th.float32)
    with _quiet_exporter(), th.no_grad():
        program = th.onnx.export(
            module,
            (example,),
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_shapes=({0: th.export.Dim("N", min=1)},),
            opset_version=opset,
            dynamo=True,
            verbose=False,
        )
    model = program.model_proto
    meta = onnx_metadata(driver)
    names, units = (json.loads(meta[k]) for k in ("observation_names", "observation_units"))
    channels = ", ".join(f"{n} [{u}]" for n, u in zip(names, units, strict=True))
    model.graph.input[0].doc_string = f"float32 (N, {driver.n_obs}), SI units: {channels}"
    model.graph.output[0].doc_string = "float32 (N, 1): " + meta["action"]
    model.doc_string = (
        f"aerohandling learned lane-keeping driver ({driver.algo}, {driver.path.name}): "
        "deterministic action of LearnedDriver.act"
    )
    del model.metadata_props[:]
    for key, value in meta.items():
        model.metadata_props.add(key=key, value=value)
    onnx.checker.check_model(model)
    return atomic_write_bytes(out_path, model.SerializeToString())


def main_export(out_path: str | Path, policy: str | Path | None = None) -> str:
    """The ``aerohandling train --export-onnx`` hook: export and say what was written. A
    missing policy file or missing onnx packages are ValueErrors (the CLI prints them)."""
    try:
        _require_onnx()
        driver = _driver(policy)
    except (ImportError, FileNotFoundError) as err:
        raise ValueError(str(err)) from None
    path = export_onnx(driver, out_path)
    return (
        f"wrote {path}: {INPUT_NAME} float32 (N, {driver.n_obs}) -> {OUTPUT_NAME} float32 "
        f"(N, 1), from {driver.path}"
    )


__all__ = ["INPUT_NAME", "OBSERVATION_UNITS", "OUTPUT_NAME", "export_onnx", "onnx_metadata"]
