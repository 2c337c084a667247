"""Execute campaign runs: one run = one driver, one configuration, one scenario, one seed.

Runs execute as batches: the runs of one scenario and one driver (its seeds x
configurations) drive together through :func:`~aerohandling.drivers.rollout.rollout_batch`,
each car bit for bit the run it would be alone (:func:`execute_run`), split so that the
workers stay busy and no batch holds more than :data:`MAX_BATCH` cars (:func:`plan_batches`).
Backends: ``inline`` (this process), ``pool`` (a local process pool, nothing to start) and
``ray`` (a Ray cluster at ``address``, or a local Ray it starts) distribute the batches. Each
run is seeded and independent, so every backend and every batching gives bit-identical
metrics. Finished runs go to the store one by one as their batch arrives; runs already in
the store are skipped (resume: a batch whose runs are partly stored runs only the missing
ones); an interrupted batch stores none of its runs.

A run's files (time series, aero spectra) are written before its row commits, so a kill
never leaves a stored run without them; a resume runs again the stored runs whose files are
missing (an older version, a deleted file) and writes only the files.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from aerohandling.core.files import atomic_write
from aerohandling.drivers.base import PerCarDriver, ReportsDiagnostics
from aerohandling.drivers.registry import build_batch_driver, build_driver
from aerohandling.drivers.rollout import Rollout, rollout, rollout_batch
from aerohandling.evaluation.metrics import (
    compute_metrics,
    get_metric,
    metric_source,
)

from .campaign import CampaignSpec, check_one_campaign, check_stored_files
from .store import KEY_FIELDS, ResultStore, RunKey, RunResult, StoreError
from .traces import TRACE_CHANNELS, keeps_series, out_path, run_file_name, save_trace, trace_path

BACKENDS = ("inline", "pool", "ray")
AERO_PSD_CHANNELS = ("M_z_aero", "M_x_aero")
AERO_PSD_SEGMENT_S = 10.0  # s: Welch segments of about 10 s resolve 0.1 Hz (St ~ 0.005)
#: most cars in one batch (memory: a 60 s run records ~1 MB per car)
MAX_BATCH = 32
#: batches per worker that a campaign is split into at least (so no worker idles at the end)
BATCHES_PER_WORKER = 4
#: a kernel warm-up longer than this (s) was a compile, not a load from the numba cache (when
#: the warm-up does not say itself)
COMPILE_NOTE_S = 2.0
Job = tuple[RunKey, bool]  # a run and whether it writes its time series


@dataclass(frozen=True)
class RunOutput:
    result: RunResult
    trace: dict[str, np.ndarray] | None
    aero_psd: dict[str, np.ndarray] | None = None


def aero_psd(signals: dict[str, np.ndarray], fs: float) -> dict[str, np.ndarray]:
    """Welch PSD ((N m)^2/Hz, one-sided, Hann, 50 % overlap) of the aero yawing and rolling
    moments of one run, with ``f`` (Hz) and ``segments`` (how many Welch segments): every run
    keeps this, so the report can average spectra over seeds (one run's is too noisy)."""
    from scipy.signal import welch

    n = int(signals[AERO_PSD_CHANNELS[0]].size)
    nper = min(n, 2 ** int(np.round(np.log2(max(AERO_PSD_SEGMENT_S * fs, 16)))))
    out: dict[str, np.ndarray] = {}
    for ch in AERO_PSD_CHANNELS:
        f, p = welch(np.asarray(signals[ch], float), fs=fs, nperseg=nper)
        out[ch] = p
    out["f"] = f
    out["segments"] = np.array(1 + max(0, (n - nper) // (nper // 2)))
    return out


def metric_names_for(spec: CampaignSpec, scenario_label: str) -> list[str]:
    """The metrics a run of ``scenario_label`` computes (:meth:`CampaignSpec.metric_names`)."""
    return spec.metric_names(scenario_label)


def execute_run(spec_data: dict[str, Any], key: RunKey, keep_trace: bool) -> RunOutput:
    """Run one campaign run (in any process): drive, then compute the metrics.

    BLAS is held to one thread: the matrices here are small, and threaded BLAS on a loaded
    machine gives millisecond outliers in the MPC (measured: p99 8-16 ms).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _execute_run(spec_data, key, keep_trace)


def _execute_run(spec_data: dict[str, Any], key: RunKey, keep_trace: bool) -> RunOutput:
    spec = CampaignSpec.model_validate(spec_data)
    t0 = time.perf_counter()
    d = spec.drivers[key.driver]
    driver = build_driver(d.type, d.profile, d.path, d.options, name=key.driver)
    sc = spec.scenarios[key.scenario]
    rec = rollout(driver, key.seed, sc.duration, **spec.env_options(key))
    diag = dict(driver.diagnostics()) if isinstance(driver, ReportsDiagnostics) else None
    return _run_output(spec, key, keep_trace, rec, diag, t0)


class BatchRunError(Exception):
    """A run of a batch failed: ``original`` is its error, ``outputs`` the batch's other runs
    (each run alone), to be stored before ``original`` is raised."""

    def __init__(self, original: BaseException, outputs: list[RunOutput]) -> None:
        super().__init__(str(original))
        self.original, self.outputs = original, outputs

    def __reduce__(self):  # pickled back from a pool worker with both parts
        return (BatchRunError, (self.original, self.outputs))


def execute_batch(spec_data: dict[str, Any], jobs: list[Job]) -> list[RunOutput]:
    """Run a batch of campaign runs (in any process): runs of one scenario and one driver,
    driven together, each output equal to :func:`execute_run` of its key. BLAS is held to one
    thread, as there. When the batch fails, its runs go again one by one, so that one run's
    fault costs no other run: the good ones come back in a :class:`BatchRunError` with the
    failing run's own error (or, when every run succeeds alone, as the result)."""
    with threadpool_limits(limits=1, user_api="blas"):
        try:
            return _execute_batch(spec_data, jobs)
        except Exception:
            if len(jobs) == 1:
                raise
        outs: list[RunOutput] = []
        first: Exception | None = None
        for key, keep in jobs:
            try:
                outs.append(_execute_run(spec_data, key, keep))
            except Exception as err:
                first = first or err
        if first is not None:
            raise BatchRunError(first, outs)
        return outs


def _finish_batch(get: Callable[[], list[RunOutput]], finish: Callable[[RunOutput], Any]) -> None:
    """Store the outputs ``get`` returns; of a failed batch, its good runs, then its error."""
    try:
        outs = get()
    except BatchRunError as err:
        for out in err.outputs:
            finish(out)
        raise err.original from None
    except Exception as err:  # Ray wraps a task's error: its cause is ours
        cause = getattr(err, "cause", None)
        if not isinstance(cause, BatchRunError):
            raise
        for out in cause.outputs:
            finish(out)
        raise cause.original from None
    for out in outs:
        finish(out)


def _execute_batch(spec_data: dict[str, Any], jobs: list[Job]) -> list[RunOutput]:
    spec = CampaignSpec.model_validate(spec_data)
    t0 = time.perf_counter()
    first = jobs[0][0]
    mixed = [k for k, _ in jobs if (k.scenario, k.driver) != (first.scenario, first.driver)]
    if mixed:
        raise ValueError(
            f"a batch runs one scenario and one driver ({first.scenario}/{first.driver}), got "
            f"{mixed[0].scenario}/{mixed[0].driver}"
        )
    d = spec.drivers[first.driver]
    drv = build_batch_driver(d.type, len(jobs), d.profile, d.path, d.options, name=first.driver)
    sc = spec.scenarios[first.scenario]
    recs = rollout_batch(drv, [k.seed for k, _ in jobs], sc.duration,
                         [spec.env_options(k) for k, _ in jobs])  # fmt: skip
    share = (time.perf_counter() - t0) / len(jobs)  # each run's part of the batch's drive
    outs = []
    for i, ((key, keep), rec) in enumerate(zip(jobs, recs, strict=True)):
        outs.append(_run_output(spec, key, keep, rec, _car_diagnostics(drv, i),
                                time.perf_counter() - share))  # fmt: skip
    return outs


def execute_runs(spec_data: dict[str, Any], jobs: list[Job]) -> list[RunOutput]:
    """The runs of ``jobs`` one by one through :func:`execute_run` (the per-run path,
    ``max_batch=0``: each run in its own ``LaneKeepEnv``)."""
    return [execute_run(spec_data, key, keep) for key, keep in jobs]


def _car_diagnostics(drv: Any, car: int) -> dict[str, float] | None:
    """Run-time figures of car ``car``'s driver: per car for a per-car batch (or a batch
    driver with ``car_diagnostics``), the batch driver's own otherwise."""
    if isinstance(drv, PerCarDriver) or callable(getattr(drv, "car_diagnostics", None)):
        diag = drv.car_diagnostics(car)
        return None if diag is None else dict(diag)
    return dict(drv.diagnostics()) if isinstance(drv, ReportsDiagnostics) else None


def _run_output(spec: CampaignSpec, key: RunKey, keep_trace: bool, rec: Rollout,
                diagnostics: dict[str, float] | None, t0: float) -> RunOutput:  # fmt: skip
    """Metrics, the stored row and the files of one driven run (``t0``: when it began)."""
    d, sc = spec.drivers[key.driver], spec.scenarios[key.scenario]
    metrics: dict[str, tuple[float, str]] = {}
    failed: dict[str, str] = {}
    for name in metric_names_for(spec, key.scenario):
        try:
            value = compute_metrics(rec.signals, rec.fs, [name])[name]
        except ValueError as err:  # e.g. a record too short for the method: NaN, not a crash
            value, failed[name] = float("nan"), str(err)
        metrics[name] = (value, get_metric(name).unit)
    # "trace": whether the run writes its time series (a resume regenerates a missing one)
    extra: dict[str, Any] = {"driver_type": d.type, "scenario_type": sc.scenario,
                             "trace": bool(keep_trace)}  # fmt: skip
    extra.update(spec.run_sources(key))  # files and plugins: path, name, sha256 / target
    sources = {n: src for n in metrics if (src := metric_source(n))}
    if sources:
        extra["metric_sources"] = sources
    if failed:
        extra["metric_errors"] = failed
    if diagnostics is not None:
        extra["driver_diagnostics"] = diagnostics
    result = RunResult(key, metrics, rec.terminated, rec.steps, time.perf_counter() - t0, extra)
    trace = {c: rec.signals[c].astype(np.float32) for c in TRACE_CHANNELS} if keep_trace else None
    return RunOutput(result, trace, aero_psd(rec.signals, rec.fs))


#: relative cost per simulated second of a driver type (for ordering batches only)
_COST = {"mpc": 2.5, "learned": 2.0, "two_point": 1.2, "crossover": 1.2, "open_loop": 1.0}


def plan_batches(
    spec: CampaignSpec, jobs: list[Job], workers: int = 1, max_batch: int = MAX_BATCH
) -> list[list[Job]]:
    """The batches ``jobs`` run as: grouped by (scenario, driver), each group split into
    near-equal parts of at most ``max_batch`` cars and at most ceil(len(jobs) /
    (BATCHES_PER_WORKER x workers)) (so ``workers`` processes share the work to the end);
    costliest first (driver type x duration x cars), in campaign order otherwise."""
    if int(max_batch) < 1:
        raise ValueError(f"max_batch must be >= 1, got {max_batch}")
    groups: dict[tuple[str, str], list[Job]] = {}
    for job in jobs:
        groups.setdefault((job[0].scenario, job[0].driver), []).append(job)
    share = math.ceil(len(jobs) / (BATCHES_PER_WORKER * max(1, workers)))
    size = max(1, min(int(max_batch), share))
    batches: list[tuple[float, int, list[Job]]] = []
    for (scenario, driver), group in groups.items():
        parts = math.ceil(len(group) / size)
        bounds = [round(i * len(group) / parts) for i in range(parts + 1)]
        unit = _COST.get(spec.drivers[driver].type, 2.0) * spec.scenarios[scenario].duration
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            batches.append((unit * (b - a), len(batches), group[a:b]))
    batches.sort(key=lambda c: (-c[0], c[1]))
    return [b for _, _, b in batches]


def compile_kernels(spec: CampaignSpec) -> tuple[float, bool] | None:
    """Compile (or load from the numba cache) every kernel the campaign uses, in this
    process, before workers start (so they load them instead of compiling them all at
    once): (seconds it took, whether anything compiled), or None where
    ``aerohandling.evaluation.warmup`` is absent."""
    try:
        from aerohandling.evaluation import warmup
    except ImportError:
        return None
    seconds = float(warmup.compile_kernels(spec))
    compiled = getattr(warmup, "last", {}).get("compiled")
    return seconds, bool(seconds > COMPILE_NOTE_S if compiled is None else compiled)


def aero_psd_path(out_dir: Path, key: RunKey) -> Path:
    """``aero_psd/<scenario>__<configuration>__<driver>__<seed>.npz``."""
    return out_path(out_dir, "aero_psd", run_file_name(key, seed_prefix=""))


def _write_files(out_dir: Path, out: RunOutput) -> None:
    """The run's time series and aero spectra; StoreError naming the file when the disk is
    full or the folder cannot be written (nothing of the run is stored then)."""
    key = out.result.key
    path = trace_path(out_dir, key)
    try:
        if out.trace is not None:
            save_trace(out_dir, key, out.trace)
        if out.aero_psd is not None:
            psd = out.aero_psd
            path = aero_psd_path(out_dir, key)
            atomic_write(path, lambda fh: np.savez(fh, **psd), binary=True)
    except OSError as err:
        raise StoreError(
            f"{err.filename or path}: cannot write ({err.strerror or err}) the files of run "
            f"{key.scenario}/{key.configuration}/{key.driver}/seed {key.seed}; the runs stored "
            "before are kept: fix it and rerun the same command to resume"
        ) from None


def _intact(path: Path) -> bool:
    """Whether ``path`` is an .npz whose zip directory reads (a truncated or overwritten file
    is regenerated like a missing one; the directory is at the end, so this reads little)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            return bool(z.namelist())
    except (OSError, zipfile.BadZipFile, ValueError, EOFError):
        return False


def missing_files(
    spec: CampaignSpec, store: ResultStore, out_dir: Path, code_version: str, series: str
) -> dict[tuple, tuple[RunKey, bool]]:
    """Stored runs of ``spec`` whose files are gone: key tuple -> (key, whether the trace is
    missing). A run's trace is expected when its row says it wrote one (older rows: when
    ``series`` would keep it now); its aero spectra always."""
    keys = {k.as_tuple(): k for k in spec.runs(code_version)}
    first_seed = spec.seed_list[0]
    out: dict[tuple, tuple[RunKey, bool]] = {}
    for row in store.runs(spec.name):
        key = keys.get(tuple(row[f] for f in KEY_FIELDS))
        if key is None or row["status"] != "done":
            continue
        wrote = json.loads(row["extra"] or "{}").get("trace")
        want_trace = keeps_series(series, key, first_seed) if wrote is None else bool(wrote)
        no_trace = want_trace and not _intact(trace_path(out_dir, key))
        if no_trace or not _intact(aero_psd_path(out_dir, key)):
            out[key.as_tuple()] = (key, no_trace)
    return out


def run_campaign(
    spec: CampaignSpec,
    store: ResultStore,
    out_dir: Path,
    code_version: str,
    backend: str = "pool",
    workers: int | None = None,
    ray_address: str | None = None,
    progress: Callable[[int, int], Any] | None = None,
    series: str = "all",
    max_batch: int = MAX_BATCH,
    compiled: Callable[[float, bool], Any] | None = None,
) -> dict[str, int]:
    """Run every run of ``spec`` that the store does not hold yet; returns counts. ``series``:
    which runs write their time series (``aerohandling.evaluation.traces``); ``max_batch``:
    most cars per batch (:func:`plan_batches`; 0: no batches, every run through
    :func:`execute_run` as before batching); ``compiled``: called with the seconds the kernel
    warm-up took in this process before pool or Ray workers start and whether it compiled."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: allowed {list(BACKENDS)}")
    keys = spec.runs(code_version)
    done = store.done_keys(spec.name)
    check_one_campaign(spec, store)  # another campaign's outputs would be replaced
    check_stored_files(spec, store, code_version)  # a changed configuration file: refuse
    todo = [k for k in keys if k.as_tuple() not in done]
    first_seed = spec.seed_list[0]
    jobs = [(k, keeps_series(series, k, first_seed)) for k in todo]
    regen = missing_files(spec, store, out_dir, code_version, series)
    jobs += [(k, no_trace) for k, no_trace in regen.values()]
    data = spec.model_dump()
    counts = {"total": len(keys), "skipped": len(keys) - len(todo), "ran": 0, "terminated": 0,
              "regenerated": 0}  # fmt: skip
    bar = progress(len(jobs), counts["skipped"]) if progress else None

    def finish(out: RunOutput) -> None:
        _write_files(out_dir, out)  # before the row: a kill after the commit loses nothing
        if out.result.key.as_tuple() in regen:  # stored already: only its files were missing
            counts["regenerated"] += 1
            if bar is not None:
                bar.update(1)
            return
        store.write_run(out.result)
        counts["ran"] += 1
        counts["terminated"] += int(out.result.terminated)
        if bar is not None:
            bar.update(1)

    n_workers = 1 if backend == "inline" else workers or min(len(jobs), os.cpu_count() or 1)
    if max_batch == 0:
        batches, execute = [[job] for job in jobs], execute_runs
    else:
        batches, execute = plan_batches(spec, jobs, n_workers, max_batch), execute_batch
    try:
        if backend == "inline" or not jobs:
            for batch in batches:
                _finish_batch(lambda b=batch: execute(data, b), finish)
        else:
            warm = compile_kernels(spec)  # once here: workers then load, not compile
            if warm is not None and compiled is not None:
                compiled(*warm)
            if backend == "pool":
                _run_pool(execute, data, batches, finish, n_workers)
            else:
                _run_ray(execute, data, batches, finish, workers, ray_address)
    finally:
        if bar is not None:
            bar.close()
    return counts


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored in the block (an ignored signal stays ignored across exec, so workers
    spawned here start ignoring it before their first import); a no-op off the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _run_pool(execute, data, batches, finish, workers: int) -> None:
    n = min(workers, len(batches))
    # spawn: numba threads and torch do not survive fork reliably
    # workers ignore Ctrl-C (it reaches the whole process group): the parent alone stops,
    # cancels the queued runs and reports once; a worker's unfinished run is not stored
    with ProcessPoolExecutor(
        max_workers=n, mp_context=get_context("spawn"), initializer=_ignore_sigint
    ) as ex:
        with _sigint_ignored():  # submit spawns the workers: they start ignoring it
            pending = {ex.submit(execute, data, batch) for batch in batches}
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    _finish_batch(f.result, finish)
        except BaseException:  # a full disk, Ctrl-C: do not wait for the queued runs
            for f in pending:
                f.cancel()
            # nor for the running batches (their runs would not be stored): stop the workers,
            # which write nothing themselves
            ex.shutdown(wait=False, cancel_futures=True)
            procs = getattr(ex, "_processes", None) or {}
            for proc in list(procs.values()):
                with contextlib.suppress(Exception):
                    proc.terminate()
            raise


def _run_ray(execute, data, batches, finish, workers: int | None, address: str | None) -> None:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'aerohandling[ray]'") from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:
            kwargs["address"] = address
        else:
            kwargs["num_cpus"] = workers or os.cpu_count() or 1
        ray.init(**kwargs)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(execute)
        pending = [remote.remote(data, batch) for batch in batches]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                _finish_batch(lambda r=ref: ray.get(r), finish)
    finally:
        if started:
            ray.shutdown()
