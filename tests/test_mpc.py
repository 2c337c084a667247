"""The lane-keeping MPC driver against the real plant (nonlinear MF tyres, RK4), in a loop.

No environment yet: the tests drive ``VehiclePlant`` directly, 120 km/h, control step 10 ms.
Numbers quoted in the comments are those measured when the tests were written; the asserts
leave a margin. The lane is 3.5 m wide and the car 1.8 m: it leaves the lane at |y| > 0.85 m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerohandling.drivers.base import Driver
from aerohandling.drivers.mpc import LaneKeepingMPC, MPCDriver, MPCOptions
from aerohandling.drivers.observer import DisturbanceObserver, sensor_measurements
from aerohandling.drivers.prediction import (
    LATERAL_INDEX,
    LATERAL_STATES,
    condense,
    lateral_model,
    lateral_state,
)
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.linear import zoh

DT = 0.01
LANE_MARGIN = 1.75 - 0.9  # lane half-width minus half the car width, m


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def aero_noise(steps: int, seed: int, std=(300.0, 300.0), tau: float = 0.5) -> np.ndarray:
    """First-order filtered white noise [F_y (N), M_z (N m)], stationary std ``std``."""
    rng = np.random.default_rng(seed)
    a = math.exp(-DT / tau)
    out = np.zeros((steps, 2))
    s = rng.standard_normal(2) * std
    for i in range(steps):
        s = a * s + math.sqrt(1 - a * a) * rng.standard_normal(2) * std
        out[i] = s
    return out


def curvy_road(s: np.ndarray) -> np.ndarray:
    """Gentle S-bends: curvature amplitude 1/800 1/m, wavelength 900 m (a_y up to 1.4 m/s^2)."""
    return np.sin(2 * np.pi * np.asarray(s) / 900.0) / 800.0


def closed_loop(
    vehicle,
    mpc: LaneKeepingMPC,
    duration: float,
    y0: float = 0.0,
    t_step: float = 0.0,
    aero: np.ndarray | None = None,
    constant=(0.0, 0.0),
    road=None,
    tyre_model: str = "magic_formula",
    inject_nan_at: int | None = None,
):
    """Run ``mpc`` on the plant; an offset y0 is added to the lane error at t_step."""
    plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model=tyre_model))
    plant.reset()
    mpc.reset(plant.x[0])
    n = int(round(duration / DT))
    log = {k: np.zeros(n) for k in ("y", "rate", "angle", "torque", "fy_hat", "mz_hat")}
    u = plant.zero_input()
    dist = 0.0
    for i in range(n):
        if i == int(round(t_step / DT)) and y0:
            x = plant.x[0].copy()
            x[pl.Y] += y0
            plant.reset(x)
        state = plant.x[0].copy()
        if inject_nan_at is not None and i == inject_nan_at:
            state[pl.VY] = np.nan
        preview = (lambda s, d=dist: road(d + s)) if road is not None else 0.0
        meas = sensor_measurements(state, plant.y[0])
        rate = mpc.solve(state, preview, None, meas)
        u[0, pl.U_STEER] = rate
        u[0, pl.U_FY] = constant[0] + (aero[i, 0] if aero is not None else 0.0)
        u[0, pl.U_MZ] = constant[1] + (aero[i, 1] if aero is not None else 0.0)
        u[0, pl.U_KAPPA] = road(dist) if road is not None else 0.0
        plant.step(u)
        dist += plant.speed * DT
        log["y"][i] = plant.x[0, pl.Y]
        log["rate"][i] = rate
        log["angle"][i] = plant.x[0, pl.TSW]
        log["torque"][i] = plant.y[0, pl.O_TSW]
        if mpc.observer is not None:
            log["fy_hat"][i], log["mz_hat"][i] = mpc.observer.estimate
    return log


# -- the prediction model ---------------------------------------------------------------------


def test_prediction_model_is_the_plant_lateral_part(vehicle):
    """The reduced, discretised model reproduces the plant's exact-ZOH linear configuration."""
    m = lateral_model(vehicle)
    assert m.n == 11 and m.states[pl.TSW] == "theta_sw" and "omega_sw" not in m.states
    dm = m.discretize(DT)
    ad, gd = zoh(m.A, np.hstack([m.B, m.E, m.c[:, None]]), DT)  # [u, w, 1] held over DT
    assert np.array_equal(dm.Ad, ad) and np.array_equal(dm.Bd, gd[:, :1])
    assert np.array_equal(dm.Ed, gd[:, 1:4]) and np.array_equal(dm.cd, gd[:, 4])
    plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model="linear"))
    rng = np.random.default_rng(0)
    x = np.zeros(m.n)
    u = plant.zero_input()
    err = 0.0
    for _ in range(400):
        u[0, [pl.U_STEER, pl.U_FY, pl.U_MZ, pl.U_KAPPA]] = rng.normal(size=4) * [
            0.3, 300.0, 300.0, 1e-3
        ]  # fmt: skip
        plant.step(u)
        w = u[0, [pl.U_FY, pl.U_MZ, pl.U_KAPPA]]
        x = dm.step(x, u[0, pl.U_STEER], w)
        err = max(err, np.abs(x - lateral_state(plant.x[0])).max())
    assert err < 1e-10
    # felt torque is an output of the state (output row 'steering_torque')
    c, d, f, co = m.output_row("steering_torque")
    torque = c @ x + d * u[0, pl.U_STEER] + f @ w + co
    assert torque == pytest.approx(plant.y[0, pl.O_TSW], abs=1e-10)
    # condensed prediction = stepping the model
    dm5 = m.discretize(0.05)
    cd = condense(dm5, 40)
    U, W = rng.normal(size=40), (rng.normal(size=(40, 3)) * [300, 300, 1e-3]).ravel()
    x0 = rng.normal(size=m.n) * 0.01
    X = cd.Px @ x0 + cd.Pu @ U + cd.Pw @ W + cd.pc
    xs = x0.copy()
    for k in range(40):
        xs = dm5.step(xs, U[k], W[3 * k : 3 * k + 3])
    np.testing.assert_allclose(X[-m.n :], xs, atol=1e-12)
    # a lag state is appended, the commanded rate becomes the input
    ml = lateral_model(vehicle, lag=0.1)
    assert ml.states[-1] == "omega_sw" and ml.B[-1, 0] == pytest.approx(10.0)


def test_observer_estimates_constant_loads_on_the_linear_plant(vehicle):
    dm = lateral_model(vehicle).discretize(DT)
    obs = DisturbanceObserver(dm)
    plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model="linear"))
    plant.reset()
    obs.reset(plant.x[0])
    u = plant.zero_input()
    u[0, pl.U_FY], u[0, pl.U_MZ] = 400.0, -250.0
    for i in range(300):
        u[0, pl.U_STEER] = 0.02 * math.sin(3 * i * DT)
        plant.step(u)
        obs.update(sensor_measurements(plant.x[0], plant.y[0]), u[0, pl.U_STEER])
    np.testing.assert_allclose(obs.estimate, [400.0, -250.0], atol=2.0)


# -- closed loop ------------------------------------------------------------------------------


def driver_loop(vehicle, driver, duration, y0, aero, road):
    """The Driver protocol with a hand-built ``info`` (the env is not written yet)."""
    plant = VehiclePlant(vehicle, 1, PlantOptions())
    x0 = np.zeros(pl.N_X)
    x0[pl.Y] = y0
    plant.reset(x0)
    scale = vehicle.steering.max_wheel_rate.value
    preview_d = np.arange(0.0, 90.0, 2.0)
    dist = 0.0

    def info():
        return {
            "time": 0.0, "dt": DT, "speed": plant.speed, "action_mode": "angle_rate",
            "action_scale": scale, "distance": dist, "state": plant.x[0].copy(),
            "outputs": plant.y[0].copy(), "preview_distances": preview_d,
            "preview_curvature": road(dist + preview_d), "vehicle_params": vehicle,
        }  # fmt: skip

    driver.reset(info())
    n = int(round(duration / DT))
    log = {k: np.zeros(n) for k in ("y", "rate", "angle", "torque", "action")}
    u = plant.zero_input()
    for i in range(n):
        a = driver.act(np.zeros(4, dtype=np.float32), info())
        assert a.shape == (1,) and a.dtype == np.float32 and -1 <= a[0] <= 1
        u[0, pl.U_STEER] = float(a[0]) * scale
        u[0, pl.U_FY], u[0, pl.U_MZ] = aero[i]
        u[0, pl.U_KAPPA] = road(dist)
        plant.step(u)
        dist += plant.speed * DT
        log["y"][i], log["action"][i] = plant.x[0, pl.Y], a[0]
        log["rate"][i], log["angle"][i] = u[0, pl.U_STEER], plant.x[0, pl.TSW]
        log["torque"][i] = plant.y[0, pl.O_TSW]
    return log


def test_lane_keeping_60s_random_aero_driver_protocol(vehicle):
    """60 s at 120 km/h, S-bends, random aero (300 N / 300 N m, tau 0.5 s), 0.3 m initial
    offset, through the Driver protocol. Measured: max |y| 0.30 m (the initial offset), after
    5 s 0.042 m, rms 0.016 m; peak rate 0.82 rad/s, angle 0.26 rad, torque 4.0 N m; no solver
    failure; QP median 0.06 ms."""
    driver = MPCDriver()
    assert isinstance(driver, Driver)
    steps = 6000
    log = driver_loop(vehicle, driver, 60.0, 0.3, aero_noise(steps, seed=1), curvy_road)
    y = log["y"]
    assert np.abs(y).max() < 0.5
    assert np.abs(y).max() < LANE_MARGIN
    assert np.abs(y[500:]).max() < 0.15
    assert np.sqrt(np.mean(y[500:] ** 2)) < 0.05
    st = vehicle.steering
    assert np.abs(log["rate"]).max() <= st.max_wheel_rate.value + 1e-9
    assert np.abs(log["angle"]).max() <= st.max_wheel_angle.value
    assert np.abs(log["torque"]).max() <= st.max_wheel_torque.value
    s = driver.stats
    assert s["solves"] == steps and s["failures"] == 0


@pytest.mark.parametrize(
    "model,margin", [("linear", 0.5), pytest.param("successive", None, marks=pytest.mark.slow)]
)
def test_constraints_hold_at_every_step(vehicle, model, margin):
    """Tight option limits (rate 0.6 rad/s, angle 0.1 rad, torque 2 N m) made active by a
    0.8 m offset and random aero. Rate and angle hold exactly; the felt torque of the plant
    (with friction and the EPS deadband, which the linear model lacks: hence its 0.5 N m
    margin) stays under the limit. Measured: peak torque 1.83 (linear) / 1.80 (successive)."""
    o = MPCOptions(max_rate=0.6, max_angle=0.1, max_torque=2.0, model=model, torque_margin=margin)
    mpc = LaneKeepingMPC(vehicle, options=o)
    log = closed_loop(vehicle, mpc, 8.0, y0=0.8, aero=aero_noise(800, seed=3))
    assert np.abs(log["rate"]).max() <= 0.6 + 1e-9
    assert np.abs(log["angle"]).max() <= 0.1 + 1e-6
    assert np.abs(log["torque"]).max() <= 2.0
    # the limits were active, and the lane is still kept
    active = (
        (np.abs(log["rate"]) > 0.599)
        | (np.abs(log["angle"]) > 0.0999)
        | (np.abs(log["torque"]) > mpc.torque_limit - 0.05)
    )
    assert active[:300].mean() > 0.1
    assert np.abs(log["y"][-200:]).max() < 0.15
    assert mpc.stats["failures"] == 0


@pytest.mark.parametrize("observer", [False, True])
def test_processing_delay_shifts_the_response_by_exactly_d(vehicle, observer):
    """A step in lane error at t0 = 1 s: the first non-zero steering-wheel rate comes at t0
    with d = 0 and exactly 0.2 s (20 control steps) later with d = 0.2 s; the delayed driver
    still settles (the state is predicted over the delay). With the observer on, the jump of
    the measured offset is first read as a side force: overshoot 0.06 m instead of 0.01 m."""
    first = {}
    for d in (0.0, 0.2):
        o = MPCOptions(delay=d, disturbance="observer" if observer else "none")
        log = closed_loop(vehicle, LaneKeepingMPC(vehicle, options=o), 6.0, y0=0.3, t_step=1.0)
        first[d] = int(np.flatnonzero(np.abs(log["rate"]) > 1e-9)[0])
        assert np.abs(log["y"][-100:]).max() < 0.01
    assert first[0.0] == 100
    assert first[0.2] - first[0.0] == 20


def test_disturbance_observer_removes_the_side_force_offset(vehicle):
    """Constant 500 N side force from t = 0. Steady offset (last 3 s of 12 s), measured:
    observer off 0.103 m, on 0.004 m (estimate 521 N, -4 N m)."""
    res = {}
    for dist in ("none", "observer"):
        mpc = LaneKeepingMPC(vehicle, options=MPCOptions(disturbance=dist))
        log = closed_loop(vehicle, mpc, 12.0, constant=(500.0, 0.0))
        res[dist] = abs(log["y"][-300:].mean())
        if dist == "observer":
            assert log["fy_hat"][-1] == pytest.approx(500.0, rel=0.1)
            assert abs(log["mz_hat"][-1]) < 50.0
    assert res["none"] > 0.05
    assert res["observer"] < 0.015
    assert res["none"] > 5 * res["observer"]


@pytest.mark.parametrize("duration", [pytest.param(8.0, marks=pytest.mark.slow), 3.0])
def test_successive_linearisation_removes_the_cornering_offset(vehicle, duration):
    """Steady curve R = 250 m (a_y 4.4 m/s^2, Magic Formula tyres past their linear range),
    no observer: the fixed linear model leaves the car 0.12 m outside the lane centre, the
    model re-linearised at the current state holds the centre (measured 0.000 m); the linear
    model with the observer (not asserted here) 0.018 m, the tyre nonlinearity being read as
    a -660 N side force. Reduced: 3 s (measured -0.127 and -0.001 m over the last second)."""
    res = {}
    for model in ("linear", "successive"):
        mpc = LaneKeepingMPC(vehicle, options=MPCOptions(model=model, disturbance="none"))
        log = closed_loop(vehicle, mpc, duration, road=lambda s: np.full(np.shape(s), 1 / 250))
        res[model] = log["y"][-100:].mean()
        assert mpc.stats["failures"] == 0
        if model == "successive":
            assert mpc.stats["relinearizations"] == round(duration * 100)
    assert res["linear"] < -0.08
    assert abs(res["successive"]) < 0.01


def test_solver_failure_falls_back_to_the_shifted_plan(vehicle):
    # the solver on every step: this QP's unconstrained minimiser is feasible, so the
    # shortcut would answer it without the (broken) solver
    mpc = LaneKeepingMPC(vehicle, options=MPCOptions(qp_shortcut=False))
    x = np.zeros(pl.N_X)
    x[pl.Y] = 0.4
    mpc.reset(x)
    mpc.solve(x)
    plan = mpc.plan
    real = mpc.solver.solve

    def broken():
        raise RuntimeError("forced failure")

    mpc.solver.solve = broken
    got = [mpc.solve(x) for _ in range(12)]  # ages 1..12 control steps
    expected = [plan[int(math.floor(a * DT / 0.05 + 1e-9))] for a in range(1, 13)]
    np.testing.assert_allclose(got, expected, rtol=0, atol=0)
    assert got[4] == plan[1] and got[3] == plan[0]  # the shift follows the elapsed time
    s = mpc.stats
    assert s["failures"] == 12 and s["fallbacks"] == 12 and s["solves"] == 13
    assert "forced failure" in mpc.last_status
    mpc.solver.solve = real
    mpc.solve(x)
    assert mpc.stats["failures"] == 12 and mpc._plan_age == 0


def test_nan_state_is_a_counted_failure_not_a_crash(vehicle):
    """A NaN in the state estimate for one step: the run goes on, one fallback is counted."""
    mpc = LaneKeepingMPC(vehicle)
    log = closed_loop(vehicle, mpc, 3.0, y0=0.3, inject_nan_at=50)
    s = mpc.stats
    assert s["failures"] == 1 and s["fallbacks"] == 1 and s["solves"] == 300
    assert np.isfinite(log["rate"]).all() and np.abs(log["y"][-50:]).max() < 0.05


def test_human_options(vehicle):
    # perception dead zone: an offset under the threshold is not acted upon
    o = MPCOptions(threshold_lateral=0.05, threshold_heading=0.01, disturbance="none")
    mpc = LaneKeepingMPC(vehicle, options=o)
    x = np.zeros(pl.N_X)
    x[pl.Y], x[pl.PSI] = 0.04, 0.005
    mpc.reset(x)
    assert abs(mpc.solve(x)) < 1e-9
    x[pl.Y] = 0.2
    assert mpc.solve(x) < 0.0  # left of centre: steer right
    # neuromuscular lag: the applied rate builds up as 1 - exp(-t / T)
    o = MPCOptions(lag=0.1, disturbance="none")
    lagged = LaneKeepingMPC(vehicle, options=o)
    direct = LaneKeepingMPC(vehicle, options=MPCOptions(disturbance="none"))
    x = np.zeros(pl.N_X)
    x[pl.Y] = 0.3
    lagged.reset(x)
    direct.reset(x)
    assert abs(lagged.solve(x)) < 0.1 * abs(direct.solve(x))
    # limited preview: a curve 40 m (1.2 s, MPC step 24) ahead is prepared for with the full
    # preview (steering-wheel angle built up before the curve), not with 20 m
    road = lambda s: np.where(np.asarray(s) > 40.0, 1 / 300, 0.0)  # noqa: E731
    x = np.zeros(pl.N_X)
    full = LaneKeepingMPC(vehicle, options=MPCOptions(disturbance="none"))
    short = LaneKeepingMPC(vehicle, options=MPCOptions(preview_distance=20.0, disturbance="none"))
    full.reset(x)
    short.reset(x)
    full.solve(x, road)
    short.solve(x, road)
    assert full.plan[:23].sum() * 0.05 > 0.05  # rad of steering-wheel angle before the curve
    assert np.abs(short.plan).max() < 1e-9


def test_driver_wrapper(vehicle):
    d = MPCDriver(options=MPCOptions(disturbance="privileged"))
    x = np.zeros(pl.N_X)
    x[pl.Y] = 0.5
    info = {
        "dt": DT, "speed": 33.3333, "action_mode": "angle_rate", "action_scale": 2.0,
        "state": x, "vehicle_params": vehicle, "aero_loads": np.zeros(5),
        "preview_distances": np.array([0.0, 100.0]), "preview_curvature": np.zeros(2),
    }  # fmt: skip
    d.reset(info)
    assert d.mpc.max_rate == 2.0  # the action saturates at action_scale
    a = d.act(np.zeros(3), info)
    assert a.shape == (1,) and a.dtype == np.float32 and -1.0 <= a[0] < 0.0
    mpc = d.mpc
    d.reset(info)
    assert d.mpc is mpc  # same vehicle, speed and dt: rebuilt only when they change
    d.reset({**info, "speed": 30.0})
    assert d.mpc is not mpc and d.mpc.speed == 30.0
    with pytest.raises(ValueError, match="action_mode"):
        d.reset({**info, "action_mode": "torque"})
    # the observer without plant outputs drops the lateral acceleration sensor
    d2 = MPCDriver()
    d2.reset({k: v for k, v in info.items() if k != "aero_loads"})
    assert "a_y" not in d2.mpc.observer.sensors
    assert np.isfinite(d2.act(np.zeros(3), info)).all()


def test_qp_solvers_agree(vehicle):
    """qpOASES (default) and DAQP give the same plan on an active-constraint problem."""
    plans = []
    x = np.zeros(pl.N_X)
    x[pl.Y] = 0.8
    for solver in ("qpoases", "daqp"):
        o = MPCOptions(solver=solver, max_rate=0.6, max_torque=2.0)
        mpc = LaneKeepingMPC(vehicle, options=o)
        mpc.reset(x)
        mpc.solve(x)
        plans.append(mpc.plan)
    assert np.abs(plans[0]).max() == pytest.approx(0.6)
    np.testing.assert_allclose(plans[0], plans[1], atol=1e-6)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"delay": -0.1}, r"delay must be a number within \[0, 1\]"),
        ({"delay": 0.015}, r"delay must be a multiple of dt_control = 0.01 s"),
        ({"lag": 2.0}, r"lag must be a number within \[0, 1\]"),
        ({"weight_rate": 0.0}, r"weight_rate must be a number within \(0, "),
        ({"weight_lateral": -1.0}, r"weight_lateral must be a number within \[0, "),
        ({"max_torque": -2.0}, r"max_torque must be a number within \(0, 200\]"),
        ({"torque_margin": 20.0}, r"torque_margin must be a number within \[0, 10\]"),
        ({"max_torque": 1.0, "torque_margin": 1.0}, r"torque_margin must be within \[0, max_"),
        ({"preview_distance": 0.0}, r"preview_distance must be a number within \(0, "),
        ({"threshold_lateral": -0.01}, r"threshold_lateral must be a number within \[0, 1\]"),
        ({"solver": "gurobi"}, r"solver must be one of"),
        ({"model": "neural"}, r"model must be 'linear' or 'successive'"),
        ({"relinearize_every": 0}, r"relinearize_every must be an integer >= 1"),
        ({"disturbance": "oracle"}, r"disturbance must be 'observer', 'privileged' or 'none'"),
        ({"observer_sensors": ("gps",)}, r"observer_sensors: unknown sensor 'gps'"),
        ({"observer_noise": {"y": -1.0}}, r"observer_noise\['y'\] must be a number within \(0, "),
        ({"delay": "0.2"}, r"delay must be a number within \[0, 1\], got '0.2'"),
    ],
)
def test_bad_options_raise_clear_errors(vehicle, kwargs, match):
    with pytest.raises(ValueError, match=match):
        LaneKeepingMPC(vehicle, options=MPCOptions(**kwargs))


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"horizon": -5}, r"horizon must be an integer within \[1, 500\]"),
        ({"horizon": 2.5}, r"horizon must be an integer"),
        ({"dt_mpc": 0.0}, r"dt_mpc must be a number within \(0, 1\]"),
        ({"dt_control": -0.01}, r"dt_control must be a number within \(0, 1\]"),
        ({"speed": 200.0}, r"speed must be within \[1, 80\] m/s"),
        ({"options": {"delay": 0.1}}, r"options must be an MPCOptions"),
    ],
)
def test_bad_constructor_arguments_raise(vehicle, kwargs, match):
    with pytest.raises(ValueError, match=match):
        LaneKeepingMPC(vehicle, **kwargs)


def test_observer_needs_observable_sensors(vehicle):
    with pytest.raises(ValueError, match="observable"):
        LaneKeepingMPC(vehicle, options=MPCOptions(observer_sensors=("theta_sw",)))


@pytest.mark.slow
@pytest.mark.parametrize("model,seeds", [("linear", 5), ("successive", 2)])
def test_lane_keeping_60s_several_seeds(vehicle, model, seeds):
    """The long variant: 60 s, S-bends, stronger aero (500 N / 500 N m), several seeds."""
    for seed in range(seeds):
        mpc = LaneKeepingMPC(vehicle, options=MPCOptions(model=model))
        aero = aero_noise(6000, seed=seed, std=(500.0, 500.0))
        log = closed_loop(vehicle, mpc, 60.0, y0=0.3, aero=aero, road=curvy_road)
        assert np.abs(log["y"]).max() < 0.5
        assert np.abs(log["y"][500:]).max() < 0.2
        assert mpc.stats["failures"] == 0


def test_lateral_index_matches_plant_names():
    assert tuple(pl.STATES[i] for i in LATERAL_INDEX) == LATERAL_STATES
    assert pl.STATES[pl.WSW] not in LATERAL_STATES  # omega_sw is the input in angle mode
