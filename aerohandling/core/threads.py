"""Numba threading and cache setup: which threading layer the parallel kernels use, when an
N-car kernel takes its parallel variant, and where compiled kernels are cached.

Why: numba's default OpenMP layer spin-waits after every parallel region, so on a loaded
machine each step's threads fight the other processes for the cores and the parallel kernel
falls to a fraction of the serial one (``benchmarks/bench_plant.py``, section ``threading``).
OpenMP with ``OMP_WAIT_POLICY=PASSIVE`` sleeps instead, and below a measured number of cars
the serial kernel is taken (a parallel launch costs more than it saves there).

:func:`configure` runs once at import of ``aerohandling.vehicle`` / ``aerohandling.aero_models``
(before any kernel is compiled or run); :func:`use_parallel` is what every batched kernel asks.
A user's own ``NUMBA_THREADING_LAYER`` (or ``_PRIORITY``), ``OMP_WAIT_POLICY``,
``NUMBA_NUM_THREADS`` and ``NUMBA_CACHE_DIR`` are kept as they are.
``AEROHANDLING_PARALLEL_MIN_N`` (an integer >= 1) moves the number of cars from which the
parallel kernel is taken; ``AEROHANDLING_PARALLEL`` (``0``/``1``) turns it off or on for every
N >= 2; ``AEROHANDLING_THREADS=numba`` leaves numba's own defaults untouched (the benchmark's
reference).

Imports no numerical module unless numba is already imported (the CLI's help stays light).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

# Measured (bench_plant.py, section threading; 2 cores, N = 64..1024, linear and MF tyres;
# parallel / serial): OpenMP with its default spin-wait 1.3-2.0x at load 0.9 but 0.1-0.6x
# beside two busy loops, and 0.02-0.6x at load 5-7; with OMP_WAIT_POLICY=PASSIVE 1.1-1.8x at
# load 0.9 and 0.97-4x loaded from N = 256 on (0.55-1.0x below); workqueue 0.5-1.2x at load
# 0.9 (and not safe for concurrent callers). Hence: OpenMP first (workqueue where it is
# missing), passive wait, serial below 256 cars.
LAYER_PRIORITY = "omp tbb workqueue"
DEFAULT_MIN_N = 256

ENV_MIN_N = "AEROHANDLING_PARALLEL_MIN_N"
ENV_PARALLEL = "AEROHANDLING_PARALLEL"
ENV_THREADS = "AEROHANDLING_THREADS"

_configured: dict[str, Any] | None = None


# the variables configure() set itself, with their values (JSON): a child process (pool
# worker) inherits them and must not take them for a user's choice; a value that differs from
# the recorded one is the user's (set in between, e.g. for one child process)
_OURS = "AEROHANDLING_THREADS_DEFAULTS"


def _ours() -> dict[str, str]:
    try:
        doc = json.loads(os.environ.get(_OURS, "") or "{}")
    except ValueError:
        return {}
    return doc if isinstance(doc, dict) else {}


def _user_set(name: str) -> bool:
    value = os.environ.get(name, "")
    return bool(value.strip()) and _ours().get(name) != value


def _set_ours(name: str, value: str) -> None:
    os.environ[name] = value
    os.environ[_OURS] = json.dumps({**_ours(), name: value}, sort_keys=True)


def cache_dir() -> Path:
    """The per-user numba cache root: ``$XDG_CACHE_HOME/aerohandling/numba`` (default
    ``~/.cache/aerohandling/numba``); kernels go to ``<root>/<source_hash()>``."""
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or str(Path.home() / ".cache")
    return Path(base) / "aerohandling" / "numba"


# the package folders kernels take functions and constants from (every layer a kernel may
# call into); any other source file counts when it defines a kernel itself
_KERNEL_FOLDERS = ("vehicle", "aero_models", "envs")


def _source_root() -> tuple[Path, Path]:
    """(the folder holding the mapped package folders, the aerohandling/ folder): the
    checkout's top level in an editable install, aerohandling/ itself in a wheel."""
    pkg = Path(__file__).resolve().parent.parent
    for root in (pkg, pkg.parent):
        if (root / "vehicle").is_dir():
            return root, pkg
    return pkg, pkg


def kernel_source_hash() -> str:
    """sha256 (16 hex digits) of the sources compiled kernels are built from: every file of
    the vehicle, aero-model and env folders and of ``aerohandling/core``, and every other
    package file that defines a kernel. Numba checks a cached kernel only against its own
    file's time stamp, so a kernel that calls into another file (the fused env step calls the
    plant's) would keep stale code after that file changed; a cache dir per source version
    cannot."""
    root, pkg = _source_root()
    h = hashlib.sha256()
    folders = [root / f for f in _KERNEL_FOLDERS] + [pkg / "core"]
    others = [root / f for f in ("drivers", "evaluation", "identification")] + [pkg]
    files: set[Path] = set()
    for f in folders:
        files.update(f.rglob("*.py"))
    for f in others:
        for py in f.rglob("*.py"):
            if py not in files and "njit" in py.read_text(encoding="utf-8", errors="replace"):
                files.add(py)
    for py in sorted(files):
        h.update(str(py.relative_to(root)).encode())
        h.update(b"\0")
        h.update(py.read_bytes())
    return h.hexdigest()[:16]


_source_hash: str | None = None


def source_hash() -> str:
    """:func:`kernel_source_hash` of this process's sources, computed once (about 5 ms of
    file reading): :func:`configure` names the cache folder after it, the warm-up record
    lives beside it."""
    global _source_hash
    if _source_hash is None:
        _source_hash = kernel_source_hash()
    return _source_hash


def configure() -> dict[str, Any]:
    """Set the threading layer, OpenMP wait policy and cache dir (once per process; later
    calls return what the first one set). Returns what was chosen and who chose it."""
    global _configured
    if _configured is not None:
        return _configured
    chosen: dict[str, Any] = {}
    if os.environ.get(ENV_THREADS, "").strip() == "numba":  # numba's own defaults, untouched
        _configured = {k: ("numba default", "user") for k in ("threading_layer",
                       "omp_wait_policy", "cache_dir")}  # fmt: skip
        return _configured
    if _user_set("NUMBA_THREADING_LAYER") or _user_set("NUMBA_THREADING_LAYER_PRIORITY"):
        layer = os.environ.get("NUMBA_THREADING_LAYER", "").strip() or "default"
        prio = os.environ.get("NUMBA_THREADING_LAYER_PRIORITY", "").strip()
        chosen["threading_layer"] = (layer + (f" ({prio})" if prio else ""), "user")
    else:
        _set_ours("NUMBA_THREADING_LAYER_PRIORITY", LAYER_PRIORITY)
        chosen["threading_layer"] = (f"default ({LAYER_PRIORITY})", "aerohandling")
    if _user_set("OMP_WAIT_POLICY"):
        chosen["omp_wait_policy"] = (os.environ["OMP_WAIT_POLICY"].strip(), "user")
    else:
        # process-wide: numba's OpenMP layer and any other OpenMP runtime loaded later (torch,
        # BLAS) read it; sleeping rather than spinning is what a shared machine wants of all
        _set_ours("OMP_WAIT_POLICY", "PASSIVE")
        chosen["omp_wait_policy"] = ("PASSIVE", "aerohandling")
    if _user_set("NUMBA_CACHE_DIR"):
        chosen["cache_dir"] = (os.environ["NUMBA_CACHE_DIR"].strip(), "user")
    else:
        d = cache_dir() / source_hash()
        _set_ours("NUMBA_CACHE_DIR", str(d))
        chosen["cache_dir"] = (str(d), "aerohandling")
    if "numba" in sys.modules:  # imported before us: numba read its config already
        import numba

        if chosen["threading_layer"][1] == "aerohandling":  # read at the first parallel launch
            numba.config.THREADING_LAYER_PRIORITY = LAYER_PRIORITY.split()
        if chosen["cache_dir"][1] == "aerohandling":
            numba.config.CACHE_DIR = chosen["cache_dir"][0]  # read when a kernel is decorated
    _configured = chosen
    return chosen


def _parse_min_n(parallel: str | None, min_n: str | None) -> int:
    from .config import ConfigError

    raw = (parallel or "").strip()
    if raw:
        if raw not in ("0", "1"):
            raise ConfigError(
                f"environment variable {ENV_PARALLEL} must be 0 (never parallel) or 1 "
                f"(parallel from 2 cars), got {raw!r}"
            )
        return 2 if raw == "1" else sys.maxsize
    raw = (min_n or "").strip()
    if not raw:
        return DEFAULT_MIN_N
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        raise ConfigError(f"environment variable {ENV_MIN_N} must be an integer >= 1, got {raw!r}")
    return value


def min_parallel_n() -> int:
    """The number of cars from which a batched kernel takes its parallel variant (read from
    the environment now)."""
    return _parse_min_n(os.environ.get(ENV_PARALLEL), os.environ.get(ENV_MIN_N))


_policy: tuple[int, int, bool] | None = None  # (min_parallel_n, num_threads, forced) on first use


def refresh() -> None:
    """Read the environment again (use_parallel reads it once per process: it runs on every
    batched step, and an environment lookup costs more than the decision)."""
    global _policy
    _policy = None


def num_threads() -> int:
    """Threads a parallel kernel would use (NUMBA_NUM_THREADS, default: the usable cores)."""
    numba = sys.modules.get("numba")
    if numba is not None:
        return int(numba.config.NUMBA_NUM_THREADS)
    raw = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if raw.isdigit():
        return int(raw)
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def use_parallel(n: int, light: bool = False) -> bool:
    """Whether an ``n``-car kernel should take its parallel variant on this machine now:
    more than one thread available and ``n`` at least :func:`min_parallel_n` (both read on
    the first call; :func:`refresh` reads them again). ``light``: a kernel of a few tens of ns
    per car (the exact-ZOH linear plant), parallel only where ``AEROHANDLING_PARALLEL=1``
    asks for it: measured at N = 64-1024 (``bench_plant.py``), its parallel variant ran at
    0.6-0.87x the serial one idle and 0.45-0.87x beside two busy loops, while the MF plant's
    gained 1.9-2.1x idle and 1.0-1.7x loaded."""
    global _policy
    if n < 1:
        raise ValueError(f"number of cars n must be >= 1, got {n}")
    if _policy is None:
        forced = os.environ.get(ENV_PARALLEL, "").strip() == "1"
        _policy = (min_parallel_n(), num_threads(), forced)
    if light and not _policy[2]:
        return False
    return n >= _policy[0] and _policy[1] > 1


def describe() -> dict[str, Any]:
    """The active policy, for benchmark records and bug reports."""
    c = configure()
    layer = c["threading_layer"][0]
    if "numba" in sys.modules:
        from numba.np.ufunc import parallel

        if parallel._is_initialized:  # the layer numba actually loaded
            layer = parallel._threading_layer
    return {
        "threading_layer": layer,
        "omp_wait_policy": c["omp_wait_policy"][0],
        "cache_dir": c["cache_dir"][0],
        "min_parallel_n": min_parallel_n(),
        "num_threads": num_threads(),
    }
