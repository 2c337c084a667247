"""The learned driver exported to ONNX: same actions in onnxruntime, metadata, CLI hook."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import onnx  # the optional extra 'onnx', in 'test'
import onnxruntime as ort
import pytest
import torch

from aerohandling.cli import main
from aerohandling.drivers.learned import DEFAULT_POLICY, LearnedDriver
from aerohandling.drivers.onnx_export import INPUT_NAME, OUTPUT_NAME, export_onnx
from aerohandling.envs.lane_keep import LaneKeepEnv


@pytest.fixture(scope="module")
def driver() -> LearnedDriver:
    return LearnedDriver()


@pytest.fixture(scope="module")
def exported(driver: LearnedDriver, tmp_path_factory) -> Path:
    return export_onnx(driver, tmp_path_factory.mktemp("onnx") / "lane_keep_ppo.onnx")


def observations(driver: LearnedDriver, n: int = 1000, seed: int = 0) -> np.ndarray:
    """``n`` realistic observations: a 3 s recovery from an offset driven by the policy, and
    copies of its states perturbed by up to 30 precision units per channel (the scaler's own
    scales, so every channel moves through its scaled range)."""
    env = LaneKeepEnv(initial_offset_std=0.2, initial_heading_std=0.005)
    obs, info = env.reset(seed=seed)
    driver.reset(info, seed=seed)
    rec = []
    for _ in range(300):
        rec.append(obs)
        obs, _, term, _, info = env.step(driver.act(obs, info))
        assert not term
    rec = np.asarray(rec, dtype=np.float32)
    scaler = driver.policy.pi_features_extractor
    scale = 1.0 / scaler.inv_scale.numpy()
    rng = np.random.default_rng(seed)
    base = rec[rng.integers(0, len(rec), n - len(rec))]
    pert = base + scale * rng.uniform(-30.0, 30.0, base.shape) * rng.uniform(0, 1, (len(base), 1))
    return np.concatenate([rec, pert.astype(np.float32)])


def run(path: Path, obs: np.ndarray) -> np.ndarray:
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run([OUTPUT_NAME], {INPUT_NAME: obs})[0]


def test_onnxruntime_equals_learned_driver_act(driver: LearnedDriver, exported: Path) -> None:
    obs = observations(driver)
    assert obs.shape == (1000, driver.n_obs) and np.isfinite(obs).all()
    ref = np.array([driver.act(o) for o in obs])  # (1000, 1)
    batch = run(exported, obs)
    assert batch.shape == (1000, 1) and batch.dtype == np.float32
    one = np.concatenate([run(exported, o[None]) for o in obs[:50]])
    assert np.max(np.abs(batch - ref)) <= 1e-5
    assert np.max(np.abs(one - ref[:50])) <= 1e-5
    assert np.ptp(ref) > 0.5  # the set spans the policy's range (it stays within +-0.51)


def test_clipped_like_act(driver: LearnedDriver, tmp_path: Path) -> None:
    """The shipped policy does not saturate on these observations; one with a 10x output
    layer does, and the graph clips it to [-1, 1] as ``act`` does."""
    hot = copy.deepcopy(driver)
    with torch.no_grad():
        hot.policy.action_net.weight.mul_(10.0)
        hot.policy.action_net.bias.mul_(10.0)
    hot.refresh_weights()  # the compiled kernel acts on a copy of the weights
    path = export_onnx(hot, tmp_path / "hot.onnx")
    obs = observations(driver, n=400)
    ref = np.array([hot.act(o) for o in obs])
    assert (ref == 1.0).sum() > 10 and (ref == -1.0).sum() > 10
    assert np.max(np.abs(run(path, obs) - ref)) <= 1e-5


def test_graph_interface_and_metadata(driver: LearnedDriver, exported: Path) -> None:
    model = onnx.load(str(exported))
    onnx.checker.check_model(model)
    (inp,), (out,) = model.graph.input, model.graph.output
    assert (inp.name, out.name) == ("observation", "action")
    dims = [d.dim_param or d.dim_value for d in inp.type.tensor_type.shape.dim]
    assert dims == ["N", driver.n_obs]
    assert [d.dim_param or d.dim_value for d in out.type.tensor_type.shape.dim] == ["N", 1]
    assert inp.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert "theta_sw [rad]" in inp.doc_string and "preview_60m [m]" in inp.doc_string
    meta = ort.InferenceSession(str(exported)).get_modelmeta().custom_metadata_map
    assert json.loads(meta["observation_names"]) == driver.meta["observation_names"]
    assert json.loads(meta["env_options"]) == driver.meta["env_options"]
    assert json.loads(meta["aerohandling_meta"]) == json.loads(json.dumps(driver.meta))
    names, units = json.loads(meta["observation_names"]), json.loads(meta["observation_units"])
    units = dict(zip(names, units, strict=True))
    assert units["a_y"] == "m/s^2" and units["U"] == "m/s" and units["preview_10m"] == "m"
    assert meta["action_mode"] == "angle_rate" and float(meta["action_scale"]) == 1.5
    assert float(meta["dt"]) == 0.01 and meta["algo"] == "ppo"
    assert meta["source_policy"] == DEFAULT_POLICY.name


def test_cli_hook_writes_the_same_bytes(exported: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "cli.onnx"
    assert main(["train", "--export-onnx", str(out), "--policy", str(DEFAULT_POLICY)]) == 0
    assert "observation float32 (N, 12) -> action float32 (N, 1)" in capsys.readouterr().out
    assert out.read_bytes() == exported.read_bytes()  # the export is deterministic


@pytest.mark.parametrize(
    "args,message",
    [
        (["--policy", "p.zip"], r"--policy only goes with --export-onnx"),
        (["--export-onnx", "x.onnx", "--policy", "missing.zip"], r"no policy file 'missing.zip'"),
    ],
)
def test_cli_hook_errors(args: list[str], message: str, capsys) -> None:
    assert main(["train", *args]) == 2
    err = capsys.readouterr().err
    assert "aerohandling train: error:" in err
    assert re.search(message, err)


@pytest.mark.slow  # the PPO export tests stay in the fast suite
def test_sac_policy_exports_too(tmp_path: Path) -> None:
    """SAC's deterministic action is tanh of the actor's mean (untrained weights suffice)."""
    from stable_baselines3 import SAC

    SAC("MlpPolicy", LaneKeepEnv(), seed=0, device="cpu").save(tmp_path / "sac.zip")
    sac = LearnedDriver(tmp_path / "sac.zip")
    assert sac.algo == "sac"
    path = export_onnx(sac, tmp_path / "sac.onnx")
    obs = observations(LearnedDriver(), n=400)  # the PPO driver keeps the car in the lane
    ref = np.array([sac.act(o) for o in obs])
    assert np.max(np.abs(run(path, obs) - ref)) <= 1e-5
    assert np.ptp(ref) > 0.01  # not a constant
