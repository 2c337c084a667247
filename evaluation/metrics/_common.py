"""Shared input validation, filtering, resampling and spectral helpers for the metrics.

Every public metric validates its inputs with these helpers, so the error messages are uniform:
a ``ValueError`` whose text starts with the argument's name.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from scipy import signal

G0 = 9.80665
"""Standard gravity (m/s^2, ISO 80000-3): the 'g' of every metric reported in g."""

DEG = math.pi / 180.0
"""One degree in radians."""


def as_signal(x, name: str, min_len: int = 2) -> np.ndarray:
    """``x`` as a 1-D finite float64 array of at least ``min_len`` samples, else ValueError."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from None
    if a.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {a.shape}")
    if a.size < min_len:
        raise ValueError(f"{name} needs at least {min_len} samples, got {a.size}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name} must be finite (first non-finite sample at index {bad})")
    return a


def signals(min_len: int = 2, **named) -> tuple[np.ndarray, ...]:
    """Validate several signals (keyword name -> array) and require equal lengths."""
    arrays = tuple(as_signal(v, k, min_len) for k, v in named.items())
    lengths = {k: a.size for k, a in zip(named, arrays, strict=True)}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k}={n}" for k, n in lengths.items())
        raise ValueError(f"{next(iter(named))} and the other signals differ in length ({desc})")
    return arrays


def check_fs(fs) -> float:
    """Sampling rate (Hz): a finite number > 0."""
    try:
        f = float(fs)
    except (TypeError, ValueError):
        raise ValueError(f"fs must be a number (Hz), got {fs!r}") from None
    if not math.isfinite(f) or f <= 0.0:
        raise ValueError(f"fs must be finite and > 0 (Hz), got {fs!r}")
    return f


def check_number(
    value,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """A finite float in [lo, hi] (open ends where asked), else ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    bad_lo = v <= lo if lo_open else v < lo
    bad_hi = v >= hi if hi_open else v > hi
    if bad_lo or bad_hi:
        lb, rb = ("(" if lo_open else "["), (")" if hi_open else "]")
        raise ValueError(f"{name} must be in {lb}{lo:g}, {hi:g}{rb}, got {v:g}")
    return v


def check_int(value, name: str, lo: int, hi: int | None = None) -> int:
    """An integer in [lo, hi]."""
    try:
        ok = not isinstance(value, bool) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        raise ValueError(f"{name} must be in [{lo}, {hi if hi is not None else 'inf'}], got {v}")
    return v


def check_band(band: Sequence[float], fs: float, name: str = "band") -> tuple[float, float]:
    """A frequency band (lo, hi) in Hz with 0 <= lo < hi <= fs/2."""
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lo, hi) in Hz, got {band!r}") from None
    nyq = 0.5 * fs
    if not (math.isfinite(lo) and math.isfinite(hi)) or not 0.0 <= lo < hi <= nyq * (1 + 1e-12):
        raise ValueError(f"{name} must satisfy 0 <= lo < hi <= fs/2 = {nyq:g} Hz, got {band!r}")
    return lo, min(hi, nyq)


def _butter(order: int, wn: float | tuple[float, float], btype: str, fs: float) -> np.ndarray:
    """The Butterworth SOS of a design (a copy: scipy's sosfilt wants it writable)."""
    return _butter_design(order, wn, btype, fs).copy()


@functools.lru_cache(maxsize=128)
def _butter_design(order: int, wn: float | tuple[float, float], btype: str, fs: float):
    # computed once: every run filters with the same few designs
    return signal.butter(order, wn, btype=btype, fs=fs, output="sos")


def zero_phase_filter(
    x: np.ndarray, fs: float, band: tuple[float, float], order: int, name: str = "band"
) -> np.ndarray:
    """Zero-phase Butterworth filter (``butter`` in SOS form, ``sosfiltfilt``) of ``x``.

    ``band = (lo, hi)`` in Hz: lo == 0 gives a low-pass at hi, hi == fs/2 a high-pass at lo,
    both a band-pass, (0, fs/2) returns ``x`` unchanged. Forward-backward filtering squares the
    magnitude response: the filtered gain at a band edge is 1/2 (-6 dB), not 1/sqrt(2).
    """
    lo, hi = check_band(band, fs, name)
    nyq = 0.5 * fs
    if lo == 0.0 and hi >= nyq:
        return x.copy()
    if lo == 0.0:
        sos = _butter(order, hi, "lowpass", fs)
    elif hi >= nyq:
        sos = _butter(order, lo, "highpass", fs)
    else:
        sos = _butter(order, (lo, hi), "bandpass", fs)
    padlen = min(x.size - 1, 3 * (2 * sos.shape[0] + 1))
    return signal.sosfiltfilt(sos, x, padlen=padlen)


def resample_uniform(
    x: np.ndarray, fs: float, fs_new: float, antialias: bool = True, order: int = 4
) -> np.ndarray:
    """Resample ``x`` (rate ``fs``) onto the grid t_k = k / fs_new, k = 0.. within the record.

    With ``antialias`` the signal is first low-passed (zero-phase Butterworth of ``order``) at
    3/7 of the new rate when that is below fs/2; the samples at the new instants are then read
    by linear interpolation (exact samples when fs / fs_new is an integer).
    """
    if antialias and fs_new * 3.0 / 7.0 < 0.5 * fs:
        x = zero_phase_filter(x, fs, (0.0, fs_new * 3.0 / 7.0), order)
    n_new = int(math.floor((x.size - 1) * fs_new / fs + 1e-9)) + 1
    pos = np.arange(n_new) * (fs / fs_new)  # fractional sample index of each new instant
    ratio = fs / fs_new
    if abs(ratio - round(ratio)) < 1e-12:
        return x[:: int(round(ratio))][:n_new].copy()
    return np.interp(pos, np.arange(x.size), x)


def welch_nperseg(n: int, fs: float, segment_s: float, name: str = "segment_s") -> int:
    """Welch segment length in samples: ``segment_s`` seconds, at most the record."""
    seg = check_number(segment_s, name, 0.0, lo_open=True)
    return int(max(8, min(n, round(seg * fs))))


def band_mask(f: np.ndarray, lo: float, hi: float, nyq: float) -> np.ndarray:
    """Bins with lo <= f < hi (hi inclusive when it is the Nyquist frequency)."""
    return (f >= lo) & ((f < hi) | ((hi >= nyq) & (f <= hi)))


def rms(x: np.ndarray, remove_mean: bool = False) -> float:
    """Root mean square of ``x`` (of ``x - mean(x)`` when ``remove_mean``)."""
    if remove_mean:
        x = x - x.mean()
    return float(np.sqrt(np.mean(x * x)))


def derivative(x: np.ndarray, fs: float, cutoff_hz: float | None) -> np.ndarray:
    """Time derivative by central differences (``np.gradient``), optionally after a zero-phase
    2nd-order Butterworth low-pass at ``cutoff_hz``."""
    if cutoff_hz is not None:
        c = check_number(cutoff_hz, "cutoff_hz", 0.0, 0.5 * fs, lo_open=True, hi_open=True)
        x = zero_phase_filter(x, fs, (0.0, c), 2)
    return np.gradient(x, 1.0 / fs)
