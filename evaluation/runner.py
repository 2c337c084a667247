"""Execute campaign runs: one run = one driver, one configuration, one scenario, one seed.

Backends: ``inline`` (this process), ``pool`` (a local process pool, nothing to start) and
``ray`` (a Ray cluster at ``address``, or a local Ray it starts). Each run is seeded and
independent, so every backend gives bit-identical metrics. Finished runs go to the store as
they arrive; runs already in the store are skipped (resume).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
from threadpoolctl import threadpool_limits

from aerohandling.core.files import atomic_write
from aerohandling.drivers.base import ReportsDiagnostics
from aerohandling.drivers.registry import build_driver
from aerohandling.drivers.rollout import rollout
from aerohandling.evaluation.metrics import (
    compute_metrics,
    get_metric,
    metric_source,
    registered_metric_names,
)

from .campaign import CampaignSpec, check_stored_files
from .store import ResultStore, RunKey, RunResult
from .traces import TRACE_CHANNELS, keeps_series, save_trace

BACKENDS = ("inline", "pool", "ray")
AERO_PSD_CHANNELS = ("M_z_aero", "M_x_aero")
AERO_PSD_SEGMENT_S = 10.0  # s: Welch segments of about 10 s resolve 0.1 Hz (St ~ 0.005)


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
    """The metrics a run of ``scenario_label`` computes: the campaign's ``metrics`` (default:
    every registered one, entry points included) of the scenario's kind, plus the metrics its
    verdicts name."""
    kind = "weave" if spec.scenarios[scenario_label].scenario == "weave" else "any"
    listed = registered_metric_names() if spec.metrics is None else list(spec.metrics)
    listed += [v.metric for v in spec.verdicts.values() if v.scenario == scenario_label]
    return [n for n in dict.fromkeys(listed) if get_metric(n).scenario == kind]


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
    metrics: dict[str, tuple[float, str]] = {}
    failed: dict[str, str] = {}
    for name in metric_names_for(spec, key.scenario):
        try:
            value = compute_metrics(rec.signals, rec.fs, [name])[name]
        except ValueError as err:  # e.g. a record too short for the method: NaN, not a crash
            value, failed[name] = float("nan"), str(err)
        metrics[name] = (value, get_metric(name).unit)
    extra: dict[str, Any] = {"driver_type": d.type, "scenario_type": sc.scenario}
    extra.update(spec.run_sources(key))  # files and plugins: path, name, sha256 / target
    sources = {n: src for n in metrics if (src := metric_source(n))}
    if sources:
        extra["metric_sources"] = sources
    if failed:
        extra["metric_errors"] = failed
    if isinstance(driver, ReportsDiagnostics):
        extra["driver_diagnostics"] = dict(driver.diagnostics())
    result = RunResult(key, metrics, rec.terminated, rec.steps, time.perf_counter() - t0, extra)
    trace = {c: rec.signals[c].astype(np.float32) for c in TRACE_CHANNELS} if keep_trace else None
    return RunOutput(result, trace, aero_psd(rec.signals, rec.fs))


def aero_psd_path(out_dir: Path, key: RunKey) -> Path:
    """``aero_psd/<scenario>__<configuration>__<driver>__<seed>.npz``."""
    cfg = quote(key.configuration, safe="")
    return out_dir / "aero_psd" / f"{key.scenario}__{cfg}__{key.driver}__{key.seed}.npz"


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
) -> dict[str, int]:
    """Run every run of ``spec`` that the store does not hold yet; returns counts. ``series``:
    which runs write their time series (``aerohandling.evaluation.traces``)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: allowed {list(BACKENDS)}")
    keys = spec.runs(code_version)
    done = store.done_keys(spec.name)
    check_stored_files(spec, store, code_version)  # a changed configuration file: refuse
    todo = [k for k in keys if k.as_tuple() not in done]
    first_seed = spec.seed_list[0]
    jobs = [(k, keeps_series(series, k, first_seed)) for k in todo]
    data = spec.model_dump()
    counts = {"total": len(keys), "skipped": len(keys) - len(todo), "ran": 0, "terminated": 0}
    bar = progress(len(todo), counts["skipped"]) if progress else None

    def finish(out: RunOutput) -> None:
        store.write_run(out.result)
        if out.trace is not None:
            save_trace(out_dir, out.result.key, out.trace)
        if out.aero_psd is not None:
            k, psd = out.result.key, out.aero_psd
            atomic_write(aero_psd_path(out_dir, k), lambda fh: np.savez(fh, **psd), binary=True)
        counts["ran"] += 1
        counts["terminated"] += int(out.result.terminated)
        if bar is not None:
            bar.update(1)

    try:
        if backend == "inline" or not jobs:
            for k, keep in jobs:
                finish(execute_run(data, k, keep))
        elif backend == "pool":
            _run_pool(data, jobs, finish, workers)
        else:
            _run_ray(data, jobs, finish, workers, ray_address)
    finally:
        if bar is not None:
            bar.close()
    return counts


def _run_pool(data, jobs, finish, workers: int | None) -> None:
    n = workers or min(len(jobs), os.cpu_count() or 1)
    # spawn: numba threads and torch do not survive fork reliably
    with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) as ex:
        pending = {ex.submit(execute_run, data, k, keep) for k, keep in jobs}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                finish(f.result())


def _run_ray(data, jobs, finish, workers: int | None, address: str | None) -> None:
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
        remote = ray.remote(num_cpus=1)(execute_run)
        pending = [remote.remote(data, k, keep) for k, keep in jobs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                finish(ray.get(ref))
    finally:
        if started:
            ray.shutdown()
