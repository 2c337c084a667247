"""Threading policy (aerohandling.core.threads): parallel and serial kernels agree bit for bit,
use_parallel honours the environment, configure() keeps a user's own settings."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from aerohandling.core import threads
from aerohandling.core.config import ConfigError
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle import plant as pl

ENV_KEYS = ("NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY", "OMP_WAIT_POLICY",
            "NUMBA_CACHE_DIR", "NUMBA_NUM_THREADS", "AEROHANDLING_THREADS",
            "AEROHANDLING_THREADS_DEFAULTS", "AEROHANDLING_PARALLEL",
            "AEROHANDLING_PARALLEL_MIN_N", "XDG_CACHE_HOME")  # fmt: skip


@pytest.fixture(autouse=True)
def _fresh_policy():
    """use_parallel reads the environment once per process: again for every test."""
    threads.refresh()
    yield
    threads.refresh()


def _set(monkeypatch, name, value):
    monkeypatch.setenv(name, value)
    threads.refresh()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="one thread: no parallel kernel")
@pytest.mark.parametrize("tyres", ["linear", "magic_formula"])
def test_parallel_and_serial_kernels_give_bitwise_equal_states(tyres):
    n, steps = 37, 60
    rng = np.random.default_rng(5)
    u = np.zeros((steps, n, pl.N_U))
    u[:, :, pl.U_STEER] = 0.05 * rng.standard_normal((steps, n))
    u[:, :, pl.U_FY] = 300 * rng.standard_normal((steps, n))
    u[:, :, pl.U_MZ] = 150 * rng.standard_normal((steps, n))
    u[:, :, pl.U_ZF0] = 0.003 * rng.standard_normal((steps, n))
    plants = {}
    for parallel in (False, True):
        p = VehiclePlant(load_vehicle(), n, PlantOptions(tyre_model=tyres, parallel=parallel))
        assert p._parallel is parallel
        for k in range(steps):
            p.step(u[k])
        plants[parallel] = p
    assert np.array_equal(plants[False].x, plants[True].x)
    assert np.array_equal(plants[False].y, plants[True].y)
    assert np.abs(plants[False].x).max() > 0  # the inputs moved the cars


def test_use_parallel_default_threshold(monkeypatch):
    for k in ("AEROHANDLING_PARALLEL", "AEROHANDLING_PARALLEL_MIN_N"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    assert not threads.use_parallel(1)
    assert not threads.use_parallel(threads.DEFAULT_MIN_N - 1)
    assert threads.use_parallel(threads.DEFAULT_MIN_N)
    # a light kernel (the linear plant's exact ZOH) stays serial unless asked for
    assert not threads.use_parallel(100_000, light=True)
    # the plant's default follows it
    small = VehiclePlant(load_vehicle(), 3)
    assert small._parallel is False


def test_use_parallel_honours_the_environment(monkeypatch):
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 4)
    _set(monkeypatch, "AEROHANDLING_PARALLEL_MIN_N", "8")
    assert threads.use_parallel(8) and not threads.use_parallel(7)
    _set(monkeypatch, "AEROHANDLING_PARALLEL", "0")
    assert not threads.use_parallel(100_000)
    _set(monkeypatch, "AEROHANDLING_PARALLEL", "1")
    assert threads.use_parallel(2) and not threads.use_parallel(1)
    assert threads.use_parallel(2, light=True)
    monkeypatch.setenv("AEROHANDLING_PARALLEL", "0")  # read once: no effect until refresh()
    assert threads.use_parallel(2)
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 1)  # a user's NUMBA_NUM_THREADS=1
    threads.refresh()
    assert not threads.use_parallel(100_000)
    assert VehiclePlant(load_vehicle(), 300)._parallel is False


@pytest.mark.parametrize(
    ("name", "value"),
    [("AEROHANDLING_PARALLEL_MIN_N", "0"), ("AEROHANDLING_PARALLEL_MIN_N", "many"),
     ("AEROHANDLING_PARALLEL", "yes")],
)  # fmt: skip
def test_bad_override_names_the_variable_and_the_value(monkeypatch, name, value):
    monkeypatch.delenv("AEROHANDLING_PARALLEL", raising=False)
    monkeypatch.setenv(name, value)
    with pytest.raises(ConfigError, match=rf"{name}.*{value!r}"):
        threads.use_parallel(300)
    with pytest.raises(ValueError, match="n must be >= 1"):
        threads.use_parallel(0)


def _configure_in_child(env: dict[str, str]) -> dict:
    """configure() in a fresh interpreter with ``env`` (the rest of the environment cleared
    of the variables it reads): what it chose, and what numba and the environment say."""
    code = (
        "import json, os; from aerohandling.core import threads; c = threads.configure();"
        "import numba;"
        "print(json.dumps({'chosen': c, 'layer_env': os.environ.get('NUMBA_THREADING_LAYER'),"
        " 'prio': list(numba.config.THREADING_LAYER_PRIORITY),"
        " 'omp': os.environ.get('OMP_WAIT_POLICY'), 'cache': numba.config.CACHE_DIR,"
        " 'ours': os.environ.get('AEROHANDLING_THREADS_DEFAULTS')}))"
    )
    base = {k: v for k, v in os.environ.items() if k not in ENV_KEYS}
    res = subprocess.run([sys.executable, "-c", code], env={**base, **env},
                         capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(res.stdout)


def test_configure_sets_passive_openmp_first_and_keeps_user_choices(tmp_path):
    out = _configure_in_child({})
    assert out["prio"][0] == "omp" and out["omp"] == "PASSIVE"
    assert out["chosen"]["threading_layer"][1] == "aerohandling"
    # a worker inherits what the parent set: still the package's choice, not the user's
    again = _configure_in_child({"NUMBA_THREADING_LAYER_PRIORITY": "omp tbb workqueue",
                                 "OMP_WAIT_POLICY": "PASSIVE",
                                 "AEROHANDLING_THREADS_DEFAULTS": out["ours"]})  # fmt: skip
    assert again["chosen"]["omp_wait_policy"][1] == "aerohandling"
    user = _configure_in_child({"NUMBA_THREADING_LAYER": "workqueue",
                                "OMP_WAIT_POLICY": "ACTIVE",
                                "NUMBA_CACHE_DIR": str(tmp_path)})  # fmt: skip
    assert user["layer_env"] == "workqueue" and user["omp"] == "ACTIVE"
    assert user["cache"] == str(tmp_path)
    assert {v[1] for v in user["chosen"].values()} == {"user"}
    untouched = _configure_in_child({"AEROHANDLING_THREADS": "numba"})
    assert untouched["omp"] is None and untouched["prio"][0] == "tbb"


def test_kernels_cache_per_user_in_a_folder_per_source_version(tmp_path):
    code = (
        "import json; from aerohandling.core import threads; c = threads.configure();"
        "import numba; print(json.dumps([c['cache_dir'], numba.config.CACHE_DIR,"
        " threads.kernel_source_hash()]))"
    )
    base = {k: v for k, v in os.environ.items() if k not in ENV_KEYS}
    res = subprocess.run([sys.executable, "-c", code], env={**base, "XDG_CACHE_HOME":
                         str(tmp_path)}, capture_output=True, text=True, check=True)  # fmt: skip
    (chosen, source), cache, digest = json.loads(res.stdout)
    want = str(tmp_path / "aerohandling" / "numba" / digest)
    assert chosen == want and source == "aerohandling" and cache == want
    assert len(digest) == 16 and digest == threads.kernel_source_hash()


def test_source_hash_covers_the_files_kernels_call_into(tmp_path, monkeypatch):
    # a copy of the kernel folders: an edit to the plant (which the fused env kernels call)
    # or to a constant they read (scenarios) gives another cache folder
    import shutil

    root, pkg = threads._source_root()
    for f in (*threads._KERNEL_FOLDERS, "drivers", "evaluation", "identification"):
        shutil.copytree(root / f, tmp_path / f, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(pkg, tmp_path / "aerohandling", ignore=shutil.ignore_patterns(
        "__pycache__", "*.yaml", "*.csv*", "*.zip"))  # fmt: skip
    monkeypatch.setattr(threads, "_source_root", lambda: (tmp_path, tmp_path / "aerohandling"))
    before = threads.kernel_source_hash()
    assert before == threads.kernel_source_hash()
    for rel in ("vehicle/plant.py", "envs/scenarios.py", "drivers/learned.py"):
        f = tmp_path / rel
        text = f.read_text()
        f.write_text(text + "\n# edited\n")
        assert threads.kernel_source_hash() != before, rel
        f.write_text(text)
    assert threads.kernel_source_hash() == before
    # a file without kernels outside the kernel folders does not count
    mpc = tmp_path / "drivers" / "mpc.py"
    mpc.write_text(mpc.read_text() + "\n# edited\n")
    assert threads.kernel_source_hash() == before


def test_a_users_value_set_after_the_parent_configured_is_the_users():
    parent = _configure_in_child({})
    # the parent's record travels to the child; a value the user changed since is theirs
    child = _configure_in_child({"OMP_WAIT_POLICY": "ACTIVE",
                                 "AEROHANDLING_THREADS_DEFAULTS": parent["ours"]})  # fmt: skip
    assert child["omp"] == "ACTIVE" and child["chosen"]["omp_wait_policy"] == ["ACTIVE", "user"]
