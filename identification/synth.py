"""Synthetic measurement bundles with a known, injected effect (benchmark and tests).

:func:`forced_oscillation` generates an Ahmed-model shaker campaign from the FUM of
``configs/aero/ahmed_12p5.yaml`` (the same truth as the shipped example), optionally at several
speeds, with white or coloured (turbulence-like AR(2)) noise at a chosen level, and injects one
effect of the FORMAT.md §2 vocabulary. ``added_mass`` is injected by generating from the FUM and
identifying with the QUM; every other effect is added on top of the FUM and identified with
the FUM, so that exactly one thing is missing. ``None`` injects nothing (false-positive runs).

:func:`vehicle_test` generates a speed-varying single-track manoeuvre with a known injected
effect; :func:`load_series` a load time series with a smooth spectrum and an injected feature.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from aerohandling.aero_models.ahmed import load_aero_params
from aerohandling.aero_models.transient import TransientAeroModel
from aerohandling.measurements.bundle import FORMAT, Bundle, Run, forced_oscillation_signals

#: effects the forced-oscillation generator can inject, with (small, large) sizes
FO_EFFECTS: dict[str, tuple[float, float]] = {
    "added_mass": (0.5, 1.0),  # fraction of the seed's c_m = 1.787, c_j = 0.608
    "aero_stiffness": (0.2, 0.5),  # dG0 on (CZ, z/L), static 1.60
    "aero_damping": (0.25, 0.6),  # dG1 on (CZ, z/L), QUM G1 = -2.53
    "time_delay": (0.001, 0.003),  # s, all outputs
    "first_order_lag": (0.001, 0.003),  # s, all outputs
    "sensor_resonance": (80.0, 45.0),  # balance mode fn (Hz), zeta 0.04, all outputs
    "nonlinear_stiffness": (0.0015, 0.004),  # amplitude of k2 (z/L)^2 in CZ at 8 mm
    "offset": (0.0015, 0.004),  # CZ offset of the dynamic runs
    "drift": (0.002, 0.005),  # CZ drift per second within each run
    "coupling": (0.1, 0.3),  # CZ += kappa CMY (balance interaction)
    "periodic_disturbance": (0.0015, 0.004),  # CZ sinusoid at 17.3 Hz, random phase per run
    "coloured_disturbance": (0.003, 0.006),  # CZ band noise (25 Hz, zeta 0.1), rms
}
NOISE_STD = {"CX": 0.0045, "CZ": 0.0064, "CMY": 0.0031}  # the example's static-run levels
INPUT_NOISE = 2e-5
PERIODIC_HZ = 17.3
BAND_HZ, BAND_ZETA = 25.0, 0.1
RES_ZETA = 0.04


@dataclass
class Synthetic:
    bundle: Bundle
    model: str  # base model to identify with
    effect: str | None
    truth: dict[str, float] = field(default_factory=dict)
    channel: str | None = None  # the channel the effect is (mainly) on


def _ar2_noise(rng, n, std, lead=400):
    """Turbulence-like coloured noise: AR(2) with the example's poles, scaled to ``std``."""
    a = np.array([1.0, -0.86, 0.14])
    e = rng.standard_normal(n + lead)
    x = signal.lfilter([1.0], a, e)[lead:]
    return x * std / np.std(signal.lfilter([1.0], a, rng.standard_normal(20000)))


def _zoh(num, den, fs):
    b, a, _ = signal.cont2discrete((num, den), 1.0 / fs, method="zoh")
    return np.ravel(b), np.ravel(a)


def _band_noise(rng, n, fs, f0, zeta, std, lead=2000):
    wn = 2 * np.pi * f0
    b, a = _zoh([2 * zeta * wn, 0.0], [1.0, 2 * zeta * wn, wn**2], fs)
    x = signal.lfilter(b, a, rng.standard_normal(n + lead))[lead:]
    return x * std / np.std(x)


def _chain(effect: str | None, size: float):
    """Continuous measurement-chain response S(s) of the injected effect (or None)."""
    if effect == "time_delay":
        return lambda s: np.exp(-s * size)
    if effect == "first_order_lag":
        return lambda s: 1.0 / (1.0 + s * size)
    if effect == "sensor_resonance":
        wn = 2 * np.pi * size
        return lambda s: wn**2 / (s**2 + 2 * RES_ZETA * wn * s + wn**2)
    return None


def _resonance_filter(x: np.ndarray, fs: float, fn: float, lead: int) -> np.ndarray:
    wn = 2 * np.pi * fn
    b, a = _zoh([wn**2], [1.0, 2 * RES_ZETA * wn, wn**2], fs)
    return signal.lfilter(b, a, x)[lead:]


def forced_oscillation(
    effect: str | None = None,
    size: str = "large",
    noise: str = "coloured",
    level: float = 1.0,
    speeds: tuple[float, ...] = (40.0,),
    seed: int = 0,
    freqs: tuple[float, ...] | None = None,
    cycles: int = 4,
    min_duration: float = 1.0,
    static_duration: float = 1.0,
    fs: float = 400.0,
) -> Synthetic:
    """A synthetic Ahmed shaker campaign with ``effect`` injected (see the module docstring).

    ``size`` is 'small' or 'large' (see :data:`FO_EFFECTS`), ``noise`` 'white' or 'coloured',
    ``level`` scales the example's noise standard deviations. Each dynamic run lasts
    max(``cycles`` periods, ``min_duration``) s. Several speeds use 5 frequencies each.
    """
    if effect is not None and effect not in FO_EFFECTS:
        raise ValueError(f"unknown effect {effect!r}: allowed {sorted(FO_EFFECTS)}")
    rng = np.random.default_rng(seed)
    P = load_aero_params()
    L, A = P.L, P.A
    val = 0.0 if effect is None else FO_EFFECTS[effect][0 if size == "small" else 1]
    model = "qum" if effect == "added_mass" else "fum"
    truth: dict[str, float] = {}
    channel = "CZ"
    if effect == "added_mass":
        from dataclasses import replace

        P = replace(P, c_m=P.c_m * val, c_j=P.c_j * val)
        truth = {"c_m": P.c_m, "c_j": P.c_j}
    tm = TransientAeroModel(P, "fum")
    G0, G1, G2 = tm.coefficients()
    dG0 = np.zeros((2, 2))
    dG1 = np.zeros((2, 2))
    if effect == "aero_stiffness":
        dG0[0, 0] = val
        truth = {"dG0": val}
    if effect == "aero_damping":
        dG1[0, 0] = val
        truth = {"dG1": val}
    chain = _chain(effect, val)
    if effect in ("time_delay", "first_order_lag"):
        truth = {"tau_s": val}
    if effect == "sensor_resonance":
        truth = {"fn_hz": val, "zeta": RES_ZETA}
    k2 = 0.0
    if effect == "nonlinear_stiffness":
        k2 = val / (0.008 / L) ** 2
        truth = {"k2": k2}
    if effect == "offset":
        truth = {"offset": val}
    if effect == "drift":
        truth = {"rate_per_s": val}
    if effect == "coupling":
        truth = {"kappa": val}
    if effect == "periodic_disturbance":
        truth = {"f_hz": PERIODIC_HZ, "amplitude": val}
    if effect == "coloured_disturbance":
        truth = {"fn_hz": BAND_HZ, "std": val}
    if freqs is None:
        freqs = (1, 2, 3, 4, 6, 8, 10, 12) if len(speeds) == 1 else (1, 2, 4, 8, 12)
    runs: dict[str, Run] = {}
    meta: dict[str, dict[str, Any]] = {}
    amp = {"heave": 0.008, "pitch": np.radians(0.878)}
    plan = []
    for motion in ("heave", "pitch"):
        for x in (-1.0, -0.5, 0.5, 1.0):
            plan.append((motion, 0.0, x * amp[motion], speeds[len(speeds) // 2]))
        for U in speeds:
            for f in freqs:
                plan.append((motion, float(f), amp[motion], U))
    lead = 2000
    for k, (motion, f, a, U) in enumerate(plan):
        rid = f"{motion[0]}{k:02d}"
        dur = static_duration if f == 0 else max(cycles / f, min_duration)
        n = int(round(dur * fs))
        t = np.arange(n) / fs
        phase = rng.uniform(0, 2 * np.pi) if f > 0 else 0.0
        w = 2 * np.pi * f
        # motion q = Re(X e^{j w t}) (+ static offset); z/L and theta
        if f == 0:
            q = {"z": np.zeros(n), "theta": np.zeros(n)}
            q["z" if motion == "heave" else "theta"] += a / (L if motion == "heave" else 1.0)
            out = {}
            for i, c in enumerate(("CZ", "CMY")):
                mean = P.CZ_mean if c == "CZ" else P.CMY_mean
                out[c] = mean + G0[i, 0] * q["z"] + G0[i, 1] * q["theta"]
        else:
            inp = 0 if motion == "heave" else 1
            X = (a / (L if motion == "heave" else 1.0)) * np.exp(1j * (phase - np.pi / 2))
            e = np.exp(1j * w * t)
            qv = np.real(X * e)
            q = {"z": qv if inp == 0 else np.zeros(n), "theta": qv if inp == 1 else np.zeros(n)}
            p = 1j * w * L / U
            H = G0 + dG0 + (G1 + dG1) * p + G2 * p**2
            S = chain(1j * w) if chain else 1.0
            out = {}
            for i, c in enumerate(("CZ", "CMY")):
                mean = P.CZ_mean if c == "CZ" else P.CMY_mean
                out[c] = mean + np.real(S * H[i, inp] * X * e)
        if k2:
            out["CZ"] = out["CZ"] + k2 * q["z"] ** 2
        if effect == "coupling":
            out["CZ"] = out["CZ"] + val * out["CMY"]
        # noise: turbulence (through a resonance / lag if injected) + sensor noise
        sig = {}
        for c in ("CX", "CZ", "CMY"):
            std = NOISE_STD[c] * level
            m = n + (lead if effect in ("sensor_resonance", "first_order_lag") else 0)
            nz = _ar2_noise(rng, m, std) if noise == "coloured" else rng.standard_normal(m) * std
            if effect == "sensor_resonance":
                nz = _resonance_filter(nz, fs, val, lead)
            elif effect == "first_order_lag":
                b_, a_ = _zoh([1.0], [val, 1.0], fs)
                nz = signal.lfilter(b_, a_, nz)[lead:]
            base = 0.2299 if c == "CX" else out[c]
            sig[c] = base + nz
        if effect == "offset" and f > 0:
            sig["CZ"] = sig["CZ"] + val
        if effect == "drift":
            sig["CZ"] = sig["CZ"] + val * (t - t.mean())
        if effect == "periodic_disturbance":
            sig["CZ"] = sig["CZ"] + val * np.sin(2 * np.pi * PERIODIC_HZ * t + rng.uniform(0, 6.3))
        if effect == "coloured_disturbance":
            sig["CZ"] = sig["CZ"] + _band_noise(rng, n, fs, BAND_HZ, BAND_ZETA, val)
        signals = {
            "z": q["z"] * L + rng.standard_normal(n) * INPUT_NOISE,
            "theta": q["theta"] + rng.standard_normal(n) * INPUT_NOISE,
            **sig,
        }
        m = {
            "motion": motion,
            "f_hz": f,
            "amplitude": a,
            "amplitude_unit": "m" if motion == "heave" else "rad",
            "U_mps": U,
        }
        runs[rid] = Run(rid, t, signals, m)
        meta[rid] = m
    sig_meta = forced_oscillation_signals()
    body = {"L_m": L, "A_m2": A, "V_m3": P.V, "IV_m5": P.IV, "rho_kgm3": 1.2}
    desc = (
        f"synthetic: FUM truth, injected {effect or 'nothing'} ({size}), {noise} noise "
        f"x{level}, U = {speeds}"
    )
    sidecar = {
        "format": FORMAT,
        "kind": "forced_oscillation",
        "description": desc,
        "sample_rate_hz": fs,
        "signals": sig_meta,
        "body": body,
        "runs": meta,
    }
    b = Bundle(
        path=Path(f"synthetic_{effect or 'none'}.csv"),
        sidecar_path=Path(f"synthetic_{effect or 'none'}.json"),
        kind="forced_oscillation",
        description=desc,
        sample_rate_hz=fs,
        signals=sig_meta,
        body=body,
        vehicle={},
        runs=runs,
        sidecar=sidecar,
    )
    return Synthetic(b, model, effect, truth, channel)


def write(syn: Synthetic, path: str | Path) -> Path:
    """Write a synthetic bundle to disk (``write_bundle``)."""
    from aerohandling.measurements.bundle import write_bundle

    b = syn.bundle
    runs = {rid: {"t": r.t, **r.signals} for rid, r in b.runs.items()}
    return write_bundle(
        path,
        b.kind,
        b.sample_rate_hz,
        runs,
        {k: v for k, v in b.signals.items() if k != "t"},
        body=b.body or None,
        runs_meta={rid: r.meta for rid, r in b.runs.items()} if b.kind != "vehicle_test" else None,
        vehicle=b.vehicle or None,
        description=b.description,
    )


#: effects the load-series generator can inject, with (small, large) sizes
LT_EFFECTS: dict[str, tuple[float, float]] = {
    "periodic_disturbance": (0.002, 0.005),  # CY line at 9.3 Hz (rms of the background 0.01)
    "sensor_resonance": (0.05, 0.02),  # balance mode at 11.7 Hz: zeta (smaller = sharper)
    "coloured_disturbance": (0.006, 0.012),  # CY wake band at St 0.08 (zeta 0.12), rms
    "drift": (0.0005, 0.0015),  # CY per second
    "offset": (0.002, 0.005),  # CY zero shift of the second run
    "coupling": (0.3, 0.8),  # CMZ += kappa CY
}
LOAD_RMS = {"CY": 0.01, "CMZ": 0.004, "CMX": 0.003}


def load_series(
    effect: str | None = None,
    size: str = "large",
    speeds: tuple[float, ...] = (40.0,),
    seed: int = 0,
    duration: float = 20.0,
    runs_per_speed: int = 2,
    fs: float = 500.0,
) -> Synthetic:
    """Load fluctuations of a 28 % hatchback model (L = 1.183 m, A = 0.1667 m^2): each channel
    a first-order low-pass process with its corner at St = 0.05, plus ``effect``."""
    if effect is not None and effect not in LT_EFFECTS:
        raise ValueError(f"unknown effect {effect!r}: allowed {sorted(LT_EFFECTS)}")
    rng = np.random.default_rng(seed)
    L, A = 1.183, 0.16668
    val = 0.0 if effect is None else LT_EFFECTS[effect][0 if size == "small" else 1]
    truth: dict[str, float] = {}
    runs: dict[str, Run] = {}
    meta: dict[str, dict[str, Any]] = {}
    n = int(duration * fs)
    t = np.arange(n) / fs
    k = 0
    for U in speeds:
        fc = 0.05 * U / np.sqrt(A)
        for _ in range(runs_per_speed):
            rid = f"r{k:02d}"
            sig = {}
            for c, rms in LOAD_RMS.items():
                b_, a_ = _zoh([1.0], [1.0 / (2 * np.pi * fc), 1.0], fs)
                x = signal.lfilter(b_, a_, rng.standard_normal(n + 2000))[2000:]
                sig[c] = 0.0 + x * rms / np.std(x) + rng.standard_normal(n) * 0.1 * rms
            if effect == "coloured_disturbance":
                f0 = 0.08 * U / np.sqrt(A)
                sig["CY"] = sig["CY"] + _band_noise(rng, n, fs, f0, 0.12, val)
                truth = {"st": 0.08}
            if effect == "sensor_resonance":
                wn = 2 * np.pi * 11.7
                b_, a_ = _zoh([wn**2], [1.0, 2 * val * wn, wn**2], fs)
                for c in sig:
                    sig[c] = signal.lfilter(b_, a_, np.r_[np.zeros(2000), sig[c]])[2000:]
                truth = {"fn_hz": 11.7}
            if effect == "periodic_disturbance":
                sig["CY"] = sig["CY"] + val * np.sqrt(2) * np.sin(
                    2 * np.pi * 9.3 * t + rng.uniform(0, 6.3)
                )
                truth = {"f_hz": 9.3}
            if effect == "drift":
                sig["CY"] = sig["CY"] + val * (t - t.mean())
                truth = {"rate_per_s": val}
            if effect == "offset" and k == 1:
                sig["CY"] = sig["CY"] + val
                truth = {"max_abs_offset": val}
            if effect == "coupling":
                sig["CMZ"] = sig["CMZ"] + val * sig["CY"]
                truth = {"kappa": val}
            runs[rid] = Run(rid, t.copy(), sig, {"U_mps": U, "config": "baseline"})
            meta[rid] = {"U_mps": U, "config": "baseline"}
            k += 1
    sig_meta = {"t": {"unit": "s"}, **{c: {"unit": "1", "role": "output"} for c in LOAD_RMS}}
    body = {"L_m": L, "A_m2": A, "U_mps": speeds[0]}
    desc = f"synthetic load series: injected {effect or 'nothing'} ({size}), U = {speeds}"
    side = {
        "format": FORMAT,
        "kind": "load_time_series",
        "description": desc,
        "sample_rate_hz": fs,
        "signals": sig_meta,
        "body": body,
        "runs": meta,
    }
    b = Bundle(
        Path(f"loads_{effect or 'none'}.csv"),
        Path(f"loads_{effect or 'none'}.json"),
        "load_time_series",
        desc,
        fs,
        sig_meta,
        body,
        {},
        runs,
        side,
    )
    return Synthetic(b, "spectral", effect, truth, "CY")


#: effects the vehicle-test generator can inject, with (small, large) sizes
VT_EFFECTS: dict[str, tuple[float, float]] = {
    "sensor_bias": (0.003, 0.008),  # yaw-rate bias, rad/s
    "time_delay": (0.06, 0.15),  # CAN steering angle late against the IMU, s
    "tire_relaxation": (0.8, 1.6),  # m
    "first_order_lag": (0.06, 0.15),  # IMU yaw-rate filter, s
    "coupling": (0.08, 0.2),  # ay += kappa ax (phone yaw misalignment)
    "drift": (1e-4, 3e-4),  # yaw-rate bias drift, rad/s^2
    "steering_compliance": (0.0015, 0.004),  # road-wheel angle lost per N m of T_sw, rad/(N m)
}
TORQUE_PER_FRONT_ACCEL = 1.5  # N m of steering-wheel torque per m/s^2 of front-axle force/mass
VEHICLE_TRUTH = {"L": 2.65, "ratio": 15.0, "cf": 60.0, "cr": 90.0}


def vehicle_test(
    effect: str | None = None,
    size: str = "large",
    seed: int = 0,
    duration: float = 60.0,
    fs: float = 100.0,
    steer_rms_deg: float = 6.0,
    noise_r: float = 0.002,
    noise_ay: float = 0.15,
) -> Synthetic:
    """A 60 s road log of a single-track car (ratio 15, c_f 60, c_r 90 m/s^2/rad, a/L 0.42,
    k^2 = a b; speed 8-22 m/s), random steering below ~1 Hz, white sensor noise, ``effect``
    injected."""
    from .vehicle import FRONT_SHARE_DEFAULT
    from .vehicle_plant import PlantParams, simulate_vehicle

    def simulate(d, v, fs, cf, cr, a, b, k2, sigma):  # road-wheel angle in: ratio 1
        out = simulate_vehicle(PlantParams(a + b, a, k2, 1.0, cf, cr, sigma), d, v, fs)
        return out["r"], out["ay"]

    if effect is not None and effect not in VT_EFFECTS:
        raise ValueError(f"unknown effect {effect!r}: allowed {sorted(VT_EFFECTS)}")
    rng = np.random.default_rng(seed)
    val = 0.0 if effect is None else VT_EFFECTS[effect][0 if size == "small" else 1]
    L = VEHICLE_TRUTH["L"]
    a = FRONT_SHARE_DEFAULT * L
    b = L - a
    n = int(duration * fs)
    t = np.arange(n) / fs
    v = 15.0 + 7.0 * np.sin(2 * np.pi * t / 40.0 + rng.uniform(0, 6.3))
    bb, aa = signal.butter(2, 0.8 / (fs / 2))
    dsw = signal.filtfilt(bb, aa, rng.standard_normal(n))
    dsw = dsw / np.std(dsw) * np.radians(steer_rms_deg)
    tau = val if effect == "time_delay" else 0.0
    d_in = np.interp(t - tau, t, dsw) / VEHICLE_TRUTH["ratio"]
    sigma = val if effect == "tire_relaxation" else 0.0
    cf, cr = VEHICLE_TRUTH["cf"], VEHICLE_TRUTH["cr"]
    r, ay = simulate(d_in, v, fs, cf, cr, a, b, a * b, sigma)

    # steering torque ~ front-axle force (aligning torque through the trail); per unit mass
    # the front force is (b ay + k^2 r') / L from the force and moment balances
    def front(r_, ay_):
        return (b * ay_ + a * b * np.gradient(r_, 1 / fs)) / L

    tsw = TORQUE_PER_FRONT_ACCEL * front(r, ay)
    truth: dict[str, float] = {}
    if effect == "steering_compliance":
        for _ in range(3):  # fixed point of the compliance loop
            d_c = d_in - val * tsw
            r, ay = simulate(d_c, v, fs, cf, cr, a, b, a * b, sigma)
            tsw = TORQUE_PER_FRONT_ACCEL * front(r, ay)
        truth = {"k_c": val}
    ax = np.gradient(v, 1 / fs) + signal.filtfilt(bb, aa, rng.standard_normal(n)) * 0.3
    if effect == "first_order_lag":
        al = np.exp(-1 / (fs * val))
        r = signal.lfilter([1 - al], [1, -al], r)
        truth = {"tau_s": val}
    if effect == "sensor_bias":
        r = r + val
        truth = {"bias": val}
    if effect == "drift":
        r = r + val * (t - t.mean())
        truth = {"rate_per_s": val}
    if effect == "coupling":
        ay = ay + val * ax
        truth = {"kappa": val}
    if effect == "time_delay":
        truth = {"tau_s": val}
    if effect == "tire_relaxation":
        truth = {"sigma_m": val}
    sig = {
        "v": v + rng.standard_normal(n) * 0.02,
        "delta_sw": dsw,
        "r": r + rng.standard_normal(n) * noise_r,
        "ay": ay + rng.standard_normal(n) * noise_ay,
        "ax": ax,
        "T_sw": tsw + rng.standard_normal(n) * 0.05,
    }
    sig_meta = {
        "t": {"unit": "s"},
        "v": {"unit": "m/s", "role": "input"},
        "delta_sw": {"unit": "rad", "role": "input"},
        "r": {"unit": "rad/s", "role": "output"},
        "ay": {"unit": "m/s^2", "role": "output"},
        "ax": {"unit": "m/s^2", "role": "output"},
        "T_sw": {"unit": "N m", "role": "output"},
    }
    veh = {"name": "synthetic single track", "wheelbase_m": L}
    desc = f"synthetic vehicle test: injected {effect or 'nothing'} ({size})"
    side = {
        "format": FORMAT,
        "kind": "vehicle_test",
        "description": desc,
        "sample_rate_hz": fs,
        "signals": sig_meta,
        "vehicle": veh,
    }
    runs = {"0": Run("0", t, sig, {})}
    bnd = Bundle(
        Path(f"vehicle_{effect or 'none'}.csv"),
        Path(f"vehicle_{effect or 'none'}.json"),
        "vehicle_test",
        desc,
        fs,
        sig_meta,
        {},
        veh,
        runs,
        side,
    )
    ch = "ay" if effect == "coupling" else "r"
    return Synthetic(bnd, "single_track", effect, truth, ch)
