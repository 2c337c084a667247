"""Transient aero loads (seed Eqs. 5-15), the half-car coupling and the seed's Fig. 7 claims."""

from __future__ import annotations

import csv
import gzip
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from aerohandling.aero_models.ahmed import load_aero_params, load_aero_set
from aerohandling.aero_models.transient import (
    PrescribedMotion,
    TransientAeroModel,
    TransientAeroParams,
    equivalent_frequency,
    full_scale,
    mean_loads,
)
from aerohandling.envs.coupling import fig7, ride_coupling
from aerohandling.vehicle.params import load_ride
from aerohandling.vehicle.ride import HalfCar

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "ahmed_forced_oscillation"

# made-up numbers, all entries distinct, to catch swapped indices
TOY = TransientAeroParams(
    L=2.0,
    A=0.5,
    V=0.3,
    IV=0.07,
    CX=0.3,
    CZ_mean=0.1,
    CMY_mean=-0.05,
    dCZ_dzL=1.3,
    dCZ_dtheta=2.1,
    dCMY_dzL=0.45,
    dCMY_dtheta=0.7,
    R12_star=-0.4,
    R22_star=0.25,
    c_m=1.6,
    c_j=0.5,
)
FSTAR = np.linspace(0.0, 0.4, 41)


@pytest.fixture(scope="module")
def ahmed() -> TransientAeroParams:
    return load_aero_params()


@pytest.fixture(scope="module")
def fig7_result():
    return fig7()


def sine_fit(t: np.ndarray, y: np.ndarray, f_hz: float) -> complex:
    """Complex amplitude Y of y ~ c + Re(Y e^{j w t}) by linear least squares."""
    w = 2 * np.pi * f_hz
    X = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    b, *_ = np.linalg.lstsq(X, y, rcond=None)
    return complex(b[1], -b[2])


# --- transfer matrix -------------------------------------------------------------------------
@pytest.mark.parametrize("P", [TOY, None], ids=["toy", "ahmed"])
def test_qum_gain_phase_equal_eqs_10_to_13(P, ahmed):
    P = P or ahmed
    m = TransientAeroModel(P, "qum")
    Z = P.dCZ_dtheta + P.CX
    w = 2 * np.pi * FSTAR
    gain10 = np.sqrt(P.dCZ_dzL**2 + (w * Z) ** 2)
    phase11 = np.arctan(-w * Z / P.dCZ_dzL)
    gain12 = np.sqrt(P.dCZ_dtheta**2 + (w * P.R12_star * Z) ** 2)
    phase13 = np.arctan(-w * P.R12_star * Z / P.dCZ_dtheta)
    g, ph = m.gain_phase(FSTAR, "CZ", "z")
    np.testing.assert_allclose(g, gain10, rtol=1e-12)
    np.testing.assert_allclose(ph, phase11, atol=1e-12)
    g, ph = m.gain_phase(FSTAR, "CZ", "theta")
    np.testing.assert_allclose(g, gain12, rtol=1e-12)
    np.testing.assert_allclose(ph, phase13, atol=1e-12)
    _, ph_deg = m.gain_phase(FSTAR, "CZ", "theta", deg=True)
    np.testing.assert_allclose(ph_deg, np.degrees(phase13), atol=1e-10)


def test_fum_entries_equal_eqs_14_15_in_physical_form():
    P, U = TOY, 25.0
    f = FSTAR * U / P.L
    s = 2j * np.pi * f
    L, A, V, IV = P.L, P.A, P.V, P.IV
    Z = P.dCZ_dtheta + P.CX
    g11 = -2 * P.c_m * V * L / (U**2 * A) * s**2 - L / U * Z * s + P.dCZ_dzL  # Eq. (14)
    g12 = -P.R12_star * L / U * Z * s + P.dCZ_dtheta  # Eq. (7)
    g21 = -L / U * P.dCMY_dtheta * s + P.dCMY_dzL  # Eq. (8)
    g22 = (
        -2 * P.c_j * IV / (U**2 * A * L) * s**2
        - P.R22_star * L / U * P.dCMY_dtheta * s
        + P.dCMY_dtheta
    )  # Eq. (15)
    G = TransientAeroModel(P, "fum").frequency_response(FSTAR)
    assert G.shape == (FSTAR.size, 2, 2)
    for got, want in ((G[:, 0, 0], g11), (G[:, 0, 1], g12), (G[:, 1, 0], g21), (G[:, 1, 1], g22)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
    Gq = TransientAeroModel(P, "qum").frequency_response(FSTAR)
    np.testing.assert_array_equal(Gq[:, 0, 1], G[:, 0, 1])  # G12, G21 as in the QUM
    np.testing.assert_array_equal(Gq[:, 1, 0], G[:, 1, 0])
    assert TransientAeroModel(P).frequency_response(0.1).shape == (2, 2)


@pytest.mark.parametrize("kind", ["qum", "fum"])
@pytest.mark.parametrize("motion", ["heave", "pitch"])
@pytest.mark.parametrize("f_hz", [1.0, 7.0])
def test_time_response_reproduces_frequency_response(kind, motion, f_hz):
    P, U = TOY, 30.0
    m = TransientAeroModel(P, kind)
    amp = 0.01 if motion == "heave" else 0.02
    t = np.arange(0.0, 4.0, 1e-3)
    dcz, dcmy = m.time_response(PrescribedMotion.sinusoid(t, motion, amp, f_hz, phase=0.3), U)
    x = sine_fit(t, amp * np.sin(2 * np.pi * f_hz * t + 0.3), f_hz)
    x = x / P.L if motion == "heave" else x  # the z input of G is z/L
    col = 0 if motion == "heave" else 1
    G = m.frequency_response(f_hz * P.L / U)
    for row, y in enumerate((dcz, dcmy)):
        h = sine_fit(t, y, f_hz) / x
        assert abs(abs(h) / abs(G[row, col]) - 1) < 1e-6
        assert abs(np.angle(h / G[row, col])) < 1e-6


def test_fum_heave_phase_departs_from_qum_above_fstar_0p1(ahmed):
    fs = np.array([0.01, 0.02, 0.1, 0.2, 0.3])
    _, ph_q = TransientAeroModel(ahmed, "qum").gain_phase(fs, deg=True)
    _, ph_f = TransientAeroModel(ahmed, "fum").gain_phase(fs, deg=True)
    d = np.abs(ph_f - ph_q)
    assert np.all(d[:2] < 1.0)  # quasi-steady range: indistinguishable
    assert np.all(d[2:] > 15.0)  # f* >= 0.1: the added mass pulls the phase back to 0
    assert np.all(np.diff(d) > 0)
    # pitch (G12) is the same in both models, as Fig. 5 shows
    g_q = TransientAeroModel(ahmed, "qum").frequency_response(fs)[:, 0, 1]
    g_f = TransientAeroModel(ahmed, "fum").frequency_response(fs)[:, 0, 1]
    np.testing.assert_array_equal(g_q, g_f)


# --- half-car coupling -----------------------------------------------------------------------
def test_ride_coupling_equals_hand_derived_entries():
    P, U, rho = TOY, 30.0, 1.25
    q = 0.5 * rho * U**2  # 562.5 Pa
    qA = q * P.A  # 281.25 N
    L = P.L
    Z = P.dCZ_dtheta + P.CX  # 2.4
    c = ride_coupling(TransientAeroModel(P, "fum"), U, rho)
    K = -qA * np.array([[P.dCZ_dzL / L, P.dCZ_dtheta], [P.dCMY_dzL, L * P.dCMY_dtheta]])
    C = (
        0.5
        * rho
        * U
        * P.A
        * np.array(
            [[Z, L * P.R12_star * Z], [L * P.dCMY_dtheta, L**2 * P.R22_star * P.dCMY_dtheta]]
        )
    )
    M = np.diag([rho * P.c_m * P.V, rho * P.c_j * P.IV])
    np.testing.assert_allclose(c.stiffness, K, rtol=1e-13)
    np.testing.assert_allclose(c.damping, C, rtol=1e-13)
    np.testing.assert_allclose(c.mass, M, rtol=1e-13)
    # the same numbers spelled out
    np.testing.assert_allclose(c.stiffness, [[-182.8125, -590.625], [-126.5625, -393.75]])
    np.testing.assert_allclose(c.damping, [[22.5, -18.0], [13.125, 6.5625]])
    np.testing.assert_allclose(c.mass, [[0.6, 0.0], [0.0, 0.04375]])
    assert c.stiffness[0, 0] < 0  # positive dCZ/d(z/L): negative aero stiffness in heave


def test_ride_coupling_levels_and_geometry_override():
    P, U, rho = TOY, 30.0, 1.25
    m = TransientAeroModel(P, "fum")
    full = ride_coupling(m, U, rho, level="D")
    a = ride_coupling(m, U, rho, level="A")
    b = ride_coupling(m, U, rho, level="B")
    c = ride_coupling(m, U, rho, level="C")
    for x in (a.mass, a.damping, a.stiffness, b.mass, b.damping, c.mass):
        np.testing.assert_array_equal(x, 0.0)
    np.testing.assert_array_equal(b.stiffness, full.stiffness)
    np.testing.assert_array_equal(c.stiffness, full.stiffness)
    np.testing.assert_array_equal(c.damping, full.damping)
    np.testing.assert_array_equal(ride_coupling(TransientAeroModel(P, "qum"), U, rho).mass, 0.0)
    # added mass is rho c_m V whatever A, L and U are
    big = ride_coupling(m, 2 * U, rho, A=3.0, L=5.0, V=2.0, IV=4.0)
    np.testing.assert_allclose(np.diag(big.mass), [rho * P.c_m * 2.0, rho * P.c_j * 4.0])
    np.testing.assert_allclose(big.stiffness[0, 0], -0.5 * rho * (2 * U) ** 2 * 3.0 * 1.3 / 5.0)
    with pytest.raises(ValueError, match="level"):
        ride_coupling(m, U, rho, level="E")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="kind"):
        TransientAeroModel(P, "lin")  # type: ignore[arg-type]


def test_mean_loads():
    fz, my = mean_loads(TOY, 30.0, 1.25)
    assert fz == pytest.approx(281.25 * 0.1)
    assert my == pytest.approx(281.25 * 2.0 * -0.05)


def test_coupled_half_car_simulation_matches_road_response(ahmed):
    ride = load_ride("ahmed_x4_ride").ride
    U, rho = 40.0, 1.2
    hc = HalfCar(ride, ride_coupling(TransientAeroModel(full_scale(ahmed), "fum"), U, rho))
    ss = hc.state_space()
    sys = signal.StateSpace(ss.A, ss.B[:, :2], ss.C[:1], ss.D[:1, :2])
    dt, delay = 1e-3, hc.wheelbase / U
    t = np.arange(0.0, 14.0, dt)
    for f in (1.2, 3.0):
        w = 2 * np.pi * f
        road = np.column_stack([np.sin(w * t), np.sin(w * (t - delay))])  # steady from t < 0
        _, y, _ = signal.lsim(sys, road, t)
        keep = t >= 8.0  # transients decay as exp(-1.8 t)
        h = sine_fit(t[keep], y[keep], f) / sine_fit(t[keep], road[keep, 0], f)
        want = hc.road_response(np.array([f]), U)[0]
        assert abs(abs(h) / abs(want) - 1) < 1e-4
        assert abs(np.angle(h / want)) < 1e-4


# --- parameters and similarity ---------------------------------------------------------------
def test_ahmed_parameter_file(ahmed):
    s = load_aero_set()
    assert (ahmed.L, ahmed.A, ahmed.c_m, ahmed.c_j) == (1.044, 0.112, 1.787, 0.608)
    for name in ("dCZ_dzL", "dCZ_dtheta", "dCMY_dzL", "dCMY_dtheta"):
        assert "fitted to the shared synthetic example data" in getattr(s.coefficients, name).source
    for name in ("R12_star", "R22_star"):
        assert "fitted" in getattr(s.unsteady, name).source
    assert s.body.volume.estimate and s.body.volume_inertia.estimate
    assert 1.0 <= ahmed.dCZ_dtheta <= 3.0 and ahmed.dCZ_dzL > 0  # domain.md §2 ranges


def test_full_scale_similarity(ahmed):
    big = full_scale(ahmed, 4.0)
    assert big.L == pytest.approx(4.176)
    assert big.A == pytest.approx(0.112 * 16)
    assert big.V == pytest.approx(ahmed.V * 64)
    assert big.IV == pytest.approx(ahmed.IV * 4**5)
    assert (big.dCZ_dzL, big.R12_star, big.c_m) == (ahmed.dCZ_dzL, ahmed.R12_star, ahmed.c_m)
    np.testing.assert_allclose(
        TransientAeroModel(big).frequency_response(FSTAR),
        TransientAeroModel(ahmed).frequency_response(FSTAR),
        rtol=1e-12,
    )
    # 8 Hz on the model at 40 m/s is 2 Hz at full scale and 40 m/s (equal f*)
    assert equivalent_frequency(8.0, ahmed.L, 40.0, big.L, 40.0) == pytest.approx(2.0)


# --- Fig. 7 ----------------------------------------------------------------------------------
def test_fig7_aero_stiffness_lowers_resonance(fig7_result):
    pk = fig7_result.peaks()
    fA = pk["A"][0]
    for lev in ("B", "C", "D"):
        assert pk[lev][0] < fA - 1e-3, (lev, pk[lev][0], fA)


def test_fig7_added_mass_changes_peak_little(fig7_result):
    (fC, gC), (fD, gD) = fig7_result.peaks()["C"], fig7_result.peaks()["D"]
    assert abs(gD / gC - 1) < 0.05
    assert abs(fD / fC - 1) < 0.05
    curves = fig7_result.curves
    band = (curves["C"].f_hz > 0.5) & (curves["C"].f_hz < 3.0)
    assert np.max(np.abs(curves["D"].gain[band] / curves["C"].gain[band] - 1)) < 0.05


# --- the shared example data -----------------------------------------------------------------
def _example_runs() -> tuple[dict, dict[str, np.ndarray]]:
    meta = json.loads(EXAMPLE.with_suffix(".json").read_text())
    rows: dict[str, list[list[float]]] = {}
    with gzip.open(EXAMPLE.with_suffix(".csv.gz"), "rt", newline="") as fh:
        reader = csv.reader(fh)
        cols = next(reader)
        idx = [cols.index(c) for c in ("t", "z", "theta", "CZ")]
        run = cols.index("run")
        for r in reader:
            rows.setdefault(r[run], []).append([float(r[i]) for i in idx])
    return meta, {k: np.asarray(v) for k, v in rows.items()}


@pytest.mark.skipif(not EXAMPLE.with_suffix(".csv.gz").exists(), reason="no /work/shared data")
def test_example_heave_data_follow_fum_not_qum(ahmed):
    meta, runs = _example_runs()
    fum, qum = TransientAeroModel(ahmed, "fum"), TransientAeroModel(ahmed, "qum")
    checked = 0
    for name, a in runs.items():
        r = meta["runs"][name]
        if r["motion"] != "heave" or r["f_hz"] <= 0:
            continue
        t, z, _, cz = a.T
        h = sine_fit(t, cz, r["f_hz"]) / sine_fit(t, z / ahmed.L, r["f_hz"])
        fs = r["f_hz"] * ahmed.L / r["U_mps"]
        g_f, g_q = fum.frequency_response(fs)[0, 0], qum.frequency_response(fs)[0, 0]
        assert abs(np.degrees(np.angle(h / g_f))) < 3.0, (name, fs)
        assert abs(abs(h) / abs(g_f) - 1) < 0.05, (name, fs)
        if fs >= 0.1:
            assert abs(np.degrees(np.angle(h / g_q))) > 15.0, (name, fs)
            assert abs(h) / abs(g_q) > 1.4, (name, fs)
        checked += 1
    assert checked == 8
