"""Cost of the action check in ``LaneKeepEnv.step``, the unchecked step measured in the same run.

The reference is ``LaneKeepEnv`` with its ``step`` replaced by the body it had before the
action contract (convert, reshape, finite check, core step, info): the ratio is the price of the
check on the fast path (a float32 array of shape (1,)) and on the slow path (a list).

Run: python benchmarks/bench_env_checks.py [--steps 20000] [--repeats 5]   (on an idle machine)
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from aerohandling.envs.lane_keep import LaneKeepEnv, check_action


class _Unchecked(LaneKeepEnv):
    def step(self, action):
        a = np.asarray(action, dtype=float).reshape(1, -1)
        if not np.isfinite(a).all():
            raise ValueError("action must be finite")
        obs, rew, term, trunc = self.core.step(a)
        info = self.core.info(0, self.config.privileged_info)
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), info


def _time(env: LaneKeepEnv, acts: list, steps: int) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(acts[k])
    return (time.perf_counter() - t0) / steps


def _old_conversion(action):
    a = np.asarray(action, dtype=float).reshape(1, -1)
    if not np.isfinite(a).all():
        raise ValueError("action must be finite")
    return a


def _check_alone(action, repeats: int, n: int = 20_000) -> tuple[float, float]:
    out = []
    for fn in (lambda: check_action(action, (1,)).reshape(1, 1), lambda: _old_conversion(action)):
        out.append(np.median([timeit.timeit(fn, number=n) / n for _ in range(repeats)]) * 1e6)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    arr = list(rng.uniform(-0.02, 0.02, size=(args.steps, 1)).astype(np.float32))
    lst = [[float(a[0])] for a in arr]
    envs = {"checked": LaneKeepEnv(), "unchecked": _Unchecked()}
    for label, acts in (("float32 array (1,)", arr), ("list of one float", lst)):
        ts: dict[str, list[float]] = {k: [] for k in envs}
        for _ in range(args.repeats):  # interleaved, so drifting load hits both alike
            for name, env in envs.items():
                ts[name].append(_time(env, acts, args.steps))
        med = {k: float(np.median(v)) * 1e6 for k, v in ts.items()}
        print(
            f"{label:20s} checked {med['checked']:6.2f} us/step   unchecked "
            f"{med['unchecked']:6.2f} us/step   ratio {med['checked'] / med['unchecked']:.3f}"
            f"   (median of {args.repeats} x {args.steps} steps)"
        )
        new, old = _check_alone(acts[0], args.repeats)
        print(f"{'':20s} the check alone {new:.2f} us, the old conversion {old:.2f} us")


if __name__ == "__main__":
    main()
