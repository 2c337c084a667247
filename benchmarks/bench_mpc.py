"""MPC controller step and solve time, 40-step horizon; CasADi + IPOPT on the same problem.

Controller step (first table): the whole ``MPCDriver.act`` (measurements, observer, preview,
delay, QP, human-like chain) on the default campaign's env (``LaneKeepEnv``, privileged info,
120 km/h, road class A) on its straight, and on the lane change and the oval. The env is run
once per scenario with the default driver and its (observation, info) stream replayed, in
alternating repeats, into the default driver (QP shortcut, steady-state Kalman gain) and the
reference measured in the same run: qpOASES on every step with the time-varying Kalman filter
(``MPCOptions(qp_shortcut=False, observer_gain='time_varying')``). Printed: median and p99
us per step over all repeats, the ratio reference / default, the share of QPs the shortcut
answered; target (issue 16) median <= 100 us, p99 <= 300 us on the straight.

A closed loop (the real plant: Magic Formula tyres, RK4; 120 km/h; S-bends; random aero side
force and yaw moment; 0.3 m initial offset) runs the default lane-keeping MPC (linear model,
Kalman disturbance observer, condensed dense QP solved by qpOASES through a CasADi
FunctionBuffer). Every QP of the run is recorded and re-solved, in the same order and
warm-started, by the other conic solvers shipped in CasADi's wheel, and a subsample by
CasADi's IPOPT (nlpsol 'ipopt', print_level 0, warm-started) in two formulations of the same
cost and constraints: the condensed QP (42 variables) and the usual sparse multiple-shooting
OCP (states as variables, 482 of them). Each alternative's plan is compared with qpOASES'.

Targets (issue "Driver agents"): median <= 0.5 ms, p99 <= 2 ms per solve. Peers (domain.md
§6): CasADi IPOPT ~8 ms, OSQP ~1.1 ms for 40 steps; acados 0.15-0.4 ms for 20 steps.
BLAS is pinned to one thread: small matrix-vector products gain nothing from threads and a
second thread on a loaded 2-core machine only adds latency outliers.

Run: python benchmarks/bench_mpc.py [--steps 1500] [--ipopt-every 5] [--no-successive]
     [--no-solvers] [--act-steps 1500] [--repeats 5] [--no-record]
Records section ``mpc`` of benchmarks/results/performance.json (benchmarks/_results.py).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from _results import record  # noqa: E402

from aerohandling.drivers.mpc import (  # noqa: E402
    SOLVERS,
    LaneKeepingMPC,
    MPCDriver,
    MPCOptions,
    _quiet_stdout,
    _Solver,
)
from aerohandling.drivers.observer import sensor_measurements  # noqa: E402
from aerohandling.drivers.prediction import LPSI, LR, LTSW, LY  # noqa: E402
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle  # noqa: E402
from aerohandling.vehicle import plant as pl  # noqa: E402

DT = 0.01


def _pct(t_s: list[float] | np.ndarray) -> tuple[float, float]:
    t = np.asarray(t_s) * 1e3
    return float(np.median(t)), float(np.percentile(t, 99))


def closed_loop(vehicle, options: MPCOptions, steps: int, seed: int = 1, record: bool = False):
    """Run the MPC on the plant; returns the MPC, the solve() times and the recorded QPs."""
    mpc = LaneKeepingMPC(vehicle, options=options)
    plant = VehiclePlant(vehicle, 1, PlantOptions())
    x0 = np.zeros(pl.N_X)
    x0[pl.Y] = 0.3
    plant.reset(x0)
    mpc.reset(plant.x[0])
    rng = np.random.default_rng(seed)
    a = math.exp(-DT / 0.5)
    aero = rng.standard_normal(2) * 300.0
    u = plant.zero_input()
    dist, t_call, qps, ys = 0.0, [], [], []

    def road(s):
        return np.sin(2 * np.pi * np.asarray(s) / 900.0) / 800.0

    sv = mpc.solver
    for _ in range(steps):
        meas = sensor_measurements(plant.x[0], plant.y[0])
        t0 = time.perf_counter()
        rate = mpc.solve(plant.x[0], lambda s, d=dist: road(d + s), None, meas)
        t_call.append(time.perf_counter() - t0)
        if record:  # the QP just solved: x0 (after the delay) is implied by g and the bounds
            qps.append(
                {
                    "g": sv.g.copy(), "lba": sv.lba.copy(), "uba": sv.uba.copy(),
                    "lbx": sv.lbx.copy(), "ubx": sv.ubx.copy(), "x0": sv.x0.copy(),
                    "x": sv.x.copy(), "state": mpc.last_qp_inputs[0], "W": mpc.last_qp_inputs[1],
                }
            )  # fmt: skip
        aero = a * aero + math.sqrt(1 - a * a) * rng.standard_normal(2) * 300.0
        u[0, pl.U_STEER], u[0, pl.U_FY], u[0, pl.U_MZ] = rate, aero[0], aero[1]
        u[0, pl.U_KAPPA] = road(dist)
        plant.step(u)
        dist += plant.speed * DT
        ys.append(plant.x[0, pl.Y])
    return mpc, t_call, qps, np.asarray(ys)


REFERENCE = {"qp_shortcut": False, "observer_gain": "time_varying"}
ACT_CASES = [  # (label, scenario, profile)
    ("straight", "straight", None),
    ("straight, human_like", "straight", "human_like"),
    ("lane_change", "lane_change", None),
    ("oval", "oval", None),
]


def _driver(profile: str | None, reference: bool) -> MPCDriver:
    extra = REFERENCE if reference else {}
    if profile is None:
        return MPCDriver(options=MPCOptions(**extra))
    return MPCDriver.from_profile(profile, **extra)


def act_stream(scenario: str, profile: str | None, steps: int) -> list[tuple]:
    """(observation, info) of a closed-loop run of the default driver in the campaign env."""
    from aerohandling.envs.lane_keep import LaneKeepEnv

    env = LaneKeepEnv(privileged_info=True, speed_kmh=120.0, road_class="A", scenario=scenario)
    obs, info = env.reset(seed=0)
    drv = _driver(profile, False)
    drv.reset(info, seed=0)
    out = [(obs, info)]
    for _ in range(steps):
        obs, _, term, _, info = env.step(drv.act(obs, info))
        out.append((obs, info))
        if term:
            break
    return out


def time_acts(stream: list[tuple], profile: str | None, reference: bool) -> tuple:
    """us per act over the stream (first 50 steps left out) and the shortcut share."""
    drv = _driver(profile, reference)
    drv.reset(stream[0][1], seed=0)
    t = np.empty(len(stream) - 1)
    for k, (obs, info) in enumerate(stream[:-1]):
        t0 = time.perf_counter()
        drv.act(obs, info)
        t[k] = time.perf_counter() - t0
    st = drv.mpc._stats
    return t[50:] * 1e6, st["shortcuts"] / max(st["solves"], 1)


def controller_steps(steps: int, repeats: int) -> dict:
    """The controller-step table: default vs reference, interleaved repeats."""
    print(f"MPCDriver.act, whole controller step (campaign env: privileged, 120 km/h, road A; "
          f"{steps} steps x {repeats} repeats, interleaved with the reference)")  # fmt: skip
    print(f"{'case':<24}{'median us':>10}{'p99 us':>9}{'ref median':>11}{'ref p99':>9}"
          f"{'ratio':>7}{'shortcut':>9}")  # fmt: skip
    out = {}
    for label, scenario, profile in ACT_CASES:
        stream = act_stream(scenario, profile, steps)
        time_acts(stream[:100], profile, False)  # warm up both
        time_acts(stream[:100], profile, True)
        fast, ref, share = [], [], 0.0
        for _ in range(repeats):
            t, share = time_acts(stream, profile, False)
            fast.append(t)
            ref.append(time_acts(stream, profile, True)[0])
        f, r = np.concatenate(fast), np.concatenate(ref)
        row = {
            "median_us": float(np.median(f)), "p99_us": float(np.percentile(f, 99)),
            "reference_median_us": float(np.median(r)),
            "reference_p99_us": float(np.percentile(r, 99)),
            "ratio_reference_over_default": float(np.median(r) / np.median(f)),
            "shortcut_share": float(share), "steps": len(stream) - 1,
        }  # fmt: skip
        out[label] = row
        print(f"{label:<24}{row['median_us']:>10.1f}{row['p99_us']:>9.1f}"
              f"{row['reference_median_us']:>11.1f}{row['reference_p99_us']:>9.1f}"
              f"{row['ratio_reference_over_default']:>6.1f}x{share:>9.0%}")  # fmt: skip
    s = out["straight"]
    ok = s["median_us"] <= 100 and s["p99_us"] <= 300
    print(f"target on the straight, median <= 100 us and p99 <= 300 us: "
          f"{'met' if ok else 'NOT met'} (load average {os.getloadavg()[0]:.2f})")  # fmt: skip
    print("(reference: qpOASES every step, time-varying Kalman filter; the same code otherwise)")
    return out


def conic_alternatives(mpc: LaneKeepingMPC, qps: list[dict]) -> list[tuple]:
    """Every recorded QP re-solved in order, warm-started, by each conic solver."""
    H, A = mpc._qp.H, mpc._qp.A
    N = mpc.horizon
    rows = []
    variants = [(name, name, {}, "") for name in SOLVERS]
    variants.append(
        ("osqp (default eps 1e-3)", "osqp", {"osqp": {"verbose": False}}, "looser tolerances")
    )
    for label, name, extra, note in variants:
        try:
            sv = _Solver(name, H.shape[0], A.shape[0], extra)
        except Exception as e:  # noqa: BLE001  (a plugin that does not load)
            rows.append((label, math.nan, math.nan, math.nan, 0, f"not available: {e}"))
            continue
        sv.set_matrices(H, A)
        times, dev, fails = [], 0.0, 0
        for q in qps:
            for k in ("g", "lba", "uba", "lbx", "ubx", "x0"):
                getattr(sv, k)[:] = q[k]
            t0 = time.perf_counter()
            ok, _ = sv.solve()
            times.append(time.perf_counter() - t0)
            if not ok:
                fails += 1
            dev = max(dev, float(np.abs(sv.x[:N] - q["x"][:N]).max()))
        med, p99 = _pct(times)
        rows.append((label, med, p99, dev, fails, note))
    # the same qpOASES through an ordinary Function call (numpy -> DM conversion per call)
    with _quiet_stdout():
        fn = ca.conic(
            "plain", "qpoases",
            {"h": ca.Sparsity.dense(*H.shape), "a": ca.Sparsity.dense(*A.shape)},
            {"printLevel": "none", "sparse": False, "hessian_type": "posdef",
             "error_on_fail": False},
        )  # fmt: skip
    Hd, Ad = ca.DM(H), ca.DM(A)
    times, dev = [], 0.0
    for q in qps:
        t0 = time.perf_counter()
        r = fn(h=Hd, g=q["g"], a=Ad, lba=q["lba"], uba=q["uba"], lbx=q["lbx"], ubx=q["ubx"],
               x0=q["x0"])  # fmt: skip
        x = r["x"].full().ravel()
        times.append(time.perf_counter() - t0)
        dev = max(dev, float(np.abs(x[:N] - q["x"][:N]).max()))
    med, p99 = _pct(times)
    rows.append(("qpoases (plain call)", med, p99, dev, 0, "DM conversion of H, A per call"))
    return rows


def ipopt_condensed(mpc: LaneKeepingMPC, qps: list[dict]) -> tuple:
    """IPOPT on the condensed QP: min 1/2 z'Hz + g'z s.t. lba <= A z <= uba, box on z."""
    H, A = mpc._qp.H, mpc._qp.A
    nz, N = H.shape[0], mpc.horizon
    z = ca.SX.sym("z", nz)
    g = ca.SX.sym("g", nz)
    nlp = {"x": z, "p": g, "f": 0.5 * ca.mtimes([z.T, ca.DM(H), z]) + ca.dot(g, z),
           "g": ca.mtimes(ca.DM(A), z)}  # fmt: skip
    opts = _ipopt_opts()
    solver = ca.nlpsol("ipopt_condensed", "ipopt", nlp, opts)
    return _run_ipopt(solver, qps, N, lambda q: q["g"], lambda q: (q["lba"], q["uba"]),
                      lambda q: (q["lbx"], q["ubx"]), nz)  # fmt: skip


def ipopt_sparse(mpc: LaneKeepingMPC, qps: list[dict]) -> tuple:
    """IPOPT on the multiple-shooting OCP with the same cost and constraints."""
    o, N, dm, dmc = mpc.options, mpc.horizon, mpc._dm, mpc._dmc
    model = dm.model
    n, dt = model.n, mpc.dt_mpc
    Mss, mss = mpc._steady_state(model)
    Ct, Dt, Ft, ct = model.output_row("steering_torque")
    L = mpc._terminal
    X = ca.SX.sym("X", n, N)  # x_1 .. x_N
    U = ca.SX.sym("U", N)
    s = ca.SX.sym("s", 2)
    x0 = ca.SX.sym("x0", n)
    W = ca.SX.sym("W", 3, N)
    Ad, Bd, Ed, cd = (ca.DM(m) for m in (dm.Ad, dm.Bd, dm.Ed, dm.cd))
    Ctd, Ftd = ca.DM(Ct).T, ca.DM(Ft).T
    xs = [x0] + [X[:, k] for k in range(N)]
    cost, g, lbg, ubg = 0, [], [], []
    tl, amax = mpc.torque_limit, mpc.max_angle
    for k in range(N):
        w = W[:, k]
        g.append(xs[k + 1] - (ca.mtimes(Ad, xs[k]) + Bd * U[k] + ca.mtimes(Ed, w) + cd))
        lbg += [0.0] * n
        ubg += [0.0] * n
        xss = ca.mtimes(ca.DM(Mss), w) + ca.DM(mss)
        if k >= 1:
            for idx, q in ((LY, o.weight_lateral), (LPSI, o.weight_heading),
                           (LR, o.weight_yaw_rate)):  # fmt: skip
                cost += q * dt * (xs[k][idx] - xss[idx]) ** 2
        T = ca.mtimes(Ctd, xs[k]) + Dt * U[k] + ca.mtimes(Ftd, w) + ct
        Tss = ca.mtimes(Ctd, xss) + ca.mtimes(Ftd, w) + ct
        cost += o.weight_torque * dt * (T - Tss) ** 2 + o.weight_rate * dt * U[k] ** 2
        sk = s[0] if k == 0 else s[1]
        g += [T - sk, T + sk, xs[k + 1][LTSW]]
        lbg += [-ca.inf, -tl, -amax]
        ubg += [tl, ca.inf, amax]
    # torque one control step ahead
    xn = ca.mtimes(ca.DM(dmc.Ad), x0) + ca.DM(dmc.Bd) * U[0] + ca.mtimes(ca.DM(dmc.Ed), W[:, 0])
    Tn = ca.mtimes(Ctd, xn + ca.DM(dmc.cd)) + Dt * U[0] + ca.mtimes(Ftd, W[:, 0]) + ct
    g += [Tn - s[0], Tn + s[0]]
    lbg += [-ca.inf, -tl]
    ubg += [tl, ca.inf]
    xssN = ca.mtimes(ca.DM(Mss), W[:, N - 1]) + ca.DM(mss)
    e = ca.mtimes(ca.DM(L), xs[N] - xssN)
    cost += ca.dot(e, e) + o.slack_weight * (s[0] + s[1] + 0.5 * (s[0] ** 2 + s[1] ** 2))
    z = ca.vertcat(ca.vec(X), U, s)
    nlp = {"x": z, "p": ca.vertcat(x0, ca.vec(W)), "f": cost, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("ipopt_sparse", "ipopt", nlp, _ipopt_opts())
    nx = n * N
    lbx = np.concatenate([np.full(nx, -np.inf), np.full(N, -mpc.max_rate), [0.0, 0.0]])
    ubx = np.concatenate([np.full(nx, np.inf), np.full(N, mpc.max_rate), [np.inf, np.inf]])
    bounds = (np.array(lbg, dtype=float), np.array(ubg, dtype=float))
    return _run_ipopt(
        solver, qps, N, lambda q: np.concatenate([q["state"], q["W"]]), lambda q: bounds,
        lambda q: (lbx, ubx), z.shape[0], u_offset=nx,
    )  # fmt: skip


def _ipopt_opts() -> dict:
    return {
        "print_time": False,
        "ipopt": {
            "print_level": 0, "sb": "yes", "warm_start_init_point": "yes",
            "hessian_constant": "yes", "jac_c_constant": "yes", "jac_d_constant": "yes",
            "tol": 1e-8,
        },
    }  # fmt: skip


def _run_ipopt(solver, qps, N, param, gbounds, xbounds, nz, u_offset=0) -> tuple:
    times, dev, fails = [], 0.0, 0
    x_prev, lam_g, lam_x = np.zeros(nz), None, None
    for q in qps:
        lbg, ubg = gbounds(q)
        lbx, ubx = xbounds(q)
        kw = {"x0": x_prev, "p": param(q), "lbg": lbg, "ubg": ubg, "lbx": lbx, "ubx": ubx}
        if lam_g is not None:
            kw["lam_g0"], kw["lam_x0"] = lam_g, lam_x
        t0 = time.perf_counter()
        r = solver(**kw)
        times.append(time.perf_counter() - t0)
        if not solver.stats()["success"]:
            fails += 1
        x_prev = r["x"].full().ravel()
        lam_g, lam_x = r["lam_g"].full().ravel(), r["lam_x"].full().ravel()
        dev = max(dev, float(np.abs(x_prev[u_offset : u_offset + N] - q["x"][:N]).max()))
    med, p99 = _pct(times)
    return med, p99, dev, fails


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1500, help="closed-loop steps (>= 1000)")
    ap.add_argument("--ipopt-every", type=int, default=5, help="IPOPT on every k-th QP")
    ap.add_argument("--no-successive", action="store_true", help="skip the nonlinear variant")
    ap.add_argument("--no-solvers", action="store_true", help="controller step table only")
    ap.add_argument("--act-steps", type=int, default=1500, help="steps per controller case")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved repeats per case")
    ap.add_argument("--no-record", action="store_true", help="do not write the JSON section")
    args = ap.parse_args(argv)
    load_start = os.getloadavg()
    figures: dict = {"controller_step": controller_steps(args.act_steps, args.repeats)}
    if args.no_solvers:
        if not args.no_record:
            print(f"recorded section 'mpc' in {record('mpc', figures, load_start)}")
        return 0
    vehicle = load_vehicle()
    # the QP comparison below: the solver on every step (every QP recorded and re-solved)
    opts = MPCOptions(qp_shortcut=False)
    closed_loop(vehicle, opts, 50)  # compile/warm up
    mpc, t_call, qps, ys = closed_loop(vehicle, opts, args.steps, record=True)
    st = mpc.stats
    print(
        f"lane-keeping MPC, horizon {mpc.horizon} x {mpc.dt_mpc:g} s, {mpc.horizon + 2} "
        f"variables, {mpc._qp.A.shape[0]} constraint rows; closed loop {args.steps} steps "
        f"(max |y| {np.abs(ys).max():.3f} m, after 5 s {np.abs(ys[500:]).max():.3f} m)"
    )
    print(f"{'solver':<34}{'median ms':>10}{'p99 ms':>9}{'max |du| rad/s':>16}{'fails':>7}")
    qp_med, qp_p99 = st["solve_time_median_ms"], st["solve_time_p99_ms"]
    print(f"{'qpoases (chosen), in the loop':<34}{qp_med:>10.3f}{qp_p99:>9.3f}{'-':>16}"
          f"{st['failures']:>7d}")  # fmt: skip
    m, p = _pct(t_call)
    print(f"{'  whole solve() call (observer,..)':<34}{m:>10.3f}{p:>9.3f}")
    for name, med, p99, dev, fails, note in conic_alternatives(mpc, qps):
        print(f"{name:<34}{med:>10.3f}{p99:>9.3f}{dev:>16.2e}{fails:>7d}  {note}")
    sub = qps[:: args.ipopt_every]
    rows = {
        "ipopt, condensed QP": ipopt_condensed(mpc, sub),
        "ipopt, sparse multiple shooting": ipopt_sparse(mpc, sub),
    }
    for name, (med, p99, dev, fails) in rows.items():
        print(f"{name:<34}{med:>10.3f}{p99:>9.3f}{dev:>16.2e}{fails:>7d}  ({len(sub)} QPs)")
    ip = rows["ipopt, sparse multiple shooting"][0]
    ipc = rows["ipopt, condensed QP"][0]
    print(f"ratio IPOPT / qpOASES (median): sparse OCP {ip / qp_med:.0f}x, "
          f"condensed QP {ipc / qp_med:.0f}x")  # fmt: skip
    ok = qp_med <= 0.5 and qp_p99 <= 2.0
    print(f"target median <= 0.5 ms, p99 <= 2 ms: {'met' if ok else 'NOT met'}")
    figures["qp_solve_ms"] = {"qpoases_median": qp_med, "qpoases_p99": qp_p99,
                              "ipopt_sparse_median": ip, "ipopt_condensed_median": ipc}  # fmt: skip
    if not args.no_successive:
        sl, t_sl, _, ys = closed_loop(vehicle, MPCOptions(model="successive"), 500)
        s2 = sl.stats
        m, p = _pct(t_sl)
        print(
            f"successive linearisation (nonlinear variant), 500 steps: QP median "
            f"{s2['solve_time_median_ms']:.3f} ms, p99 {s2['solve_time_p99_ms']:.3f} ms; whole "
            f"solve() with re-linearisation and condensing {m:.2f} / {p:.2f} ms"
        )
    if not args.no_record:
        print(f"recorded section 'mpc' in {record('mpc', figures, load_start)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
