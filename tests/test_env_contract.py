"""Env contract: a corpus of bad actions and seeds, each refused with a ValueError that names
the argument, what is allowed and what was got; good ones accepted, bit-identical to the
canonical float32 array; a refused action leaves the env untouched."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import aerohandling.envs  # noqa: F401  (registers LaneKeep-v0)
from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.envs.sb3 import SB3VecEnv
from aerohandling.envs.vector import LaneKeepVectorEnv

N = 4
nan, inf = float("nan"), float("inf")

BAD_SINGLE = {
    "shape (0,)": np.zeros(0, np.float32),
    "shape (2,)": np.zeros(2, np.float32),
    "shape (3,)": np.zeros(3),
    "shape (1, 1)": np.zeros((1, 1), np.float32),
    "list of 2": [0.1, 0.2],
    "empty list": [],
    "nested list [[x]]": [[0.1]],
    "ragged list": [[0.1], [0.2, 0.3]],
    "python float": 0.5,
    "python int": 1,
    "numpy float32 scalar": np.float32(0.5),
    "0-d array": np.array(0.5),
    "string": "0.5",
    "bytes": b"0.5",
    "dict": {"steer": 0.5},
    "list of strings": ["0.5"],
    "string array": np.array(["a"]),
    "None": None,
    "list of None": [None],
    "object array": np.array([0.5], dtype=object),
    "object()": object(),
    "complex list": [1 + 0j],
    "complex array": np.array([0.5 + 0.5j]),
    "bool list": [True],
    "bool array": np.array([False]),
    "datetime array": np.array(["2020-01-01"], dtype="datetime64[D]"),
    "NaN": [nan],
    "inf float32": np.array([inf], np.float32),
    "-inf": np.array([-inf]),
}
BAD_VECTOR = {
    "shape (N-1, 1)": np.zeros((N - 1, 1), np.float32),
    "shape (N,)": np.zeros(N, np.float32),
    "shape (N, 2)": np.zeros((N, 2), np.float32),
    "shape (1,)": np.zeros(1, np.float32),
    "shape (1, N)": np.zeros((1, N), np.float32),
    "shape (N, 1, 1)": np.zeros((N, 1, 1)),
    "list of N-1 rows": [[0.0]] * (N - 1),
    "python float": 0.0,
    "bool (N, 1)": np.zeros((N, 1), bool),
    "string": "0",
    "object (N, 1)": np.zeros((N, 1), dtype=object),
    "NaN in car 2": np.array([[0.0], [0.0], [nan], [0.0]]),
    "inf": np.full((N, 1), inf, np.float32),
}


@pytest.fixture(scope="module")
def single():
    env = LaneKeepEnv()
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def vector():
    venv = LaneKeepVectorEnv(N, max_episode_steps=50)
    venv.reset(seed=0)
    return venv


@pytest.mark.parametrize("action", BAD_SINGLE.values(), ids=BAD_SINGLE.keys())
def test_single_bad_action_refused(single, action):
    with pytest.raises(ValueError) as e:
        single.step(action)
    assert "action" in str(e.value) and "(1,)" in str(e.value), str(e.value)


@pytest.mark.parametrize("action", BAD_VECTOR.values(), ids=BAD_VECTOR.keys())
def test_vector_bad_action_refused(vector, action):
    with pytest.raises(ValueError) as e:
        vector.step(action)
    assert "action" in str(e.value) and f"({N}, 1)" in str(e.value), str(e.value)


def test_message_says_what_was_got(single):
    with pytest.raises(ValueError, match=r"shape \(3,\) dtype float64"):
        single.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"dtype <U3 \(from str\)"):
        single.step("0.5")
    with pytest.raises(ValueError, match=r"shape \(\) .*wrap a scalar as \[a\]"):
        single.step(0.5)
    with pytest.raises(ValueError, match=r"got nan at index \(2, 0\)"):
        LaneKeepVectorEnv(N).step(BAD_VECTOR["NaN in car 2"])


def test_sb3_and_gym_make_paths_refuse_too():
    venv = SB3VecEnv(LaneKeepVectorEnv(N, max_episode_steps=20))
    venv.reset()
    with pytest.raises(ValueError, match=rf"action.*\({N}, 1\).*got shape \({N},\)"):
        venv.step_async(np.zeros(N))
    with pytest.raises(ValueError, match=r"seed"):
        venv.seed(-1)
    env = gym.make("aerohandling/LaneKeep-v0")
    with pytest.raises(ValueError, match=r"seed must be None or an int"):
        env.reset(seed=-1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action.*\(1,\).*got shape \(3,\)"):
        env.step(np.zeros(3, np.float32))


def _run(env, action, steps=3):
    env.reset(seed=11)
    out = [env.step(action) for _ in range(steps)]
    return np.stack([o[0] for o in out]), np.array([o[1] for o in out])


GOOD_SINGLE = [
    ("float32", np.array([0.375], np.float32), np.array([0.375], np.float32)),
    ("float64", np.array([0.375]), np.array([0.375], np.float32)),
    ("float16", np.array([0.375], np.float16), np.array([0.375], np.float32)),
    ("list of one float", [0.375], np.array([0.375], np.float32)),
    ("tuple of one float", (0.375,), np.array([0.375], np.float32)),
    ("int64 array", np.array([1]), np.array([1.0], np.float32)),
    ("uint8 array", np.array([0], np.uint8), np.array([0.0], np.float32)),
    ("list of one int", [-1], np.array([-1.0], np.float32)),
    ("out of range, clipped", np.array([3.0]), np.array([1.0], np.float32)),
    ("non-contiguous view", np.array([[0.375, 9.0]])[0, :1], np.array([0.375], np.float32)),
]


@pytest.mark.parametrize("name,action,canonical", GOOD_SINGLE, ids=[g[0] for g in GOOD_SINGLE])
def test_single_good_action_bit_identical(single, name, action, canonical):
    obs, rew = _run(single, action)
    obs_c, rew_c = _run(LaneKeepEnv(), canonical)
    assert np.array_equal(obs, obs_c) and np.array_equal(rew, rew_c)


def test_vector_good_actions_bit_identical(vector):
    canonical = np.array([[0.375], [-0.5], [1.0], [0.0]], np.float32)
    ref = _run(vector, canonical)
    for action in (canonical.astype(np.float64), canonical.tolist(), canonical.astype(np.float16)):
        got = _run(vector, action)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
    ints = np.array([[0], [1], [-1], [0]])
    got, ref = _run(vector, ints), _run(vector, ints.astype(np.float32))
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


@pytest.mark.parametrize("bad", ["shape (3,)", "NaN", "string", "bool array", "ragged list"])
def test_refused_action_leaves_single_env_untouched(bad):
    good = np.array([0.25], np.float32)
    used, fresh = LaneKeepEnv(privileged_info=True), LaneKeepEnv(privileged_info=True)
    used.reset(seed=5)
    fresh.reset(seed=5)
    with pytest.raises(ValueError):
        used.step(BAD_SINGLE[bad])
    o_u, r_u, *_, i_u = used.step(good)
    o_f, r_f, *_, i_f = fresh.step(good)
    assert np.array_equal(o_u, o_f) and r_u == r_f and i_u["time"] == i_f["time"]
    assert np.array_equal(i_u["state"], i_f["state"])


@pytest.mark.parametrize("bad", ["shape (N-1, 1)", "NaN in car 2", "shape (N,)"])
def test_refused_action_leaves_vector_env_untouched(bad):
    good = np.full((N, 1), 0.25, np.float32)
    used, fresh = LaneKeepVectorEnv(N), LaneKeepVectorEnv(N)
    used.reset(seed=5)
    fresh.reset(seed=5)
    with pytest.raises(ValueError):
        used.step(BAD_VECTOR[bad])
    o_u, r_u, *_ = used.step(good)
    o_f, r_f, *_ = fresh.step(good)
    assert np.array_equal(o_u, o_f) and np.array_equal(r_u, r_f)
    assert np.array_equal(used.state, fresh.state)


BAD_SEEDS_SINGLE = {
    "-1": -1,
    "2**63": 2**63,
    "1.5": 1.5,
    "1.0 float": 1.0,
    "'1'": "1",
    "True": True,
    "numpy bool": np.bool_(False),
    "numpy int -1": np.int64(-1),
    "numpy float": np.float64(3.0),
    "[1, 2]": [1, 2],
    "[1]": [1],
    "dict": {"seed": 1},
}
BAD_SEEDS_VECTOR = {
    "N-1 seeds": list(range(N - 1)),
    "N+1 seeds": list(range(N + 1)),
    "negative in list": [1, -1, 2, 3],
    "bool in list": [1, 2, 3, True],
    "float in list": [1, 2, 3, 1.5],
    "None in list": [1, 2, None, 3],
    "too big in list": [0, 1, 2, 2**63],
    "int whose cars pass 2**63": 2**63 - N + 1,
    "-1": -1,
    "True": True,
    "string": "1234",
    "2-d array": np.arange(N).reshape(2, 2),
    "float array": np.arange(N, dtype=float),
    "set": set(range(N)),
}


@pytest.mark.parametrize("seed", BAD_SEEDS_SINGLE.values(), ids=BAD_SEEDS_SINGLE.keys())
def test_single_bad_seed_refused(single, seed):
    with pytest.raises(ValueError, match=r"seed must be None or an int in \[0, 2\*\*63\)"):
        single.reset(seed=seed)


@pytest.mark.parametrize("seed", BAD_SEEDS_VECTOR.values(), ids=BAD_SEEDS_VECTOR.keys())
def test_vector_bad_seed_refused(vector, seed):
    with pytest.raises(ValueError, match=rf"seed must be None.*exactly {N} ints"):
        vector.reset(seed=seed)


def test_good_seeds_equivalent(single, vector):
    ref = single.reset(seed=7)[0]
    for s in (np.int64(7), np.uint32(7), np.array(7)):
        assert np.array_equal(single.reset(seed=s)[0], ref)
    assert single.reset(seed=2**63 - 1)[0].shape == ref.shape
    obs_v, info = vector.reset(seed=[7, 8, 9, 10])
    assert np.array_equal(obs_v[0], ref)
    for s in ((7, 8, 9, 10), np.arange(7, 7 + N), range(7, 7 + N), 7, np.int32(7)):
        o, i = vector.reset(seed=s)
        assert np.array_equal(o, obs_v) and np.array_equal(i["seed"], info["seed"])
    _, info = vector.reset(seed=2**63 - N)
    assert info["seed"][-1] == 2**63 - 1
