"""The residual statistics of identification/stats.py and statsmodels. Those now built on it
(pooled ACF, Ljung-Box, Newey-West meat) equal the hand-written versions they replaced
(copied below as the reference, from commit 6f114a6) on pooled multi-segment data; those kept
(pooled CCF, Holm, the pooled AR fit) and the new ones equal statsmodels' single-series
functions on one segment."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal, stats
from statsmodels.stats.diagnostic import acorr_ljungbox
from statsmodels.stats.multitest import multipletests
from statsmodels.stats.sandwich_covariance import S_hac_simple
from statsmodels.tsa.ar_model import AutoReg
from statsmodels.tsa.stattools import acf, ccf, ccovf

from aerohandling.identification.stats import (
    _ar_ls,
    ccf_test,
    hac_cov,
    hac_meat,
    holm,
    ljung_box,
    pooled_acf,
    pooled_ccf,
)

# ----------------------------------------------------------------------------- the reference
# verbatim from identification/stats.py before statsmodels took these over (6f114a6)


def old_pooled_acf(segs, nlags: int) -> np.ndarray:
    segs = [s - s.mean() for s in segs if s.size > nlags + 1]
    den = sum(s @ s for s in segs)
    if den <= 0:
        return np.zeros(nlags)
    return np.array([sum(s[:-k] @ s[k:] for s in segs) / den for k in range(1, nlags + 1)])


def old_ljung_box(segs, lags: int = 25, dof: int = 0) -> tuple[float, float]:
    n = sum(s.size for s in segs)
    lags = int(min(lags, max(2, n // 5)))
    r = old_pooled_acf(segs, lags)
    k = np.arange(1, lags + 1)
    q = float(n * (n + 2) * np.sum(r**2 / (n - k)))
    return q, float(stats.chi2.sf(q, max(lags - dof, 1)))


def old_nw_bandwidth(n: int) -> int:
    return int(np.floor(4 * (max(n, 1) / 100.0) ** (2.0 / 9.0)))


def old_hac_meat(scores, bandwidth: int | None = None) -> np.ndarray:
    k = scores[0].shape[1]
    S = np.zeros((k, k))
    for g in scores:
        n = g.shape[0]
        L = old_nw_bandwidth(n) if bandwidth is None else bandwidth
        S += g.T @ g
        for lag in range(1, min(L, n - 1) + 1):
            w = 1.0 - lag / (L + 1.0)
            G = g[lag:].T @ g[:-lag]
            S += w * (G + G.T)
    return S


# ----------------------------------------------------------------------------- data


def segments(seed: int, sizes=(3000, 1200, 800, 57), ar=(0.86, -0.14), mean=0.3):
    """Runs of different lengths of a coloured, non-zero-mean series (one shorter than
    the lag windows, which pooling must skip)."""
    rng = np.random.default_rng(seed)
    return [mean + signal.lfilter([1], np.r_[1, -np.asarray(ar)], rng.standard_normal(n))
            for n in sizes]  # fmt: skip


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


# ----------------------------------------------------------------------------- ACF, Ljung-Box


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pooled_acf_and_ljung_box_equal_the_old_code(seed):
    segs = segments(seed)
    assert rel(pooled_acf(segs, 25), old_pooled_acf(segs, 25)) < 1e-13
    white = [np.random.default_rng(seed + 10).standard_normal(n) for n in (900, 400, 30)]
    for data, dof in ((segs, 0), (segs, 3), (white, 2)):
        for lags in (25, 10, 1000):  # 1000: capped at n // 5
            q, p = ljung_box(data, lags=lags, dof=dof)
            q0, p0 = old_ljung_box(data, lags=lags, dof=dof)
            assert q == pytest.approx(q0, rel=1e-12)
            assert p == pytest.approx(p0, rel=1e-9, abs=1e-300)


def test_one_segment_is_statsmodels_acf_and_ljung_box():
    x = segments(4, sizes=(2000,))[0]
    np.testing.assert_allclose(pooled_acf([x], 30), acf(x, nlags=30, fft=False)[1:], rtol=1e-13)
    for dof in (0, 4):
        q, p = ljung_box([x], lags=20, dof=dof)
        ref = acorr_ljungbox(x, lags=[20], model_df=dof)
        assert q == pytest.approx(float(ref["lb_stat"].iloc[0]), rel=1e-12)
        assert p == pytest.approx(float(ref["lb_pvalue"].iloc[0]), rel=1e-9, abs=1e-300)


def test_degenerate_acf_inputs():
    assert np.array_equal(pooled_acf([np.zeros(100)], 5), np.zeros(5))
    assert np.array_equal(pooled_acf([np.ones(4)], 5), np.zeros(5))  # all too short
    const = [np.full(200, 2.0), np.zeros(50)]
    assert np.array_equal(pooled_acf(const, 5), old_pooled_acf(const, 5))


# ----------------------------------------------------------------------------- CCF


@pytest.mark.parametrize("seed", [0, 1])
def test_ccf_test_finds_a_lagged_dependence_only_when_there_is_one(seed):
    rng = np.random.default_rng(seed)
    u = segments(seed + 20, sizes=(2500, 1500, 40), ar=(0.95,), mean=1.0)
    e = [0.2 * np.r_[np.zeros(3), s[:-3]] + rng.standard_normal(s.size) for s in u]
    r, bound, p = ccf_test(e, u, maxlag=25)
    assert p < 1e-6 and r[25 + 3] > bound  # the lag-3 dependence is found
    e0 = [rng.standard_normal(s.size) for s in u]
    assert ccf_test(e0, u, maxlag=25)[2] > 1e-3


def test_one_segment_ccf_is_statsmodels_ccf():
    rng = np.random.default_rng(5)
    u = segments(6, sizes=(1500,))[0]
    e = rng.standard_normal(1500) + 0.1 * u
    r = pooled_ccf([e], [u], 10)
    # statsmodels: ccf(x, y)[k] = corr(x_{t+k}, y_t), k >= 0 (biased, as pooled_ccf)
    np.testing.assert_allclose(r[10:], ccf(e, u, adjusted=False)[:11], rtol=0, atol=1e-14)
    np.testing.assert_allclose(r[10::-1], ccf(u, e, adjusted=False)[:11], rtol=0, atol=1e-14)
    # pooled: statsmodels' lag products of each run, summed, over both summed squares
    u2 = [u, segments(7, sizes=(700,))[0]]
    e2 = [e, rng.standard_normal(700)]
    num = sum(ccovf(a, b, adjusted=False)[:11] * a.size for a, b in zip(e2, u2, strict=True))
    den = np.sqrt(sum(a.size * a.var() for a in e2) * sum(b.size * b.var() for b in u2))
    np.testing.assert_allclose(pooled_ccf(e2, u2, 10)[10:], num / den, rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- HAC


@pytest.mark.parametrize("bandwidth", [None, 0, 2, 40])
def test_hac_meat_equals_the_old_code(bandwidth):
    rng = np.random.default_rng(7)
    scores = [signal.lfilter([1], [1, -0.6], rng.standard_normal((n, 3)), axis=0)
              for n in (2000, 300, 25, 1)]  # fmt: skip
    assert rel(hac_meat(scores, bandwidth), old_hac_meat(scores, bandwidth)) < 1e-13
    one = scores[0]
    np.testing.assert_allclose(hac_meat([one], bandwidth), S_hac_simple(one, bandwidth), rtol=1e-14)


def test_hac_cov_is_the_sandwich_of_the_old_meat():
    rng = np.random.default_rng(8)
    J = [rng.standard_normal((n, 2)) for n in (500, 700)]
    r = [signal.lfilter([1], [1, -0.7], rng.standard_normal(n)) for n in (500, 700)]
    inv = np.linalg.pinv(sum(j.T @ j for j in J))
    old = inv @ old_hac_meat([j * e[:, None] for j, e in zip(J, r, strict=True)], 2) @ inv
    assert rel(hac_cov(J, r, bandwidth=2), old) < 1e-13


# ----------------------------------------------------------------------------- Holm


@pytest.mark.parametrize(
    "p",
    [
        [0.01, 0.04, 0.03, 0.005],
        [0.2, 0.2, 0.01, 0.2, 0.01],  # ties
        [0.5, 0.9, 0.99, 0.4],  # clipped at 1
        [1e-300, 0.0, 1.0, 0.3],
        [0.02, float("nan"), 0.001],  # an undefined test counts as p = 1
        [0.7],
    ],
)
def test_holm_equals_statsmodels_multipletests(p):
    ref = multipletests(np.nan_to_num(p, nan=1.0), method="holm")[1]
    assert np.array_equal(holm(p), ref)
    assert holm([]).size == 0


# ----------------------------------------------------------------------------- AR fit


def test_pooled_ar_fit_is_statsmodels_autoreg_on_one_segment():
    """The pooled least-squares AR fit stays hand-written (statsmodels fits one series); on
    one segment it is AutoReg's conditional least squares."""
    x = segments(9, sizes=(4000,), mean=0.0)[0]
    for p in (1, 2, 5):
        a, v, n = _ar_ls([x], p)
        res = AutoReg(x, lags=p, trend="n").fit()
        np.testing.assert_allclose(a, res.params, rtol=1e-10)
        assert v == pytest.approx(res.sigma2, rel=1e-10) and n == res.nobs
