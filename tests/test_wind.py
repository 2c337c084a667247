"""Crosswind gust zone and Dryden turbulence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, signal

from aerohandling.aero_models import fluctuation as fl
from aerohandling.aero_models.lateral import load_lateral_config
from aerohandling.aero_models.wind import (
    CrosswindGust,
    DrydenTurbulence,
    dryden_blocks,
    dryden_psd,
    wind_in_vehicle_frame,
)

U = 33.3


def test_gust_profile():
    g = CrosswindGust(velocity=-20.0, start=50.0, ramp_length=5.0, zone_length=30.0)
    x = np.array([0.0, 49.9, 50.0, 52.5, 55.0, 70.0, 85.0, 87.5, 90.0, 200.0])
    w = g.lateral_wind(x)
    assert w == pytest.approx([0, 0, 0, -10, -20, -20, -20, -10, 0, 0])
    assert g.end == 90.0
    assert g.at_time(2.0, U, x0=0.0) == pytest.approx(g.lateral_wind(66.6))
    lin = CrosswindGust(velocity=10.0, shape="linear")
    assert lin.lateral_wind([51.0, 53.75]) == pytest.approx([2.0, 7.5])
    xs = np.linspace(40, 100, 601)
    assert np.all(np.diff(g.profile(xs[xs < 70])) >= 0)  # monotone entry, smooth cosine
    assert np.max(np.abs(np.diff(g.profile(xs)))) < 0.1 * 1.6


def test_gust_and_turbulence_from_the_shipped_config():
    w = load_lateral_config().wind
    g = CrosswindGust.from_spec(w.gust)
    assert g.velocity == -20.0 and g.shape == "cosine"
    t = DrydenTurbulence.from_spec(w.turbulence, U, 0.01, seeds=[1, 2])
    assert t.n == 2 and t.sigma == pytest.approx((0.05 * U, 0.05 * U))


def test_vehicle_frame_rotation():
    wx, wy = wind_in_vehicle_frame(0.0, -10.0, np.pi / 2)  # car pointing +y (road left)
    assert (wx, wy) == pytest.approx((-10.0, 0.0))  # wind blows toward its tail
    wx, wy = wind_in_vehicle_frame(3.0, -4.0, 0.0)
    assert (wx, wy) == pytest.approx((3.0, -4.0))


@pytest.mark.parametrize("comp", ["u", "v"])
def test_dryden_psd_integrates_to_sigma2_and_matches_the_filters(comp):
    sigma, L = 1.7, 6.0
    var, _ = integrate.quad(lambda f: dryden_psd(f, sigma, L, U, comp), 0, np.inf, limit=400)
    assert var == pytest.approx(sigma**2, rel=1e-6)
    blocks = dryden_blocks(U, sigma / U, sigma / U, L, L)
    f = np.geomspace(0.01, 50, 40)
    k = "uv".index(comp)
    s = fl.spectral_matrix(blocks, f)[:, k, k].real
    assert np.allclose(s, dryden_psd(f, sigma, L, U, comp), rtol=1e-10)
    var_ss = sum(float(b.c[k] @ b.stationary_covariance() @ b.c[k]) for b in blocks)
    assert var_ss == pytest.approx(sigma**2, rel=1e-10)


@pytest.mark.parametrize("method", ["stream", "block"])
def test_generated_turbulence_psd_and_variance(method):
    fs = 100.0
    t = DrydenTurbulence(
        U, 1 / fs, seeds=range(12), intensity_u=0.06, intensity_v=0.04, length_u=8.0, length_v=3.0
    )
    x = t.advance(20000) if method == "stream" else t.generate(20000)
    assert x.shape == (12, 20000, 2)
    s_target = t.bank.spectral_matrix  # sampled-process PSD (aliasing included)
    for k, comp in enumerate("uv"):
        f, p = signal.welch(x[..., k], fs=fs, nperseg=1024, axis=-1)
        p = p.mean(axis=0)
        target = s_target(f)[:, k, k].real
        for lo, hi in [(0.1, 1.0), (1.0, 5.0), (5.0, 20.0), (20.0, 49.0)]:
            sel = (f >= lo) & (f < hi)
            assert p[sel].mean() / target[sel].mean() == pytest.approx(1.0, abs=0.08)
        # below 0.3 fs aliasing is small: the continuous Dryden form holds too
        sel = (f > 0.2) & (f < 10.0)
        cont = dryden_psd(f[sel], t.sigma[k], t.length[k], U, comp)
        assert p[sel].mean() / cont.mean() == pytest.approx(1.0, abs=0.08)
        assert x[..., k].var() == pytest.approx(t.sigma[k] ** 2, rel=0.06)


def test_turbulence_batched_equals_single_and_block_equals_stream():
    t = DrydenTurbulence(U, 0.005, seeds=[5, 6, 7, 8])
    a = t.advance(400)
    one = DrydenTurbulence(U, 0.005, seeds=[7]).advance(400)
    assert np.array_equal(a[2], one[0])
    assert np.allclose(t.generate(400), a, rtol=0, atol=1e-12)
    t.reset()
    assert np.array_equal(np.stack([t.step() for _ in range(50)], axis=1), a[:, :50])
    t.reset(seeds=[99], cars=[0])
    assert np.array_equal(t.advance(20)[0], DrydenTurbulence(U, 0.005, seeds=99).advance(20)[0])
