"""The learned driver's action per call: onnxruntime on the exported graph vs
``LearnedDriver.act`` (torch), one observation at a time and a batch of 1000.

Prints the median over ``--repeats`` of the mean time per call (and per observation for the
batch), both measured in the same run, and the ratio torch / onnxruntime; also the largest
|action difference| on the observations used.

Run: python benchmarks/bench_onnx_driver.py [--policy PATH] [--repeats 5]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import onnxruntime as ort  # noqa: E402
import torch  # noqa: E402

from aerohandling.drivers.learned import LearnedDriver  # noqa: E402
from aerohandling.drivers.onnx_export import INPUT_NAME, export_onnx  # noqa: E402
from aerohandling.envs.lane_keep import LaneKeepEnv  # noqa: E402


def recorded(driver: LearnedDriver, steps: int = 1000) -> np.ndarray:
    env = LaneKeepEnv(initial_offset_std=0.2)
    obs, info = env.reset(seed=0)
    driver.reset(info)
    out = []
    for _ in range(steps):
        out.append(obs)
        obs, *_, info = env.step(driver.act(obs, info))
    return np.asarray(out, dtype=np.float32)


def per_call(fn, items, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x in items:
            fn(x)
        times.append((time.perf_counter() - t0) / len(items))
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default=None)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    driver = LearnedDriver(args.policy)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_onnx(driver, Path(tmp) / "policy.onnx")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    obs = recorded(driver)

    def onnx(x: np.ndarray) -> np.ndarray:
        return sess.run(None, {INPUT_NAME: x})[0]

    rows = obs[:, None, :]  # (1000, 1, n_obs): one car per call
    t_torch = per_call(driver.act, obs, args.repeats)
    t_onnx = per_call(onnx, rows, args.repeats)
    t_batch = per_call(onnx, [obs], args.repeats * 20) / len(obs)
    diff = np.max(np.abs(onnx(obs) - np.array([driver.act(o) for o in obs])))
    print(f"observations: {len(obs)} from a recovery run; max |action difference| {diff:.2e}")
    print(f"LearnedDriver.act (torch, 1 thread): {t_torch * 1e6:8.1f} us per call")
    print(f"onnxruntime, one observation:        {t_onnx * 1e6:8.1f} us per call")
    print(f"onnxruntime, batch of {len(obs)}:         {t_batch * 1e6:8.2f} us per observation")
    print(f"ratio act / onnxruntime (one observation): {t_torch / t_onnx:.1f}")


if __name__ == "__main__":
    main()
