"""Quasi-steady lateral aero: signs, sideslip, lag, coefficient <-> load conversion."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.aero_models import fluctuation as fl
from aerohandling.aero_models.coefficients import (
    coefficients_to_cg_loads,
    coefficients_to_loads,
    dynamic_pressure,
    frequency,
    lateral_scales,
    load_scales,
    loads_about_cg,
    loads_to_coefficients,
    longitudinal_loads_about_cg,
    strouhal,
)
from aerohandling.aero_models.lateral import (
    LateralAero,
    aero_sideslip,
    lateral_coefficients,
    lateral_loads,
    load_lateral_config,
    quasi_steady_coefficients,
)

U = 33.3


@pytest.fixture(scope="module")
def cfg():
    return load_lateral_config()


def test_config_geometry_matches_the_fluctuation_scale(cfg):
    full = fl.load_scale("full")
    assert cfg.body.length.value == full.length.value
    assert cfg.body.frontal_area.value == full.area.value
    d = cfg.derivatives
    assert d.dCY_dbeta.value > 0 and d.dCMZ_dbeta.value > 0 and d.dCMX_dbeta.value < 0
    # literature ranges of domain.md §2 (per degree)
    assert 0.03 <= np.deg2rad(d.dCY_dbeta.value) <= 0.05
    assert 0.004 <= np.deg2rad(d.dCMZ_dbeta.value) <= 0.010


def test_wind_from_the_left_pushes_right_and_yaws_nose_right(cfg):
    c = lateral_coefficients(np.zeros(1), np.zeros(1), np.array([-5.0]), U, cfg)[0]
    assert c[0] < 0  # CY: pushed to the right (-y)
    assert c[1] < 0  # CMZ: nose right (clockwise from above)
    assert c[2] > 0  # CMX: right side down
    loads = lateral_loads(0.0, 0.0, np.array([-5.0]), U, cfg)[0]
    assert loads[0] < 0 and loads[1] < 0 and loads[2] > 0
    # mirror image
    assert lateral_coefficients(0.0, 0.0, np.array([5.0]), U, cfg)[0] == pytest.approx(-c)


def test_sideslip_definition_and_motion_terms(cfg):
    x_ref = cfg.body.x_ref.value
    beta, v = aero_sideslip(0.0, 0.0, U, x_ref, wind_lateral=-5.0)
    assert beta == pytest.approx(np.arctan2(-5.0, U)) and v == pytest.approx(np.hypot(U, 5.0))
    # moving left through still air is a relative wind from the left: damping side force
    c = lateral_coefficients(np.array([1.0]), np.array([0.0]), np.array([0.0]), U, cfg)[0]
    assert c[0] < 0
    # yaw rate: the reference point 0.26 m behind the CG moves right when yawing left
    b_r, _ = aero_sideslip(0.0, 1.0, U, x_ref)
    b_v, _ = aero_sideslip(x_ref, 0.0, U, x_ref)
    assert x_ref == pytest.approx(-0.26) and b_r == pytest.approx(b_v) and b_r > 0
    # a headwind raises the airspeed
    _, v_head = aero_sideslip(0.0, 0.0, U, x_ref, wind_longitudinal=-3.0)
    assert v_head == pytest.approx(U + 3.0)


def test_linear_coefficients_and_dynamic_pressure_scaling(cfg):
    wy = np.array([-1.0, -3.0, 2.0])
    c = lateral_coefficients(np.zeros(3), np.zeros(3), wy, U, cfg)
    beta = np.arctan2(wy, U)
    q_ratio = (U**2 + wy**2) / U**2
    assert c == pytest.approx(beta[:, None] * cfg.slopes * q_ratio[:, None])
    assert c.shape == (3, 3)
    small = quasi_steady_coefficients(1e-6, cfg.slopes, "sin2b")
    assert small == pytest.approx(1e-6 * cfg.slopes, rel=1e-9)
    b30 = np.deg2rad(30)
    assert abs(quasi_steady_coefficients(b30, cfg.slopes, "sin2b")[0]) < abs(b30 * cfg.slopes[0])


def test_admittance_lag_is_first_order_with_tau_kL_over_U(cfg):
    tau = cfg.admittance.k.value * cfg.body.length.value / U
    steady = lateral_coefficients(0.0, 0.0, np.array([-4.0]), U, cfg)[0]
    for dt in (0.001, 0.004):
        la = LateralAero(cfg, n=1, U=U)
        n = round(tau / dt)
        for _ in range(n):
            c = la.step(np.zeros(1), np.zeros(1), np.array([-4.0]), dt)
        wy, _ = la.lagged_wind
        assert wy[0] == pytest.approx(-4.0 * (1 - np.exp(-n * dt / tau)), rel=1e-12)
        assert c[0, 0] / steady[0] == pytest.approx(1 - np.exp(-1), abs=0.02)
    la.reset(cars=[0], wind_lateral=-4.0)
    assert la.step(0.0, 0.0, np.array([-4.0]), 0.01)[0] == pytest.approx(steady)


def test_no_lag_equals_the_pure_function(cfg):
    quasi = cfg.model_copy(
        update={
            "admittance": cfg.admittance.model_copy(
                update={"k": cfg.admittance.k.model_copy(update={"value": 0.0})}
            )
        }
    )
    la = LateralAero(quasi, n=4, U=U)
    vy, r, wy = (
        np.array([0.1, 0, -0.2, 0]),
        np.array([0, 0.05, 0, -0.1]),
        np.array([0, -3.0, 1.0, 5.0]),
    )
    assert np.array_equal(la.step(vy, r, wy, 0.01), lateral_coefficients(vy, r, wy, U, quasi))


def test_coefficients_to_loads_round_trip():
    C = np.array([[0.01, -0.004, 0.002], [-0.3, 0.05, 0.02]])
    rho, A, L = 1.2, 2.126, 4.226
    loads = coefficients_to_loads(C, U, rho, A, L)
    q = 0.5 * rho * U**2
    assert loads[0] == pytest.approx([q * A * 0.01, -q * A * L * 0.004, q * A * L * 0.002])
    assert loads_to_coefficients(loads, U, rho, A, L) == pytest.approx(C)
    per_car = coefficients_to_loads(C, np.array([U, 2 * U]), rho, A, L)
    assert per_car[1] == pytest.approx(4 * loads[1])
    assert dynamic_pressure(U, rho) == pytest.approx(q)
    st = strouhal(2.28, U, A)
    assert st == pytest.approx(0.0998, abs=1e-3) and frequency(st, U, A) == pytest.approx(2.28)


def test_loads_about_cg():
    # a leftward force at the ground, 0.26 m behind the CG and 0.55 m below it
    loads = np.array([100.0, 0.0, 0.0])
    cg = loads_about_cg(loads, x_ref=-0.26, z_ref=-0.55)
    assert cg[0] == 100.0
    assert cg[1] == pytest.approx(-26.0)  # behind the CG, pushed left: nose right
    assert cg[2] == pytest.approx(55.0)  # below the CG, pushed left: top tilts right


def test_transfer_to_cg_is_the_cross_product():
    # M_cg = M_ref + r x F with r = (x_ref, 0, z_ref): the lateral and longitudinal halves
    F = np.array([-300.0, 120.0, 50.0])  # Fx, Fy, Fz
    M = np.array([10.0, -20.0, 30.0])  # Mx, My, Mz
    r = np.array([-0.26, 0.0, -0.55])
    lat = loads_about_cg([F[1], M[2], M[0]], r[0], r[2])  # [Fy, Mz, Mx]
    lon = longitudinal_loads_about_cg([F[0], F[2], M[1]], r[0], r[2])  # [Fx, Fz, My]
    assert lat[0] == F[1] and lon[0] == F[0] and lon[1] == F[2]
    m_cg = [lat[2], lon[2], lat[1]]
    assert m_cg == pytest.approx(M + np.cross(r, F))
    # Mx += ry Fz - rz Fy; My += rz Fx - rx Fz; Mz += rx Fy - ry Fx
    assert m_cg == pytest.approx([10 + 0.55 * 120, -20 + 0.55 * 300 + 0.26 * 50, 30 - 0.26 * 120])
    # batched: (N, 3) rows transfer independently
    rows = np.array([[F[1], M[2], M[0]], [-F[1], 0.0, 0.0]])
    assert np.array_equal(loads_about_cg(rows, r[0], r[2])[0], lat)


def test_dynamic_pressure_and_scales_keep_the_environment_arithmetic():
    rho, A, L = 1.2, 2.126, 4.226
    for u in (U, 33.333333333333336, 27.7):
        q = 0.5 * rho * u**2  # a number: the float power, as the environment computes it
        assert dynamic_pressure(u, rho) == q
        assert load_scales(u, rho, A, L) == (q * A, q * A * L)
        assert np.array_equal(lateral_scales(u, rho, A, L), [q * A, q * A * L, q * A * L])
    speeds = np.array([20.0, U, 41.1])
    assert np.array_equal(dynamic_pressure(speeds, rho), 0.5 * rho * np.square(speeds))
    assert lateral_scales(speeds, rho, A, L).shape == (3, 3)


def test_streaming_cg_loads_equal_the_two_steps_bit_for_bit():
    rng = np.random.default_rng(3)
    C = rng.normal(size=(5, 3))
    rho, A, L, x_ref, z_ref = 1.2, 2.126, 4.226, -0.26, -0.55
    ref = loads_about_cg(coefficients_to_loads(C, U, rho, A, L), x_ref, z_ref)
    buf = np.full((5, 5), 7.0)  # the environment's (N, 5) loads, written in columns 0-2
    got = coefficients_to_cg_loads(C, lateral_scales(U, rho, A, L), x_ref, z_ref, buf[:, :3])
    assert np.shares_memory(got, buf) and np.array_equal(got, ref)
    assert np.all(buf[:, 3:] == 7.0)
    loads = coefficients_to_loads(C, U, rho, A, L)
    same = loads_about_cg(loads, x_ref, z_ref, out=loads)  # in place
    assert same is loads and np.array_equal(same, ref)
    out = np.empty((5, 3))
    assert coefficients_to_loads(C, U, rho, A, L, out=out) is out
