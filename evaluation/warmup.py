"""Compile (or load from the cache) every numba kernel a campaign uses, once, in this process.

Why: the kernels are compiled with ``cache=True``; a campaign's pool or Ray workers start
from the same files, so when the parent has compiled them first every worker only loads the
cache (tens of ms) instead of each compiling the same kernels at once (20-45 s each on a
fresh checkout, two workers fighting for two cores). ``run_campaign`` calls
:func:`compile_kernels` in the parent before it starts workers.

What it runs: for each scenario type of the campaign and each of its drivers, a few steps of
a single env (the campaign's env options, the first configuration) with the driver built as
the campaign builds it (``act_batch`` too where the driver has it); a batched core of 2 cars
and, where :func:`aerohandling.core.threads.use_parallel` would take the parallel kernels,
one of that many cars; the bare plant with linear and magic-formula tyres, serial and
parallel. Results are thrown away; nothing is written but numba's cache and a small record
of which kernels it left cached (``warmup.json`` in
``$XDG_CACHE_HOME/aerohandling/numba/<source hash>``, keyed by the CPU and thread setup), which
lets the next campaign with the same driver modules skip all this while every kernel is
still cached and current (:func:`cache_is_warm`).
"""

from __future__ import annotations

import importlib
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from aerohandling.core import threads
from aerohandling.core.files import atomic_write_text
from aerohandling.drivers.registry import build_driver
from aerohandling.drivers.rollout import rollout
from aerohandling.envs.info import public
from aerohandling.envs.lane_keep import LaneKeepCore, LaneKeepEnv
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle

from .campaign import CampaignSpec, load_campaign
from .store import RunKey

STEPS = 5  # control steps per warm-up run: enough to reach every kernel of a step
# the modules a built-in driver type's kernels live in (a custom type: always a full warm-up)
DRIVER_MODULES = {
    "mpc": "aerohandling.drivers.mpc",
    "two_point": "aerohandling.drivers.human",
    "crossover": "aerohandling.drivers.human",
    "learned": "aerohandling.drivers.learned",
    "open_loop": "aerohandling.drivers.registry",
}
MARKER = "warmup.json"  # what a full warm-up left cached (see _marker_path)


def _marker_path() -> Path:
    """Per user and per version of the kernel sources (read now: a test's XDG_CACHE_HOME)."""
    return threads.cache_dir() / threads.source_hash() / MARKER


last: dict[str, Any] = {}  # the last call's figures: seconds, compiled (any cache miss), kernels


def _dispatchers() -> list[Any]:
    """Every numba dispatcher defined in an aerohandling module loaded so far."""
    import sys

    from numba.core.registry import CPUDispatcher

    out = []
    for name, mod in list(sys.modules.items()):
        if not name.startswith("aerohandling") or mod is None:
            continue
        for obj in list(vars(mod).values()):
            if isinstance(obj, CPUDispatcher) and obj not in out:
                out.append(obj)
    return out


def _index_size(d: Any) -> int | None:
    """Entries in a kernel's current cache index (0: none or stale, as numba judges it by
    the source file's stamp); None for a kernel without a cache."""
    cache_file = getattr(getattr(d, "_cache", None), "_cache_file", None)
    if cache_file is None:
        return None
    return len(cache_file._load_index())


def _key(spec: CampaignSpec) -> str | None:
    mods = set()
    for d in spec.drivers.values():
        if d.type not in DRIVER_MODULES:
            return None
        mods.add(DRIVER_MODULES[d.type])
    root = Path(threads.__file__).resolve().parents[2]  # one entry per checkout / install
    # and per CPU and thread setup: a cache shared between machines (an NFS home) holds
    # kernels this CPU cannot load, and a warm-up with one thread compiled no parallel kernel
    import numba

    cpu = f"{platform.machine()} {numba.config.CPU_NAME or _cpu_name()}"
    setup = f"threads={numba.config.NUMBA_NUM_THREADS} min_n={threads.min_parallel_n()}"
    return f"{root}|{cpu}|{setup}|" + ",".join(sorted(mods))


def _cpu_name() -> str:
    """The host CPU and its features, as numba compiles for them."""
    try:
        import llvmlite.binding as ll
        from numba.core import codegen

        return f"{ll.get_host_cpu_name()} {codegen.get_host_cpu_features()}"
    except Exception:  # llvmlite/numba internals moved: the machine name stands in
        return platform.node()


def _cached_kernels() -> dict[str, list[str]]:
    """Loaded kernels by name: those with a current cache index and those without one
    (kernels only called from other kernels are compiled into them, never cached alone)."""
    out: dict[str, list[str]] = {"cached": [], "empty": []}
    for d in _dispatchers():
        size = _index_size(d)
        if size is not None:
            out["cached" if size else "empty"].append(f"{d.py_func.__module__}.{d.__name__}")
    return {k: sorted(v) for k, v in out.items()}


def _read_marker() -> dict[str, Any]:
    try:
        doc = json.loads(_marker_path().read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def cache_is_warm(spec: CampaignSpec) -> bool:
    """Whether every kernel ``spec`` uses is in numba's cache, current, as a full warm-up of
    the same driver modules left it (then workers load rather than compile: no warm-up
    needed). False when unsure: a custom driver type, a kernel added or changed since."""
    key = _key(spec)
    if key is None:
        return False
    seen = _read_marker().get(key)
    if not isinstance(seen, dict):
        return False
    try:
        # the driver modules and every module the full warm-up found kernels in (some are
        # only imported when a core or driver is built)
        names = {n.rsplit(".", 1)[0] for n in [*seen.get("cached", []), *seen.get("empty", [])]}
        for mod in sorted({"aerohandling.envs.lane_keep", *key.rsplit("|", 1)[1].split(","),
                           *names}):  # fmt: skip
            importlib.import_module(mod)
        now = _cached_kernels()
    except Exception:  # numba internals moved, a module that does not import: warm up
        return False
    return bool(now["cached"]) and now == seen


def _write_marker(spec: CampaignSpec) -> None:
    key = _key(spec)
    if key is None:
        return
    doc = _read_marker()
    doc[key] = _cached_kernels()
    try:
        _marker_path().parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(_marker_path(), json.dumps(doc, indent=1) + "\n")
    except OSError:  # a read-only home: the next campaign warms up again, nothing lost
        pass


def _misses() -> int:
    return sum(sum(d.stats.cache_misses.values()) for d in _dispatchers())


def _plants() -> None:
    params = load_vehicle()
    kinds = [False, True] if threads.num_threads() > 1 else [False]
    for tyres in ("linear", "magic_formula"):
        for parallel in kinds:  # two cars suffice to compile the parallel kernels
            opts = PlantOptions(tyre_model=tyres, parallel=parallel)
            plant = VehiclePlant(params, 2 if parallel else 1, opts)
            u = plant.zero_input()
            for _ in range(2):
                plant.step(u)


def _batched(cfg: Any, seed: int) -> None:
    """The N-car core the batched campaigns step: 2 cars, and the parallel size if any."""
    sizes = [2]
    n_par = max(2, threads.min_parallel_n())
    if n_par < 100_000 and threads.use_parallel(n_par):
        sizes.append(n_par)
    for n in sizes:
        core = LaneKeepCore(cfg, n)
        core.reset_cars(np.arange(n), np.arange(seed, seed + n))
        a = np.zeros((n, 1), dtype=np.float32)
        for _ in range(STEPS):
            core.step(a)


def _driver_batch(driver: Any, options: dict[str, Any], seed: int) -> None:
    """A driver's batch methods (the BatchDriver protocol), on two single envs."""
    if not (callable(getattr(driver, "reset_batch", None)) and callable(getattr(driver,
            "act_batch", None))):  # fmt: skip
        return
    envs = [LaneKeepEnv(**options) for _ in range(2)]
    pairs = [env.reset(seed=seed + i) for i, env in enumerate(envs)]
    obs = np.stack([o for o, _ in pairs]).astype(np.float32)
    infos = [i if driver.privileged else public(i) for _, i in pairs]
    driver.reset_batch(infos, [seed, seed + 1])
    for _ in range(STEPS):
        a = np.asarray(driver.act_batch(obs, infos), dtype=np.float32).reshape(2, 1)
        steps = [env.step(a[i]) for i, env in enumerate(envs)]
        obs = np.stack([s[0] for s in steps]).astype(np.float32)
        infos = [s[4] if driver.privileged else public(s[4]) for s in steps]


def compile_kernels(spec: CampaignSpec | str | Path | None = None) -> float:
    """Compile or load every numba kernel the campaign ``spec`` (a spec, a campaign file or a
    shipped name; default: the default campaign) uses, in the calling process.

    Returns the seconds it took: a compile on a fresh cache (20-60 s), a load from the cache
    otherwise. Where a full warm-up of the same driver modules already left every kernel
    cached and the sources have not changed since (:func:`cache_is_warm`), it only checks
    that. :data:`last` says which (``compiled``: whether any kernel was compiled rather than
    loaded; ``skipped``: only checked).
    """
    t0 = time.perf_counter()
    if not isinstance(spec, CampaignSpec):
        spec = load_campaign(spec)
    if cache_is_warm(spec):  # the kernels a full warm-up cached are all still current
        seconds = time.perf_counter() - t0
        last.clear()
        last.update(seconds=seconds, compiled=False, compiles=0, skipped=True,
                    kernels=len(_dispatchers()))  # fmt: skip
        return seconds
    seed = spec.seed_list[0]
    cfg = spec.configurations[0]
    done_drivers: set[tuple[str, str]] = set()
    done_cores: set[str] = set()
    misses0 = _misses()
    with threadpool_limits(limits=1, user_api="blas"):  # as the runner's workers run
        _plants()
        for label, sc in spec.scenarios.items():
            for drv in sc.drivers or list(spec.drivers):
                d = spec.drivers[drv]
                sig = repr((d.type, d.profile, d.path, sorted((d.options or {}).items())))
                if (sc.scenario, sig) in done_drivers:
                    continue
                done_drivers.add((sc.scenario, sig))
                key = RunKey(spec.name, cfg, drv, label, int(seed), "warmup")
                options = spec.env_options(key)
                driver = build_driver(d.type, d.profile, d.path, d.options, name=drv)
                env = LaneKeepEnv(**options)
                rollout(driver, int(seed), STEPS * env.config.dt, env=env)
                _driver_batch(driver, options, int(seed))  # reset_batch starts it afresh
                if sc.scenario not in done_cores:
                    done_cores.add(sc.scenario)
                    _batched(env.config, int(seed))
    _write_marker(spec)
    seconds = time.perf_counter() - t0
    misses = _misses() - misses0
    last.clear()
    last.update(seconds=seconds, compiled=misses > 0, compiles=misses, skipped=False,
                kernels=len(_dispatchers()))  # fmt: skip
    return seconds
