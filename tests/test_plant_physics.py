"""The plant against closed-form single-track, roll, steering and ride results."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.vehicle import (
    HalfCar,
    PlantOptions,
    VehiclePlant,
    linearize,
    load_vehicle,
    pack_parameters,
    two_mass_estimates,
)
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.analysis import closed_form, plant_figures, steady_cornering


def modified(v, section: str, **values):
    """A copy of a parameter set with some values replaced (validators bypassed on purpose)."""
    sec = getattr(v, section)
    upd = {k: getattr(sec, k).model_copy(update={"value": val}) for k, val in values.items()}
    return v.model_copy(update={section: sec.model_copy(update=upd)})


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def test_closed_form_numbers_for_default_set(vehicle):
    cf = closed_form(vehicle)
    # K = m/L (b/Cf - a/Cr) with m=1400, a=1.05, b=1.57, Cf=85k, Cr=125k
    K = 1400 / 2.62 * (1.57 / 85e3 - 1.05 / 125e3)
    assert cf.understeer_gradient == pytest.approx(K, rel=1e-12)
    assert cf.understeer_gradient_deg_per_g == pytest.approx(3.024, abs=2e-3)
    assert cf.characteristic_speed == pytest.approx(np.sqrt(2.62 / K), rel=1e-12)
    assert cf.yaw_frequency_hz == pytest.approx(1.249, abs=2e-3)  # domain.md: ~1.25 Hz
    assert cf.yaw_damping == pytest.approx(0.594, abs=2e-3)  # domain.md: ~0.6


@pytest.mark.parametrize("speed", [15.0, 33.3333, 45.0])
def test_steady_state_gains_equal_closed_form(vehicle, speed):
    cf = closed_form(vehicle, speed)
    sc = steady_cornering(vehicle, 0.02, speed)
    assert sc.yaw_rate / sc.road_wheel_angle == pytest.approx(cf.yaw_rate_gain, rel=5e-3)
    assert sc.lateral_acceleration / sc.road_wheel_angle == pytest.approx(
        cf.lateral_acceleration_gain, rel=5e-3
    )
    k_us = (2.62 * sc.yaw_rate / speed - sc.road_wheel_angle) / -sc.lateral_acceleration
    assert k_us == pytest.approx(cf.understeer_gradient, rel=5e-3)
    assert np.sqrt(2.62 / k_us) == pytest.approx(cf.characteristic_speed, rel=5e-3)


def test_simulated_steady_state_equals_closed_form(vehicle):
    """The time-domain plant (exact ZOH) settles on the closed-form yaw-rate gain."""
    plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model="linear"))
    u = plant.zero_input()
    u[0, pl.U_STEER] = 0.2  # rad/s for 0.1 s: 0.02 rad at the wheel
    for _ in range(10):
        plant.step(u)
    u[:] = 0.0
    for _ in range(1500):
        y = plant.step(u)
    cf = closed_form(vehicle)
    r, delta = plant.x[0, pl.R], y[0, pl.O_DELTA]
    assert r / delta == pytest.approx(cf.yaw_rate_gain, rel=5e-3)
    assert y[0, pl.O_AY] / delta == pytest.approx(cf.lateral_acceleration_gain, rel=5e-3)


def test_yaw_mode_equals_two_dof_when_couplings_removed(vehicle):
    v = modified(vehicle, "tyres", relaxation_length=0.005, pneumatic_trail=0.0, caster_trail=0.0)
    v = modified(v, "roll", roll_centre_height_front=0.5499, roll_centre_height_rear=0.5499)
    cf = closed_form(v)
    pf = plant_figures(v)
    assert pf["yaw_mode_hz"] == pytest.approx(cf.yaw_frequency_hz, rel=5e-3)
    assert pf["yaw_mode_damping"] == pytest.approx(cf.yaw_damping, rel=5e-3)


def test_coupled_yaw_and_roll_modes_are_plausible(vehicle):
    pf = plant_figures(vehicle)
    # documented in docs/physics.md: roll and tyre lag lower the yaw damping of the 2-DOF model
    assert 1.2 < pf["yaw_mode_hz"] < 1.45 and 0.3 < pf["yaw_mode_damping"] < 0.55
    assert 1.5 < pf["roll_mode_hz"] < 2.5 and 0.3 < pf["roll_mode_damping"] < 0.8
    cf = closed_form(vehicle)
    assert pf["roll_gradient_deg_per_g"] == pytest.approx(cf.roll_gradient_deg_per_g, rel=5e-3)
    assert 3.0 < cf.roll_gradient_deg_per_g < 6.0  # typical C-segment roll gradient


def test_quasi_static_torque_gradient_equals_closed_form(vehicle):
    """Nonlinear plant (friction, deadband on; linear tyres): dT/da_y between 0.1 g and 0.2 g."""
    cf = closed_form(vehicle)
    expected = 0.045 * 1400 * 1.57 / 2.62 / (15.0 * (1 + 3.0 / (1 + (33.3333 / 20.0) ** 2)))
    assert cf.torque_gradient_nm_per_g == pytest.approx(expected * 9.80665, rel=1e-9)
    samples = []
    for swa in (np.radians(7.0), np.radians(14.0)):
        plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model="linear", integrator="rk4"))
        u = plant.zero_input()
        u[0, pl.U_STEER] = swa / 0.5
        for _ in range(50):
            plant.step(u)
        u[:] = 0.0
        for _ in range(2000):
            y = plant.step(u)
        samples.append((y[0, pl.O_AY], y[0, pl.O_TSW]))
    (ay1, t1), (ay2, t2) = samples
    assert 0.08 * 9.81 < ay1 < 0.15 * 9.81 and ay2 > 0.18 * 9.81
    assert (t2 - t1) / (ay2 - ay1) * 9.80665 == pytest.approx(cf.torque_gradient_nm_per_g, rel=5e-3)


def test_half_car_frequencies_against_two_mass_estimates(vehicle):
    fn = HalfCar(vehicle.ride).natural_frequencies()
    est = two_mass_estimates(vehicle.ride)
    # pitch and heave couple (J != M lf lr), so bounce modes agree to a few per cent
    assert fn[0] == pytest.approx(est["body_front"], rel=0.05)
    assert fn[1] == pytest.approx(est["body_rear"], rel=0.05)
    assert fn[2] == pytest.approx(est["wheel_hop_front"], rel=0.01)
    assert fn[3] == pytest.approx(est["wheel_hop_rear"], rel=0.01)


@pytest.mark.parametrize("f_hz", [1.1, 3.0, 12.5])
def test_ride_response_state_space_equals_simulated_sine(vehicle, f_hz):
    """|z/z_f0| and phase from the state-space model equal a simulated sine through the plant."""
    U = vehicle.speed.value
    dt = 0.001
    plant = VehiclePlant(vehicle, 1, PlantOptions(dt=dt, substeps=1, integrator="rk4"))
    L = vehicle.wheelbase
    amp = 0.005
    n_per = int(round(1 / (f_hz * dt)))
    n_cycles = 12 if f_hz < 2 else 30
    n = n_per * n_cycles
    u = plant.zero_input()
    zs = np.empty(n)
    t = np.arange(1, n + 1) * dt
    for k in range(n):
        tm = (k + 0.5) * dt  # midpoint of the hold interval
        u[0, pl.U_ZF0] = amp * np.sin(2 * np.pi * f_hz * tm)
        u[0, pl.U_ZR0] = amp * np.sin(2 * np.pi * f_hz * (tm - L / U)) if tm > L / U else 0.0
        plant.step(u)
        zs[k] = plant.x[0, pl.Z]
    last = slice(n - 4 * n_per, n)
    basis = np.stack([np.sin(2 * np.pi * f_hz * t[last]), np.cos(2 * np.pi * f_hz * t[last])], 1)
    (s, c), *_ = np.linalg.lstsq(basis, zs[last], rcond=None)
    sim = complex(s, c) / amp
    h = HalfCar(vehicle.ride).road_response(np.array([f_hz]), U)[0]
    assert abs(sim) == pytest.approx(abs(h), rel=0.01)
    assert np.angle(sim) == pytest.approx(np.angle(h), abs=0.02)


def test_rk4_matches_exact_zoh_on_linear_model(vehicle):
    row = pack_parameters(vehicle, linear=True)
    ss = linearize(row)
    ad, bd = ss.discretize(0.01)
    x_rk = np.zeros((1, pl.N_X))
    y = np.zeros((1, pl.N_Y))
    x_zoh = np.zeros(pl.N_X)
    u = np.zeros((1, pl.N_U))
    rng = np.random.default_rng(0)
    for k in range(300):
        u[0, pl.U_STEER] = 0.2 * np.sin(2 * np.pi * 0.5 * k * 0.01)
        u[0, pl.U_FY] = 300 * rng.standard_normal()
        u[0, pl.U_ZF0] = 0.002 * rng.standard_normal()
        x_rk[0, pl.WSW] = u[0, pl.U_STEER]
        pl._step_rk4_serial(x_rk, u, row[None, :].copy(), 0.01, 4, y)
        x_zoh[pl.WSW] = u[0, pl.U_STEER]
        x_zoh = ad @ x_zoh + bd @ u[0]
    keep = [i for i in range(pl.N_X) if i != pl.WSW]
    scale = np.abs(x_zoh[keep]) + 1e-6
    assert np.max(np.abs(x_rk[0, keep] - x_zoh[keep]) / scale) < 0.02


def test_magic_formula_slope_and_peak(vehicle):
    row = pack_parameters(vehicle)
    x = np.zeros((2, pl.N_X))
    x[:, pl.AF] = [1e-5, 0.3]  # tiny and saturating front slip
    _, y = pl.evaluate(x, np.zeros((2, pl.N_U)), row)
    assert y[0, pl.O_FYF] / 1e-5 == pytest.approx(85e3, rel=1e-3)
    fz_axle = 1400 * 9.80665 * 1.57 / 2.62
    assert y[1, pl.O_FYF] < 1.0 * fz_axle and y[1, pl.O_FYF] > 0.85 * fz_axle


def test_aero_lift_unloads_tyres(vehicle):
    """A steady lift force raises the body and reduces the axle loads by the lift shares."""
    plant = VehiclePlant(vehicle, 1, PlantOptions(tyre_model="linear"))
    u = plant.zero_input()
    u[0, pl.U_FZ] = 500.0
    for _ in range(600):
        y = plant.step(u)
    dfz = y[0, pl.O_FZF] + y[0, pl.O_FZR] - 1400 * 9.80665
    assert dfz == pytest.approx(-500.0, rel=1e-3)
    assert y[0, pl.O_FZF] - 1400 * 9.80665 * 1.57 / 2.62 == pytest.approx(-500 * 1.57 / 2.62, 1e-3)
