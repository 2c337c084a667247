"""Calibration of a configuration's wake-fluctuation spectra to measured loads.

:func:`calibrate` fits the component parameters of a
:class:`~aerohandling.aero_models.fluctuation.FluctuationConfig` to a ``load_time_series``
bundle (``data/FORMAT.md``): least squares on band-averaged Welch auto- and cross-spectra.
The model side (spectral matrix of the shaping filters) is ``aerohandling.aero_models``'s; the
data side and the fit live here, with the rest of the identification.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import optimize, signal

from aerohandling.aero_models.fluctuation import (
    CHANNELS,
    LOAD_CHANNELS,
    FluctuationConfig,
    Scale,
    build_blocks,
    load_fluctuation_config,
    load_scale,
    spectral_matrix,
)
from aerohandling.core.config import Quantity
from aerohandling.measurements.bundle import Bundle, BundleError, check_identifiable, load_bundle


def _spectrum_paths(cfg: FluctuationConfig, with_pressures: bool) -> list[tuple[str, ...]]:
    mode_paths = [("antisymmetric",)]
    if with_pressures:
        mode_paths += [("symmetric",), ("local", "Cp")]
    mode_paths += [("local", ch) for ch in LOAD_CHANNELS]
    out = []
    for mp in mode_paths:
        spec: Any = cfg
        for key in mp:
            spec = getattr(spec, key)
        for i, comp in enumerate(spec.components):
            out.append((*mp, "components", str(i), "rms"))
            out.append((*mp, "components", str(i), "st"))
            if comp.zeta is not None:
                out.append((*mp, "components", str(i), "zeta"))
    return out


def _get(d: Any, path: Sequence[str]) -> Any:
    for key in path:
        d = d[int(key)] if isinstance(d, (list, tuple)) else d[key]
    return d


def _welch_matrix(
    runs: Sequence[np.ndarray], fs: float, nperseg: int
) -> tuple[np.ndarray, np.ndarray]:
    """Welch CSD matrix averaged over runs: runs[i] (n_ch, n); returns f, S (F, n_ch, n_ch)."""
    acc = None
    weight = 0
    for x in runs:
        nseg = min(nperseg, x.shape[1])
        f, s = signal.csd(x[:, None, :], x[None, :, :], fs=fs, nperseg=nseg, axis=-1)
        s = np.conj(np.moveaxis(s, -1, 0))  # scipy: conj(X_a) X_b; want E[X_a conj(X_b)]
        w = x.shape[1]
        acc = s * w if acc is None else acc + s * w
        weight += w
    return f, acc / weight  # type: ignore[operator]


def calibrate(
    bundle: Any,
    template: FluctuationConfig | str = "baseline",
    *,
    name: str | None = None,
    scale: Scale | str | None = None,
    balance: bool = False,
    nperseg: int | None = None,
    st_range: tuple[float, float] = (0.003, 0.4),
    n_bands: int = 24,
) -> FluctuationConfig:
    """Fit a configuration's spectra to a measured ``load_time_series`` bundle.

    Least squares over the template's component parameters (log rms, log St, log zeta) and
    mode gains: log of band-averaged Welch auto-spectra plus the real and imaginary parts of the
    cross-spectra normalised by sqrt(S_aa S_bb) (coherency), in ``n_bands`` log bands over
    ``st_range``. Model spectra are those of the process sampled at the bundle's rate. Without
    pressure channels (``p_L1``, ``p_R1``) |g_Y| stays at the template value (only g_Y^2 S_a
    is observable) and the pressure-only components are kept. Means are taken from the data.

    Args:
        bundle: a :class:`aerohandling.measurements.bundle.Bundle` or a path to one.
        template: starting configuration and model structure.
        scale: geometry; default from the bundle's ``body`` (L_m, A_m2) and ``U_mps``.
        balance: include the scale's balance mode in the model (needs a scale with one).
    Returns:
        A new :class:`FluctuationConfig` whose fitted values carry the bundle as source.
    """
    bnd = bundle if isinstance(bundle, Bundle) else load_bundle(bundle)
    where = str(bnd.path)
    if bnd.kind != "load_time_series":
        raise BundleError(f"{where}: calibrate needs kind 'load_time_series', got '{bnd.kind}'")
    check_identifiable(bnd)  # a constant load channel: nothing to fit
    tmpl = (
        template if isinstance(template, FluctuationConfig) else load_fluctuation_config(template)
    )
    U = float(bnd.body.get("U_mps") or next(iter(bnd.runs.values())).meta.get("U_mps", 0.0))
    if not U > 0:
        raise BundleError(f"{where}: body.U_mps (or runs.*.U_mps) missing or not positive")
    if scale is None:
        try:
            L, A = float(bnd.body["L_m"]), float(bnd.body["A_m2"])
        except (KeyError, TypeError, ValueError):
            raise BundleError(f"{where}: body needs numeric L_m and A_m2") from None
        src = f"{Path(where).name} body"
        sc = Scale(
            name="bundle",
            length=Quantity(value=L, unit="m", source=src),
            area=Quantity(value=A, unit="m^2", source=src),
            speed=Quantity(value=U, unit="m/s", source=src),
        )
    else:
        sc = scale if isinstance(scale, Scale) else load_scale(scale)
    fs = bnd.sample_rate_hz
    rho = float(bnd.body.get("rho_kgm3", 1.2))
    with_p = all(p in bnd.signals for p in ("p_L1", "p_R1"))
    names = list(CHANNELS if with_p else LOAD_CHANNELS)
    q = 0.5 * rho * U * U
    runs = []
    for run in bnd.runs.values():
        rows = []
        for ch in names:
            key = ch if ch in LOAD_CHANNELS else "p_" + ch[3:]
            x = run.signals[key]
            if key.startswith("p_") and bnd.signals[key].get("unit", "1") == "Pa":
                x = x / q
            rows.append(x)
        runs.append(np.vstack(rows))
    f_unit = U / sc.sqrt_area
    if nperseg is None:
        want = int(2 ** math.ceil(math.log2(fs / (0.5 * st_range[0] * f_unit))))
        shortest = min(r.shape[1] for r in runs)
        nperseg = max(64, min(want, 2 ** int(math.log2(max(shortest // 4, 64)))))
    f, s_meas = _welch_matrix(runs, fs, nperseg)
    lo, hi = st_range[0] * f_unit, min(st_range[1] * f_unit, 0.45 * fs)
    if balance:
        if sc.balance is None:
            raise ValueError(f"scale '{sc.name}' has no balance mode")
        hi = min(max(hi, 1.5 * sc.balance.f_n.value), 0.45 * fs)
    lo = max(lo, 2 * f[1])
    edges = np.geomspace(lo, hi, n_bands + 1)
    band_of = np.digitize(f, edges) - 1
    keep = (band_of >= 0) & (band_of < n_bands)
    # at most 16 bins per band for the model (the band means of the data use every bin)
    thin = np.zeros_like(keep)
    for b in range(n_bands):
        ix = np.flatnonzero(keep & (band_of == b))
        thin[ix[np.linspace(0, ix.size - 1, min(ix.size, 16)).astype(int)] if ix.size else ix] = (
            True
        )
    used = [b for b in range(n_bands) if np.any(keep & (band_of == b))]
    f_fit = f[thin]
    b_fit = band_of[thin]

    def band_avg(s: np.ndarray, bands: np.ndarray) -> np.ndarray:
        return np.stack([s[bands == b].mean(axis=0) for b in used])

    sm = band_avg(s_meas[keep], band_of[keep])
    n = len(names)
    auto = np.stack([sm[:, i, i].real for i in range(n)], axis=1)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    norm = np.stack([np.sqrt(auto[:, i] * auto[:, j]) for i, j in pairs], axis=1)

    base = tmpl.model_dump(mode="python")
    # gain signs from the data (cross-spectra of loads with the CY channel or pressures)
    paths = _spectrum_paths(tmpl, with_p)
    gain_keys = ["CY", "CMZ", "CMX"] if with_p else ["CMZ", "CMX"]
    signs = {k: math.copysign(1.0, base["gains"][k]["value"] or 1.0) for k in LOAD_CHANNELS}
    low = slice(0, max(1, len(used) // 2))
    if with_p:
        anti = sm[low, 3, :3].real.mean(axis=0) - sm[low, 4, :3].real.mean(axis=0)
        for k, v in zip(LOAD_CHANNELS, anti, strict=True):
            if v != 0:
                signs[k] = math.copysign(1.0, v)
    else:
        for k, j in (("CMZ", 1), ("CMX", 2)):
            v = sm[low, 0, j].real.mean()
            if v != 0:
                signs[k] = signs["CY"] * math.copysign(1.0, v)
    x0 = []
    for p in paths:
        v = _get(base, p)["value"]
        x0.append(math.log(max(v, 1e-6)))
    for k in gain_keys:
        x0.append(math.log(max(abs(base["gains"][k]["value"]), 1e-6)))
    x0 = np.array(x0)
    bounds_lo = np.full(x0.size, -np.inf)
    bounds_hi = np.full(x0.size, np.inf)
    for i, p in enumerate(paths):
        if p[-1] == "st":
            bounds_lo[i], bounds_hi[i] = math.log(1e-4), math.log(5.0)
        elif p[-1] == "zeta":
            bounds_lo[i], bounds_hi[i] = math.log(0.05), math.log(3.0)
        else:
            bounds_lo[i], bounds_hi[i] = math.log(1e-7), math.log(1.0)
    x0 = np.clip(x0, bounds_lo + 1e-9, bounds_hi - 1e-9)

    def build(x: np.ndarray, source: str | None = None) -> FluctuationConfig:
        d = tmpl.model_dump(mode="python")
        for p, v in zip(paths, x, strict=False):
            qd = _get(d, p)
            qd["value"] = math.exp(v)
            if source:
                qd.update(source=source, estimate=False, note=None)
        for k, v in zip(gain_keys, x[len(paths) :], strict=True):
            d["gains"][k]["value"] = signs[k] * math.exp(v)
            if source:
                d["gains"][k].update(source=source, estimate=False, note=None)
        if not with_p:
            d["gains"]["CY"]["value"] = signs["CY"] * abs(d["gains"]["CY"]["value"])
        return FluctuationConfig.model_validate(d)

    def model(x: np.ndarray) -> np.ndarray:
        blocks = build_blocks(build(x), U, sc, balance=balance, pressures=with_p)
        return band_avg(spectral_matrix(blocks, f_fit, 1 / fs), b_fit)

    def residual(x: np.ndarray) -> np.ndarray:
        s = model(x)
        r_auto = np.log(np.stack([s[:, i, i].real for i in range(n)], axis=1) / auto)
        r_re = np.stack([(s[:, i, j].real - sm[:, i, j].real) for i, j in pairs], axis=1) / norm
        r_im = np.stack([(s[:, i, j].imag - sm[:, i, j].imag) for i, j in pairs], axis=1) / norm
        return np.concatenate([r_auto.ravel(), r_re.ravel(), r_im.ravel()])

    fit = optimize.least_squares(residual, x0, bounds=(bounds_lo, bounds_hi), x_scale=1.0)
    source = f"calibrated to {Path(where).name} (Welch nperseg={nperseg}, least squares on log-PSD)"
    out = build(fit.x, source)
    d = out.model_dump(mode="python")
    d["name"] = name or f"{tmpl.name}_calibrated"
    d["description"] = f"{tmpl.description} Calibrated to {Path(where).name}.".strip()
    for i, ch in enumerate(names):
        mean = float(np.mean(np.concatenate([r[i] for r in runs])))
        d["mean"][ch] = {"value": mean, "unit": "1", "source": f"mean of {Path(where).name}"}
    return FluctuationConfig.model_validate(d)
