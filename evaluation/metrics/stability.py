"""Straight-line stability: SDLP, yaw-rate / lateral-acceleration / yaw-acceleration RMS,
steering-wheel reversal rate and high-frequency steering.

Steering entropy, also a straight-line measure, is in :mod:`.entropy`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from aerohandling.core.signals import sdlp as _sdlp

from ._common import (
    DEG,
    band_mask,
    check_band,
    check_fs,
    check_int,
    check_number,
    derivative,
    resample_uniform,
    rms,
    signals,
    welch_nperseg,
    zero_phase_filter,
)

REVERSAL_GAP_RANGE = (0.1 * DEG, 3.0 * DEG)
"""Admissible reversal gaps (rad): 0.1-3 deg, the range studied by Markkula & Engstrom 2006."""


def sdlp(y, fs: float, resample_hz: float | None = None) -> float:
    """Standard deviation of lateral position (SDLP), m.

    ``y`` lateral offset in the lane (m), ``fs`` Hz. The population standard deviation
    (``np.std``, ddof = 0) over the record. ``resample_hz`` (e.g. 2.0, the sampling of the
    standard on-the-road driving test, O'Hanlon 1984 / Verster & Roth 2011) first point-samples
    ``y`` at that rate (linear interpolation, no anti-alias filter: an instrument sampling the
    position at 2 Hz). A 2.4 cm change is the usual threshold of relevance (domain §4).
    """
    (yy,) = signals(y=y)
    fs = check_fs(fs)
    if resample_hz is not None:
        r = check_number(resample_hz, "resample_hz", 0.0, fs, lo_open=True)
        yy = resample_uniform(yy, fs, r, antialias=False)
        if yy.size < 2:
            raise ValueError(f"resample_hz={r:g} leaves fewer than 2 samples in y")
    return _sdlp(yy)


def yaw_rate_rms(r, fs: float, remove_mean: bool = False) -> float:
    """RMS yaw rate, rad/s (``r`` in rad/s); ``remove_mean`` gives the standard deviation."""
    (rr,) = signals(r=r)
    check_fs(fs)
    return rms(rr, remove_mean)


def lateral_acceleration_rms(a_y, fs: float, remove_mean: bool = False) -> float:
    """RMS lateral acceleration, m/s^2 (``a_y`` in m/s^2); ``remove_mean``: the std."""
    (a,) = signals(a_y=a_y)
    check_fs(fs)
    return rms(a, remove_mean)


def yaw_acceleration_rms(r, fs: float, cutoff_hz: float | None = None) -> float:
    """RMS yaw acceleration, rad/s^2.

    dr/dt by ``np.gradient`` (central differences) of ``r`` (rad/s), optionally after a
    zero-phase 2nd-order Butterworth low-pass at ``cutoff_hz`` (Hz).
    """
    (rr,) = signals(min_len=3, r=r)
    fs = check_fs(fs)
    return rms(derivative(rr, fs, cutoff_hz))


@dataclass(frozen=True)
class Reversals:
    """Steering-wheel reversals: ``count`` = ``up`` + ``down``; ``rate_per_min`` = count per
    minute of record (``duration`` s); ``gap`` rad, ``cutoff_hz`` the low-pass used."""

    count: int
    up: int
    down: int
    rate_per_min: float
    duration: float
    gap: float
    cutoff_hz: float


def _stationary_points(x: np.ndarray) -> np.ndarray:
    """Indices of the local extremes of ``x``: where the sign of the first difference flips
    (flat stretches are skipped, the extreme is placed at the start of the new slope)."""
    d = np.sign(np.diff(x))
    nz = np.flatnonzero(d)
    if nz.size < 2:
        return np.empty(0, dtype=int)
    flips = np.flatnonzero(d[nz[1:]] != d[nz[:-1]])
    return nz[flips + 1]


def _count_up(theta: np.ndarray, gap: float) -> int:
    """Upward reversals (Markkula & Engstrom 2006): from the running reference k, a later
    stationary point at least ``gap`` above it counts one and becomes the reference; a lower
    one replaces the reference without counting."""
    n = 0
    ref = theta[0]
    for v in theta[1:]:
        if v - ref >= gap:
            n += 1
            ref = v
        elif v < ref:
            ref = v
    return n


def steering_reversals(
    delta_sw,
    fs: float,
    gap: float = 1.0 * DEG,
    cutoff_hz: float = 0.6,
    order: int = 2,
) -> Reversals:
    """Steering-wheel reversals, per SAE J2944 / Markkula & Engstrom (2006).

    Method: (1) ``delta_sw`` (rad) is low-passed with a zero-phase Butterworth of ``order``
    (default 2nd order, ``filtfilt``) at ``cutoff_hz`` (default 0.6 Hz; 2 Hz is the variant
    sensitive to small, cognitive-load corrections, used with small gaps such as 0.1 deg);
    (2) the stationary points (local extremes) of the filtered angle are found from the sign
    changes of its derivative; (3) upward reversals are counted by walking the stationary
    points with a reference that follows new minima and counts (then moves) when a point
    lies at least ``gap`` above it; downward reversals the same with the sign flipped; the
    count is their sum. The rate is count / (record duration in minutes).

    ``gap`` (rad) must lie in 0.1-3 deg. The default 1 deg is an [est] choice for highway
    on-centre driving (literature uses 0.1-3 deg; state the gap with the result).
    """
    (d,) = signals(min_len=4, delta_sw=delta_sw)
    fs = check_fs(fs)
    g = check_number(gap, "gap", REVERSAL_GAP_RANGE[0] * (1 - 1e-9), REVERSAL_GAP_RANGE[1] * 1.001)
    c = check_number(cutoff_hz, "cutoff_hz", 0.0, 0.5 * fs, lo_open=True, hi_open=True)
    order = check_int(order, "order", 1, 8)
    theta = zero_phase_filter(d, fs, (0.0, c), order, "cutoff_hz")
    idx = _stationary_points(theta)
    ext = theta[idx]
    up = _count_up(ext, g) if ext.size else 0
    down = _count_up(-ext, g) if ext.size else 0
    duration = d.size / fs
    return Reversals(up + down, up, down, (up + down) / (duration / 60.0), duration, g, c)


def steering_reversal_rate(
    delta_sw,
    fs: float,
    gap: float = 1.0 * DEG,
    cutoff_hz: float = 0.6,
    order: int = 2,
) -> float:
    """Steering-wheel reversal rate, reversals per minute (see :func:`steering_reversals`)."""
    return steering_reversals(delta_sw, fs, gap, cutoff_hz, order).rate_per_min


def high_frequency_steering(
    delta_sw,
    fs: float,
    band: Sequence[float] = (0.35, 0.6),
    total: Sequence[float] = (0.0, 0.6),
    segment_s: float = 20.0,
) -> float:
    """High-frequency steering component (McLean & Hoffmann 1971; domain reference §4), -.

    Welch PSD of ``delta_sw`` (``scipy.signal.welch``, Hann window, ``segment_s`` long
    segments, 50 % overlap, mean removed per segment): the power in ``band`` (default
    0.35-0.6 Hz) divided by the power in ``total`` (default 0-0.6 Hz), each the sum of the PSD
    over the bins lo <= f < hi (the top edge inclusive at the Nyquist frequency). For two tones
    A1 at f1 in total but not band and A2 at f2 in band: A2^2 / (A1^2 + A2^2).
    """
    (d,) = signals(min_len=8, delta_sw=delta_sw)
    fs = check_fs(fs)
    blo, bhi = check_band(band, fs, "band")
    tlo, thi = check_band(total, fs, "total")
    if blo < tlo or bhi > thi:
        raise ValueError(f"band {band!r} must lie inside total {total!r}")
    nper = welch_nperseg(d.size, fs, segment_s)
    f, pxx = signal.welch(d, fs=fs, window="hann", nperseg=nper, detrend="constant")
    if bhi - blo < f[1] - f[0]:
        raise ValueError(f"band {band!r} is narrower than the PSD resolution: raise segment_s")
    nyq = 0.5 * fs
    p_tot = float(np.sum(pxx[band_mask(f, tlo, thi, nyq)]))
    if p_tot <= 0.0:
        return 0.0
    return float(np.sum(pxx[band_mask(f, blo, bhi, nyq)])) / p_tot
