"""Statistics for residual diagnosis: AR noise models, whitening, HAC covariance, Ljung-Box,
Ljung's cross-correlation bounds, Holm's correction, BIC and NRMSE.

Everything works on *segments*: a list of 1-D arrays (one per run), because runs are separate
records whose ends must not be joined by a filter or a lag product. statsmodels computes the
per-segment pieces (autocovariances, the Newey-West meat, the Ljung-Box Q); this module pools
them: lag products and squares are summed over the segments before they are divided, so a
pooled correlation is not an average of per-run ones. Kept here, each equal to statsmodels on
one segment (tests/test_identification_statsmodels.py): the least-squares AR fit over all
runs (``_ar_ls``; statsmodels fits one series: ``AutoReg(trend="n")``), the cross-correlation
(:func:`pooled_ccf`, only the lags asked for), Holm's correction (:func:`holm`, without
statsmodels' per-call garbage collection) and Ljung's residual-input test (:func:`ccf_test`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import signal, stats
from statsmodels.stats.sandwich_covariance import S_hac_simple
from statsmodels.tsa.stattools import acovf, q_stat

Segments = Sequence[np.ndarray]


class Noise(Protocol):
    """A channel's noise model as the fit uses it: one AR model (:class:`NoiseModel`) or one
    per group of runs (``loads.GroupedNoise``, one per speed)."""

    @property
    def order(self) -> int:
        """AR coefficients counted in the BIC."""
        ...

    @property
    def lag(self) -> int:
        """Samples dropped at the start of every whitened segment."""
        ...

    @property
    def sigma(self) -> float:
        """Innovation standard deviation (channel units)."""
        ...

    def whiten(self, x: np.ndarray) -> np.ndarray:
        """Whitened copy of one segment, (n,) or (n, k)."""
        ...

    def whiten_all(self, segs: Segments) -> list[np.ndarray]:
        """Whitened copies of the segments of every run, in run order."""
        ...

    def psd(self, f_hz: np.ndarray) -> np.ndarray:
        """One-sided PSD of the model, units^2/Hz."""
        ...

    def describe(self) -> dict:
        """The report's ``noise`` entry."""
        ...


# ----------------------------------------------------------------------------- AR noise model


@dataclass(frozen=True)
class NoiseModel:
    """Monic whitening filter ``w`` (FIR, w[0] = 1): innovations e_t = sum_k w_k x_{t-k}.

    ``ar`` are the fitted AR coefficients a_1..a_p of x_t = sum a_k x_{t-k} + e_t, ``sigma``
    the innovation standard deviation. ``den`` (monic) makes the whitening filter rational
    w(q)/den(q): second-order factors (kind, fn_hz, zeta, zeta_den) of a resonance in the
    measurement chain (a pole pair, cancelled exactly by an FIR factor) or of an additive
    band-limited disturbance (a peak: zeros and poles at the same frequency).
    """

    w: np.ndarray
    ar: np.ndarray
    sigma: float
    fs: float
    den: np.ndarray = field(default_factory=lambda: np.ones(1))
    factors: tuple[tuple[str, float, float, float], ...] = ()

    @property
    def order(self) -> int:
        return self.ar.size

    @property
    def lag(self) -> int:
        """Samples dropped at the start of every whitened segment."""
        return self.w.size - 1

    def whiten(self, x: np.ndarray) -> np.ndarray:
        """Whitened copy of one segment (first ``lag`` samples dropped); x may be (n,) or
        (n, k) (columns filtered independently)."""
        if self.den.size > 1:
            return signal.lfilter(self.w, self.den, x, axis=0)[self.lag :]
        return fir_valid(self.w, x)

    def whiten_all(self, segs: Segments) -> list[np.ndarray]:
        """:meth:`whiten` of every segment (one model for all runs)."""
        return [self.whiten(s) for s in segs]

    def psd(self, f_hz: np.ndarray) -> np.ndarray:
        """One-sided PSD of the noise model, units^2/Hz."""
        z = np.exp(-2j * np.pi * np.asarray(f_hz) / self.fs)
        h = np.polyval(self.w[::-1], z) / np.polyval(self.den[::-1], z)
        return 2.0 * self.sigma**2 / self.fs / np.abs(h) ** 2

    def describe(self) -> dict:
        d = {
            "type": f"AR({self.order})",
            "ar": [float(a) for a in self.ar],
            "innovation_std": float(self.sigma),
        }
        if self.factors:
            d["factors"] = [
                {"kind": k, "fn_hz": float(f), "zeta": float(z), "zeta_den": float(zd)}
                for k, f, z, zd in self.factors
            ]
        return d


def fir_valid(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_k w_k x_{t-k} for t = len(w)-1 .. n-1 (no start-up samples), along axis 0."""
    m = w.size - 1
    n = x.shape[0]
    if n <= m:
        return x[:0].copy()
    out = w[0] * x[m:]
    for k in range(1, m + 1):
        out = out + w[k] * x[m - k : n - k]
    return out


def pole_pair(fn_hz: float, zeta: float, fs: float) -> np.ndarray:
    """Monic [1, -2 r cos(wd T), r^2]: the discrete pole pair of a second-order mode."""
    wn = 2 * np.pi * fn_hz
    zeta = float(np.clip(zeta, 1e-4, 0.999))
    r = np.exp(-zeta * wn / fs)
    wd = wn * np.sqrt(1 - zeta**2) / fs
    return np.array([1.0, -2 * r * np.cos(wd), r * r])


def _ar_ls(segs: Segments, p: int) -> tuple[np.ndarray, float, int]:
    """Pooled least-squares AR(p) fit (normal equations); returns (a, innovation variance,
    n used)."""
    segs = [s for s in segs if s.size > p + 1]
    n = sum(s.size - p for s in segs)
    if p == 0:
        v = float(sum(s @ s for s in segs) / max(n, 1))
        return np.zeros(0), v, n
    R = np.zeros((p + 1, p + 1))  # R[i, j] = sum_t x_{t-i} x_{t-j}, t = p..n-1
    for s in segs:
        m = s.size
        for i in range(p + 1):
            xi = s[p - i : m - i]
            for j in range(i, p + 1):
                R[i, j] += xi @ s[p - j : m - j]
    R = np.triu(R) + np.triu(R, 1).T
    a = np.linalg.solve(R[1:, 1:], R[1:, 0])
    # keep the filter stable/minimum phase: shrink towards zero if a root is outside |z| < 1
    for _ in range(20):
        roots = np.roots(np.r_[1.0, -a])
        if roots.size == 0 or np.max(np.abs(roots)) < 0.995:
            break
        a = a * 0.95
    v = float(R[0, 0] - 2 * a @ R[1:, 0] + a @ R[1:, 1:] @ a) / n
    return a, max(v, 1e-300), n


def fit_noise(
    segs: Segments,
    fs: float,
    p_max: int = 6,
    alpha: float = 0.01,
    order: int | None = None,
    p_min: int = 0,
    whiten_test: bool = True,
    lb_lags: int = 25,
    factors: Sequence[tuple[str, float, float, float]] = (),
) -> NoiseModel:
    """AR noise model of the residual ``segs`` (already free of deterministic structure).

    The order is the larger of the BIC choice in [p_min, p_max] and (``whiten_test``) the
    smallest order whose whitened residual passes the pooled Ljung-Box test at ``alpha``. The
    base noise model keeps ``p_max`` low on purpose: it describes a smooth coloured spectrum;
    bands and lines are left to the effects (a ``coloured_disturbance`` candidate raises the
    order, see the model modules).
    """
    segs = [np.asarray(s, float) - np.mean(s) for s in segs if np.size(s) > 0]
    num, den = np.ones(1), np.ones(1)
    for _kind, fn, z, zd in factors:
        num = np.convolve(num, pole_pair(fn, z, fs))
        if zd > 0:
            den = np.convolve(den, pole_pair(fn, zd, fs))
    if num.size > 1:
        segs = [signal.lfilter(num, den, s)[num.size - 1 :] for s in segs]
    if order is not None:
        a, v, _ = _ar_ls(segs, order)
    else:
        fits = {}
        best = None
        for p in range(p_min, p_max + 1):
            a, v, n = _ar_ls(segs, p)
            crit = n * np.log(v) + p * np.log(n)
            fits[p] = (a, v)
            if best is None or crit < best[0]:
                best = (crit, p)
        p_sel = best[1]
        if whiten_test:
            for p in range(p_sel, p_max + 1):
                w = np.r_[1.0, -fits[p][0]]
                white = [fir_valid(w, s) for s in segs]
                if ljung_box(white, lags=lb_lags, dof=p)[1] > alpha or p == p_max:
                    p_sel = p
                    break
        a, v = fits[p_sel]
    return NoiseModel(
        w=np.convolve(num, np.r_[1.0, -a]),
        ar=a,
        sigma=float(np.sqrt(v)),
        fs=fs,
        den=den,
        factors=tuple(factors),
    )


# ----------------------------------------------------------------------------- correlation


def _lag_sums(x: np.ndarray, nlags: int) -> np.ndarray:
    """sum_t (x_{t+k} - xbar)(x_t - xbar), k = 0..nlags, of one segment: statsmodels'
    biased autocovariance (direct, only the lags asked for) times its length."""
    return acovf(x, adjusted=False, demean=True, fft=False, nlag=nlags) * x.size


def pooled_acf(segs: Segments, nlags: int) -> np.ndarray:
    """Autocorrelation r_1..r_nlags pooled over segments (each demeaned): the lag products of
    all segments over their summed squares. One segment: statsmodels ``acf(fft=False)``."""
    segs = [np.asarray(s, float) for s in segs if s.size > nlags + 1]
    if not segs:
        return np.zeros(nlags)
    c = sum(_lag_sums(s, nlags) for s in segs)
    if c[0] <= 0:
        return np.zeros(nlags)
    return c[1:] / c[0]


def ljung_box(segs: Segments, lags: int = 25, dof: int = 0) -> tuple[float, float]:
    """Pooled Ljung-Box statistic Q (statsmodels ``q_stat`` of :func:`pooled_acf`, n the
    total length) and p-value (chi^2 with ``lags - dof`` degrees, at least 1). ``lags`` is
    capped at max(2, n // 5). One segment: ``acorr_ljungbox(x, [lags], model_df=dof)``."""
    n = sum(s.size for s in segs)
    lags = int(min(lags, max(2, n // 5)))
    q = float(q_stat(pooled_acf(segs, lags), n)[0][-1])
    return q, float(stats.chi2.sf(q, max(lags - dof, 1)))


def pooled_ccf(e_segs: Segments, u_segs: Segments, maxlag: int) -> np.ndarray:
    """Cross-correlation r_eu(k) = corr(e_{t+k}, u_t), k = -maxlag..maxlag, pooled: the lag
    products of all segments over the square root of both summed squares. One segment:
    statsmodels ``ccf(e, u, adjusted=False)`` for k >= 0. The products are formed here, for
    only the lags asked for: ``ccovf`` computes all n lags by FFT (9x slower on the example)."""
    pairs = [
        (e - e.mean(), u - u.mean())
        for e, u in zip(e_segs, u_segs, strict=True)
        if e.size > 2 * maxlag + 1
    ]
    den = np.sqrt(sum(e @ e for e, _ in pairs) * sum(u @ u for _, u in pairs))
    out = np.zeros(2 * maxlag + 1)
    if den <= 0:
        return out
    for i, k in enumerate(range(-maxlag, maxlag + 1)):
        if k >= 0:
            out[i] = sum(e[k:] @ u[: u.size - k] for e, u in pairs)
        else:
            out[i] = sum(e[: e.size + k] @ u[-k:] for e, u in pairs)
    return out / den


def ccf_test(
    e_segs: Segments,
    u_segs: Segments,
    maxlag: int = 25,
    level: float = 0.99,
    extra_cov: np.ndarray | None = None,
) -> tuple[np.ndarray, float, float]:
    """Residual-input independence after Ljung (System Identification, 1999, §16.6).

    ``e_segs`` must be whitened residuals; then sqrt(N) r_eu(k) is asymptotically N(0, 1)
    whatever the colour of u (the bound is z/sqrt(N)), and the vector of lags has the
    covariance P of the input's own correlations. The test statistic N r' P^+ r is chi^2
    with rank(P) degrees (a sinusoidal input has rank 2 per frequency, so a plain sum of
    squares would be far from chi^2). ``extra_cov`` adds a known covariance of the lags
    (e.g. from parameters the model takes as measured). Returns (ccf, bound at ``level``,
    p-value).
    """
    n = sum(min(e.size, u.size) for e, u in zip(e_segs, u_segs, strict=True))
    r = pooled_ccf(e_segs, u_segs, maxlag)
    bound = float(stats.norm.ppf(0.5 + level / 2) / np.sqrt(max(n, 1)))
    ru = np.r_[1.0, pooled_acf([np.asarray(u, float) for u in u_segs], 2 * maxlag)]
    m = r.size
    P = ru[np.abs(np.subtract.outer(np.arange(m), np.arange(m)))] / max(n, 1)
    if extra_cov is not None:
        P = P + extra_cov
    w, V = np.linalg.eigh(P)
    keep = w > 1e-6 * w.max()
    z = V[:, keep].T @ r
    q = float(np.sum(z**2 / w[keep]))
    return r, bound, float(stats.chi2.sf(q, int(keep.sum())))


# ----------------------------------------------------------------------------- regression


def gram_pinv(X: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """(X'X)^+ by an eigen-decomposition of the small Gram matrix, columns scaled to unit
    norm first (LAPACK on the tall X is avoided: it is slow under threaded BLAS)."""
    X = np.atleast_2d(X)
    sc = np.sqrt(np.einsum("ij,ij->j", X, X))
    sc[sc == 0] = 1.0
    G = (X.T @ X) / np.outer(sc, sc)
    w, V = np.linalg.eigh(G)
    keep = w > rcond * max(w.max(), 1e-300)
    inv = (V[:, keep] / w[keep]) @ V[:, keep].T
    return inv / np.outer(sc, sc)


def lsq(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of y (n,) or (n, m) on X (n, k) via the normal equations
    with a pseudo-inverse of the scaled Gram matrix."""
    return gram_pinv(X) @ (X.T @ y)


def projector(B: np.ndarray) -> np.ndarray:
    """M with coefficients = M @ x for the least-squares projection on the columns of B."""
    return gram_pinv(B) @ B.T


def hac_meat(scores: Segments, bandwidth: int | None = None) -> np.ndarray:
    """Newey-West (Bartlett) long-run covariance of score rows (n_s, k), summed over segments
    (no lag product crosses a segment end): statsmodels ``S_hac_simple`` per segment, with
    ``bandwidth`` lags or (None) its automatic floor(4 (n_s/100)^(2/9)) of each segment."""
    return sum(S_hac_simple(np.asarray(g, float), nlags=bandwidth) for g in scores)


def hac_cov(J_segs: Segments, r_segs: Segments, bandwidth: int | None = None) -> np.ndarray:
    """Sandwich covariance (J'J)^-1 S (J'J)^-1 of least-squares parameters, S Newey-West on
    the scores J_t r_t (per segment). J_segs: (n_s, k) Jacobians of the residual."""
    JtJ = sum(J.T @ J for J in J_segs)
    scores = [J * r[:, None] for J, r in zip(J_segs, r_segs, strict=True)]
    S = hac_meat(scores, bandwidth)
    inv = np.linalg.pinv(JtJ)
    return inv @ S @ inv


def holm(pvals: Sequence[float]) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (same order as given); a NaN p-value (an undefined
    test) counts as 1. Equal to statsmodels ``multipletests(method="holm")``, which is not
    called: its Holm branch runs ``gc.collect()``, 0.2 s a call in identify."""
    p = np.asarray(pvals, float)
    m = p.size
    if m == 0:
        return p
    order = np.argsort(p, kind="stable")
    adj = np.empty(m)
    running = 0.0
    for i, j in enumerate(order):
        running = max(running, min(1.0, (m - i) * p[j]))
        adj[j] = running
    return adj


def wald_p(beta: np.ndarray, cov: np.ndarray) -> float:
    """p-value of the Wald test beta = 0 (chi^2 with len(beta) degrees)."""
    beta = np.atleast_1d(beta)
    try:
        stat = float(beta @ np.linalg.solve(np.atleast_2d(cov), beta))
    except np.linalg.LinAlgError:
        return 1.0
    return float(stats.chi2.sf(max(stat, 0.0), beta.size))


def bic(rss: float, n: int, k: int) -> float:
    """Gaussian BIC n log(rss/n) + k log n (rss of whitened residuals)."""
    return float(n * np.log(max(rss, 1e-300) / n) + k * np.log(n))


def nrmse(y: Segments, yhat: Segments) -> float:
    """||y - yhat|| / ||y - mean(y)|| over all segments (MATLAB ``compare``: fit = 1 - NRMSE)."""
    yy = np.concatenate([np.asarray(a) for a in y])
    yh = np.concatenate([np.asarray(a) for a in yhat])
    den = np.linalg.norm(yy - yy.mean())
    return float(np.linalg.norm(yy - yh) / den) if den > 0 else float("nan")


# ----------------------------------------------------------------------------- spectra


@dataclass(frozen=True)
class SpectralPeak:
    f_hz: float
    ratio: float  # peak PSD over the smooth background
    p_value: float  # chi^2 tail of the averaged periodogram against the background
    width_hz: float  # half-power width of the excess


def pooled_psd(segs: Segments, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Welch PSD averaged over segments (Hann, 50 % overlap); returns (f, psd, dof)."""
    acc = None
    dof = 0
    for s in segs:
        if s.size < nperseg:
            continue
        f, p = signal.welch(s, fs, nperseg=nperseg, detrend="constant")
        nwin = 1 + (s.size - nperseg) // (nperseg // 2)
        acc = p * nwin if acc is None else acc + p * nwin
        dof += nwin
    if acc is None:
        f, p = signal.welch(np.concatenate(segs), fs, nperseg=min(nperseg, sum(map(len, segs))))
        return f, p, 2
    # Welch with 50 % overlap Hann: about 1.9 effective degrees per window (Percival & Walden)
    return f, acc / dof, max(2, int(1.9 * dof))


def psd_peaks(
    segs: Segments,
    fs: float,
    nperseg: int,
    alpha: float = 0.01,
    fmin: float = 0.0,
    exclude: Sequence[float] = (),
    exclude_width: float = 1.0,
    smooth_bins: int = 9,
) -> tuple[list[SpectralPeak], np.ndarray, np.ndarray]:
    """Peaks of the pooled residual PSD above a running-median background.

    Each bin of the averaged periodogram is chi^2_dof/dof times its expectation; a bin is a
    peak if its Bonferroni-corrected tail probability against the background is < ``alpha``.
    Bins within ``exclude_width`` Hz of the frequencies in ``exclude`` (forcing harmonics) are
    ignored. Returns (peaks, f, psd).
    """
    f, p, dof = pooled_psd(segs, fs, nperseg)
    half = smooth_bins // 2
    pad = np.pad(np.log(p + 1e-300), half, mode="edge")
    bg = np.exp(np.array([np.median(pad[i : i + smooth_bins]) for i in range(p.size)]))
    # the median of chi^2_dof/dof is below 1: correct the background to the mean
    bg = bg / (stats.chi2.median(dof) / dof)
    # the lowest and highest bins are distorted (per-run mean/trend removal, half the
    # degrees of freedom at DC and Nyquist): search from 3 bins to 2 bins short of Nyquist
    df = f[1] - f[0]
    mask = (f >= max(fmin, 3 * df)) & (f <= f[-1] - 2 * df)
    for fx in exclude:
        mask &= np.abs(f - fx) > exclude_width
    ratio = p / bg
    pv = stats.chi2.sf(ratio * dof, dof)
    m = max(int(mask.sum()), 1)
    sig = mask & (pv * m < alpha)
    peaks: list[SpectralPeak] = []
    i = 0
    idx = np.flatnonzero(sig)
    used = np.zeros(f.size, bool)
    for i in idx[np.argsort(-ratio[idx])]:
        if used[max(0, i - 2) : i + 3].any():
            continue
        lo = i
        while lo > 0 and ratio[lo - 1] > 0.5 * ratio[i]:
            lo -= 1
        hi = i
        while hi < f.size - 1 and ratio[hi + 1] > 0.5 * ratio[i]:
            hi += 1
        used[lo : hi + 1] = True
        peaks.append(
            SpectralPeak(
                float(f[i]), float(ratio[i]), float(min(1.0, pv[i] * m)), float(f[hi] - f[lo])
            )
        )
    return peaks, f, p
