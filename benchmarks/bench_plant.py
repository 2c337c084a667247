"""Plant throughput: one car and N = 1024 cars, with peers measured in the same run.

Prints medians over repeats. Targets (issue "Foundation"): one plant step (single track +
ride + steering, nonlinear tyres) <= 25 us for one car; >= 2 M vehicle-steps/s at N = 1024.
Peers: commonroad-vehicle-models' single-track model integrated with scipy odeint for 10 s
(domain.md quotes ~1.1 ms), and the raw numpy limit of a batched linear 20-state step.

Run: python benchmarks/bench_plant.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle


def _median_time(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def single_step_us(opts: PlantOptions, steps: int, repeats: int) -> float:
    plant = VehiclePlant(load_vehicle(), 1, opts)
    u = plant.zero_input()
    u[0, 0] = 0.01
    plant.step(u)

    def run():
        for _ in range(steps):
            plant.step(u)

    return _median_time(run, repeats) / steps * 1e6


def batched_rate(n: int, opts: PlantOptions, steps: int, repeats: int) -> float:
    plant = VehiclePlant(load_vehicle(), n, opts)
    u = plant.zero_input()
    u[:, 0] = 0.01
    plant.step(u)

    def run():
        for _ in range(steps):
            plant.step(u)

    return n * steps / _median_time(run, repeats)


def batched_with_wake(n: int, opts: PlantOptions, steps: int, repeats: int) -> float:
    """Batched plant fed every step by the streaming wake-fluctuation generator."""
    from aerohandling.aero_models.fluctuation import WakeFluctuationGenerator

    params = load_vehicle()
    plant = VehiclePlant(params, n, opts)
    wake = WakeFluctuationGenerator("baseline", 33.33, opts.dt, list(range(n)), pressures=False)
    a = params.aero
    qa = 0.5 * a.air_density.value * 33.33**2 * a.frontal_area.value
    qal = qa * a.length.value
    u = plant.zero_input()
    plant.step(u)

    def run():
        for _ in range(steps):
            c = wake.step().C
            u[:, 1] = qa * c[:, 0]
            u[:, 2] = qal * c[:, 1] + a.ref_point_x.value * u[:, 1]
            u[:, 3] = qal * c[:, 2] - a.ref_point_z.value * u[:, 1]
            plant.step(u)

    return n * steps / _median_time(run, repeats)


def numpy_linear_limit(n: int, steps: int, repeats: int) -> float:
    rng = np.random.default_rng(0)
    ad = np.eye(20) + 1e-3 * rng.standard_normal((20, 20))
    bd = rng.standard_normal((20, 9)) * 1e-3
    x = np.zeros((n, 20))
    u = np.zeros((n, 9))

    def run():
        nonlocal x
        for _ in range(steps):
            x = x @ ad.T + u @ bd.T

    return n * steps / _median_time(run, repeats)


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    r = args.repeats
    mf = PlantOptions()  # magic formula tyres, RK4, 2 sub-steps
    lin = PlantOptions(tyre_model="linear")  # exact ZOH of the linearised model
    rows = []
    s_mf = single_step_us(mf, 5000, r)
    s_lin = single_step_us(lin, 5000, r)
    rows.append(("one car, nonlinear (MF, RK4 x2), us/step", s_mf, "<= 25"))
    rows.append(("one car, linear (exact ZOH), us/step", s_lin, ""))
    b_mf = batched_rate(1024, mf, 100, r)
    b_lin = batched_rate(1024, lin, 300, r)
    rows.append(("N=1024 nonlinear (MF, RK4 x2), M vehicle-steps/s", b_mf / 1e6, ""))
    rows.append(("N=1024 linear (exact ZOH), M vehicle-steps/s", b_lin / 1e6, ">= 2"))
    b_wake = batched_with_wake(1024, lin, 300, r)
    rows.append(
        ("N=1024 linear + streaming wake generator, M vehicle-steps/s", b_wake / 1e6, ">= 2")
    )
    ref = numpy_linear_limit(1024, 300, r)
    rows.append(("numpy batched linear 20-state limit, M steps/s", ref / 1e6, "reference"))
    cr = commonroad_10s_ms(r)
    ours_10s = s_mf * 1000 / 1e3
    rows.append(("aerohandling 10 s (1000 steps, one car, nonlinear), ms", ours_10s, ""))
    if cr is not None:
        rows.append(("commonroad ST + odeint, 10 s, ms", cr, "peer"))
    print(f"{'figure':<56} {'value':>10}  target")
    for name, val, tgt in rows:
        print(f"{name:<56} {val:10.3f}  {tgt}")
    print(f"ratio linear ZOH batched / numpy limit: {b_lin / ref:.2f}")
    if cr is not None:
        print(
            f"ratio commonroad 10 s / aerohandling 10 s: {cr / ours_10s:.2f}x "
            "(ours carries roll, ride, steering and MF tyres; commonroad ST has 7 states)"
        )


if __name__ == "__main__":
    main()
