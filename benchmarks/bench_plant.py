"""Plant throughput: one car and N cars, threading layers against the serial kernel, idle and
loaded, and the numba compile time of a campaign (cold cache and warm).

Prints medians over repeats, every ratio against a reference measured in the same process.
Sections written to benchmarks/results/performance.json (``benchmarks/_results.py``):

- ``plant``: one car (MF tyres / linear), N = 1024 vehicle-steps/s with linear (exact ZOH) and
  MF (RK4) tyres, the parallel kernel under the policy ``aerohandling.core.threads`` picks and
  the serial kernel, idle and at load 4 (two busy loops beside it), with the ratio
  parallel / serial; the commonroad single-track + odeint peer for 10 s of one car.
- ``threading``: the sweep behind that policy: N = 64..1024, each threading layer / wait
  policy (omp with the default active wait, omp with OMP_WAIT_POLICY=PASSIVE, workqueue),
  parallel / serial ratio idle and loaded. Each variant runs in its own process (a threading
  layer is chosen once per process).
- ``compile``: ``aerohandling.evaluation.warmup.compile_kernels()`` for the default campaign
  in a fresh process with an empty numba cache (cold: compiles and writes the cache), again
  (warm: the cache is current, only checked) and with the warm-up marker removed (warm_full:
  every kernel loaded from the cache).

Run: python benchmarks/bench_plant.py [--repeats 7] [--skip-sweep] [--skip-compile]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

VARIANTS = {  # name: environment of the worker process
    "omp": {"NUMBA_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "", "AEROHANDLING_THREADS": "numba"},
    "omp_passive": {"NUMBA_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "PASSIVE"},
    "workqueue": {"NUMBA_THREADING_LAYER": "workqueue"},
}
SWEEP_N = (64, 128, 256, 512, 1024)


def _median_time(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def _plant(n: int, tyres: str, parallel: bool | None):
    from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle

    opts = PlantOptions(tyre_model="linear" if tyres == "linear" else "magic_formula")
    opts.parallel = parallel
    plant = VehiclePlant(load_vehicle(), n, opts)
    u = plant.zero_input()
    u[:, 0] = 0.01
    plant.step(u)  # compile / load from the cache
    return plant, u


def rates(n: int, tyres: str, repeats: int, budget_steps: int) -> dict[str, float]:
    """Vehicle-steps/s of the serial and the parallel kernel at ``n`` cars, interleaved
    repeat by repeat (the same load for both); ``budget_steps`` vehicle-steps per repeat."""
    steps = max(5, budget_steps // n)
    runs = {k: _plant(n, tyres, k == "parallel") for k in ("serial", "parallel")}
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for k, (plant, u) in runs.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                plant.step(u)
            times[k].append(time.perf_counter() - t0)
    out = {k: n * steps / float(np.median(v)) for k, v in times.items()}
    out["ratio"] = out["parallel"] / out["serial"]
    return out


def single_step_us(tyres: str, steps: int, repeats: int) -> float:
    plant, u = _plant(1, tyres, None)

    def run():
        for _ in range(steps):
            plant.step(u)

    return _median_time(run, repeats) / steps * 1e6


def commonroad_10s_ms(repeats: int) -> float | None:
    try:
        from scipy.integrate import odeint
        from vehiclemodels.init_st import init_st
        from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
        from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
    except ImportError:
        return None
    p = parameters_vehicle2()
    x0 = init_st([0, 0, 0.0, 33.3, 0, 0, 0])
    t = np.arange(0, 10.0, 0.01)

    def f(x, _t, u):
        return vehicle_dynamics_st(x, u, p)

    def run():
        odeint(f, x0, t, args=([0.01, 0.0],))

    return _median_time(run, repeats) * 1e3


@contextlib.contextmanager
def busy_loops(k: int):
    """``k`` busy processes beside the measurement (``yes > /dev/null``), ended after it."""
    procs = [subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) for _ in range(k)]
    try:
        time.sleep(1.0)  # let them take their cores
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _worker(ns: list[int], repeats: int) -> None:
    """In a process of one threading variant: serial and parallel rates, printed as JSON."""
    import numba

    out = {}
    for tyres, budget in (("linear", 300_000), ("mf", 100_000)):
        out[tyres] = {str(n): rates(n, tyres, repeats, budget) for n in ns}
    out["layer"] = numba.threading_layer()
    print(json.dumps(out))


def run_variant(variant: str, ns, repeats: int, env_extra: dict[str, str] | None = None) -> dict:
    env = {**os.environ, **VARIANTS.get(variant, {}), **(env_extra or {})}
    env.pop("AEROHANDLING_THREADS_DEFAULTS", None)  # what this process's configure() set
    env = {k: v for k, v in env.items() if v != ""}
    if variant == "policy":  # what aerohandling.core.threads.configure() picks by itself
        for k in ("NUMBA_THREADING_LAYER", "OMP_WAIT_POLICY", "AEROHANDLING_THREADS"):
            env.pop(k, None)
    cmd = [sys.executable, __file__, "--worker", ",".join(map(str, ns)), "--repeats", str(repeats)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"variant {variant} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def compile_times() -> dict[str, float]:
    """compile_kernels() for the default campaign in fresh processes, with an empty numba
    cache and warm-up marker: cold (compiles, writes the cache), warm (the marker says every
    kernel is cached: only checked, what a campaign's parent does then) and warm_full (the
    marker removed: every kernel loaded from the cache by a full warm-up run)."""
    code = "from aerohandling.evaluation.warmup import compile_kernels; print(compile_kernels())"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"), "XDG_CACHE_HOME": tmp}
        env.pop("AEROHANDLING_THREADS_DEFAULTS", None)
        for kind in ("cold", "warm", "warm_full"):
            if kind == "warm_full":
                (Path(tmp) / "aerohandling" / "numba" / "warmup.json").unlink(missing_ok=True)
            t0 = time.perf_counter()
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=False)  # fmt: skip
            if res.returncode != 0:
                raise RuntimeError(f"compile_kernels failed:\n{res.stderr[-2000:]}")
            out[f"{kind}_s"] = float(res.stdout.strip().splitlines()[-1])
            out[f"{kind}_process_s"] = time.perf_counter() - t0
    return out


def plant_section(r: int, load0, record: bool) -> None:
    """The plant section: the default policy (no layer forced), N = 1024, idle and at load 4."""
    from _results import record as write

    from aerohandling.core import threads

    plant: dict = {
        "single_mf_us": single_step_us("mf", 5000, r),
        "single_linear_us": single_step_us("linear", 5000, r),
        "policy": threads.describe(),
    }
    cr = commonroad_10s_ms(r)
    plant["commonroad_10s_ms"] = cr
    plant["ours_10s_ms"] = plant["single_mf_us"] * 1000 / 1e3
    for label, loops in (("idle", 0), ("load4", 2)):
        with busy_loops(loops):
            la = os.getloadavg()[0]
            res = run_variant("policy", [1024], r)
        for tyres in ("linear", "mf"):
            plant[f"{tyres}_{label}"] = {**res[tyres]["1024"], "load_average": la}
        plant["policy"]["threading_layer"] = res["layer"]  # what the worker's numba loaded
    print("\nN = 1024, M vehicle-steps/s (parallel under the default policy vs serial)")
    for key in ("linear_idle", "mf_idle", "linear_load4", "mf_load4"):
        f = plant[key]
        print(f"  {key:<13} parallel {f['parallel'] / 1e6:6.2f}  serial {f['serial'] / 1e6:6.2f}"
              f"  ratio {f['ratio']:.2f}  (load {f['load_average']:.1f})")  # fmt: skip
    print(f"one car: MF {plant['single_mf_us']:.2f} us/step, linear "
          f"{plant['single_linear_us']:.2f} us/step")  # fmt: skip
    if cr is not None:
        print(f"10 s of one car: ours {plant['ours_10s_ms']:.2f} ms, commonroad ST + odeint "
              f"{cr:.2f} ms ({cr / plant['ours_10s_ms']:.1f}x)")  # fmt: skip
    if record:
        write("plant", plant, load0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--skip-sweep", action="store_true", help="no threading-layer sweep")
    ap.add_argument("--skip-plant", action="store_true", help="no plant section")
    ap.add_argument("--skip-compile", action="store_true", help="no compile-time section")
    ap.add_argument("--no-record", action="store_true", help="print only, write no JSON")
    args = ap.parse_args()
    if args.worker:
        _worker([int(n) for n in args.worker.split(",")], args.repeats)
        return
    from _results import record

    r = args.repeats
    load0 = os.getloadavg()
    print(f"load average at start: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")

    if not args.skip_sweep:
        sweep: dict = {}
        for label, loops in (("idle", 0), ("load4", 2)):
            with busy_loops(loops):
                la = os.getloadavg()[0]
                for v in (*VARIANTS, "policy"):
                    sweep.setdefault(v, {})[label] = run_variant(v, SWEEP_N, max(3, r // 2))
                    sweep[v][label]["load_average"] = la
        print("\nparallel / serial ratio (>= 1: the parallel kernel wins)")
        print(f"{'variant':<12} {'load':<6} {'tyres':<7} " + " ".join(f"{n:>6}" for n in SWEEP_N))
        for v, by in sweep.items():
            for label, res in by.items():
                for tyres in ("linear", "mf"):
                    cells = " ".join(f"{res[tyres][str(n)]['ratio']:6.2f}" for n in SWEEP_N)
                    print(f"{v:<12} {label:<6} {tyres:<7} {cells}")
        if not args.no_record:
            record("threading", {"n": list(SWEEP_N), "variants": sweep}, load0)

    if not args.skip_plant:
        plant_section(r, load0, record=not args.no_record)

    if not args.skip_compile:
        load1 = os.getloadavg()
        comp = compile_times()
        print(f"\ncompile_kernels (default campaign): cold {comp['cold_s']:.1f} s, warm "
              f"{comp['warm_s']:.2f} s (checked), {comp['warm_full_s']:.1f} s (loaded); whole "
              f"process {comp['cold_process_s']:.1f} / {comp['warm_process_s']:.1f} / "
              f"{comp['warm_full_process_s']:.1f} s")  # fmt: skip
        if not args.no_record:
            record("compile", comp, load1)


if __name__ == "__main__":
    main()
