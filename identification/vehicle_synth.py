"""A vehicle-test log made the way a real one is: a smooth steering signal driven through the
single track at a FINE rate (1 kHz, input held over 1 ms: effectively continuous), then
SAMPLED at the log rate, with white sensor noise and optional effects. The identification
holds the logged input over the log's sample interval, so this generator is not the
identifier's discretisation (tests of the rate, item 1 of issue #13)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import signal

from aerohandling.measurements.bundle import FORMAT, Bundle, Run

from .synth import Synthetic
from .vehicle_plant import G, PlantParams, simulate_vehicle

TRUE = PlantParams(wheelbase=2.65, a=1.113, k2=1.113 * 1.537, steering_ratio=15.0, cf=60.0, cr=90.0)
NOISE = {"r": 0.002, "ay": 0.15, "beta": 0.002, "p": 0.003, "q": 0.003}  # white, SI [est]


def vehicle_log(
    seed: int = 0,
    *,
    params: PlantParams = TRUE,
    duration: float = 60.0,
    fs: float = 100.0,
    fs_fine: float = 1000.0,
    steer_rms_deg: float = 6.0,
    v_mean: float = 15.0,
    v_amp: float = 7.0,
    bank: float = 0.0,
    sensor: dict | None = None,
    declared: dict | None = None,
    outputs: tuple[str, ...] = ("r", "ay"),
    noise: dict | None = None,
) -> Synthetic:
    """The log; ``sensor`` effects: ``r_bias``, ``ay_bias``, ``dsw_offset`` (logged angle =
    true + offset), ``ay_lag`` (s), ``e_p`` (r_meas += e_p p), ``r_bias_est_only`` (a yaw-rate
    bias in the first 70 % only). ``declared`` goes into the sidecar ``vehicle`` section."""
    rng = np.random.default_rng(seed)
    sensor = dict(sensor or {})
    nz = dict(NOISE)
    nz.update(noise or {})
    q = int(round(fs_fine / fs))
    n_f = int(duration * fs_fine)
    t_f = np.arange(n_f) / fs_fine
    v = v_mean + v_amp * np.sin(2 * np.pi * t_f / 40.0 + rng.uniform(0, 6.3))
    sos = signal.butter(2, 0.8 / (fs_fine / 2), output="sos")
    dsw = signal.sosfiltfilt(sos, rng.standard_normal(n_f))
    dsw = dsw / np.std(dsw) * np.radians(steer_rms_deg)
    out = simulate_vehicle(params, dsw, v, fs_fine, bank)
    # roll and pitch rate of the body [est]: roll angle ~ 0.06 rad per g of ay through a
    # first-order roll mode (0.15 s), pitch ~ from ax; plus road noise
    phi = signal.lfilter(
        [1 - math.exp(-1 / (0.15 * fs_fine))],
        [1, -math.exp(-1 / (0.15 * fs_fine))],
        0.06 / G * out["ay"],
    )
    p = (
        np.gradient(phi, 1 / fs_fine)
        + signal.sosfiltfilt(
            signal.butter(2, 3.0 / (fs_fine / 2), output="sos"), rng.standard_normal(n_f)
        )
        * 0.01
    )
    ax = np.gradient(v, 1 / fs_fine)
    qrate = np.gradient(0.01 / G * ax, 1 / fs_fine)
    sl = slice(0, n_f, q)
    t = t_f[sl]
    n = t.size
    sig = {
        "v": v[sl] + rng.standard_normal(n) * 0.02,
        "delta_sw": dsw[sl] + sensor.get("dsw_offset", 0.0),
        "r": out["r"][sl].copy(),
        "ay": out["ay"][sl].copy(),
        "ax": ax[sl] + rng.standard_normal(n) * 0.05,
        "beta": out["beta"][sl].copy(),
        "p": p[sl].copy(),
        "q": qrate[sl].copy(),
    }
    sig["r"] += sensor.get("r_bias", 0.0) + sensor.get("e_p", 0.0) * sig["p"]
    if "r_bias_est_only" in sensor:
        sig["r"][: int(0.7 * n)] += sensor["r_bias_est_only"]
    sig["ay"] += sensor.get("ay_bias", 0.0)
    if sensor.get("ay_lag"):
        a = math.exp(-1 / (fs * sensor["ay_lag"]))
        sig["ay"] = signal.lfilter([1 - a], [1, -a], sig["ay"], zi=[a * sig["ay"][0]])[0]
    if sensor.get("yaw_gust"):
        # a coloured yaw-moment disturbance (aero gusts): a narrow band (centre fn Hz,
        # damping 0.05) of yaw acceleration through the yaw dynamics (~1/s), rms given on r
        fn, rms = sensor["yaw_gust"]
        wn = 2 * np.pi * fn
        bq, aq = signal.bilinear([wn], [1, 2 * 0.05 * wn, wn**2], fs)
        g = signal.lfilter(bq, aq, np.random.default_rng(seed + 999).standard_normal(n + 2000))
        g = g[2000:] / np.std(g[2000:]) * rms
        sig["r"] += g
        sig["ay"] += g * np.mean(v)  # the body yaw in the turn: ay ~ v r of the gust
    for k in ("r", "ay", "beta", "p", "q"):
        sig[k] = sig[k] + rng.standard_normal(n) * nz[k]
    keep = ["v", "delta_sw", *outputs, "ax"]
    if "p" in sensor or sensor.get("e_p"):
        keep += ["p", "q"]
    sig = {k: sig[k] for k in keep if k in sig}
    units = {
        "v": "m/s",
        "delta_sw": "rad",
        "r": "rad/s",
        "ay": "m/s^2",
        "ax": "m/s^2",
        "beta": "rad",
        "p": "rad/s",
        "q": "rad/s",
    }
    meta = {"t": {"unit": "s"}}
    for k in sig:
        meta[k] = {"unit": units[k], "role": "input" if k in ("v", "delta_sw") else "output"}
    veh = {"name": "synthetic single track (1 kHz, sampled)", "wheelbase_m": params.wheelbase}
    veh.update(declared or {})
    desc = f"synthetic vehicle log sampled from 1 kHz, sensor {sensor}, bank {bank}"
    side = {
        "format": FORMAT,
        "kind": "vehicle_test",
        "description": desc,
        "sample_rate_hz": fs,
        "signals": meta,
        "vehicle": veh,
    }
    b = Bundle(
        Path("vehicle_log.csv"),
        Path("vehicle_log.json"),
        "vehicle_test",
        desc,
        fs,
        meta,
        {},
        veh,
        {"0": Run("0", t, sig, {})},
        side,
    )
    truth = {"steering_ratio": params.steering_ratio, "cf": params.cf, "cr": params.cr}
    return Synthetic(b, "single_track", None, truth, "r")


def with_params(**kw) -> PlantParams:
    return replace(TRUE, **kw)
