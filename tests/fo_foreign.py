"""An independent forced-oscillation generator for tests (does NOT use
``aerohandling.identification.synth``).

The truth is the FUM of ``configs/aero/ahmed_12p5.yaml`` written as a differential equation in
time: C(t) = Cbar + G0 q + G1 (L/U) dq/dt + G2 (L/U)^2 d2q/dt2, evaluated on a 4 kHz grid from
the analytic derivatives of the shaker motion (a sinusoid with a small second harmonic, as a
real shaker has), passed through the measurement chain by ``scipy.signal.lsim`` (a first-order
lag or a balance mode, run from rest with a lead-in so the record starts in steady state),
anti-aliased and decimated to 400 Hz (``scipy.signal.decimate``, zero phase), plus AR(2)
turbulence (poles unlike the shipped generator's) and white sensor noise. Runs hold non-integer
cycle counts; frequencies and static positions differ from ``synth.py``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import signal

from aerohandling.aero_models.ahmed import load_aero_params
from aerohandling.aero_models.transient import TransientAeroModel
from aerohandling.measurements.bundle import FORMAT, Bundle, Run, forced_oscillation_signals

FS_HI, FS = 4000.0, 400.0
FREQS = (1.3, 2.1, 3.2, 4.4, 5.9, 7.7, 9.6, 12.1)
NOISE = {"CX": 0.004, "CZ": 0.006, "CMY": 0.003}


def _ar2(rng, n, std, lead=600):
    a = np.array([1.0, -0.62, 0.18])  # poles 0.31 +- 0.29j (the shipped example's: 0.6, 0.26)
    x = signal.lfilter([1.0], a, rng.standard_normal(n + lead))[lead:]
    return x * std / np.std(x)


def _chain(kind, par):
    if kind == "lag":
        return signal.lti([1.0], [par, 1.0])
    if kind == "resonance":
        fn, z = par
        wn = 2 * np.pi * fn
        return signal.lti([wn**2], [1.0, 2 * z * wn, wn**2])
    return None


def foreign_bundle(
    *,
    seed: int = 0,
    lag: dict | None = None,  # {"CZ": tau_s}
    resonance: tuple[float, float] | None = None,  # (fn_hz, zeta) on CZ and CMY
    k2_heave: float = 0.0,  # CZ += k2 (z/L)^2
    hum: tuple[float, float] | None = None,  # (f_hz, amplitude) on CZ, random phase per run
    added_mass_scale: float = 1.0,
    level: float = 1.0,
    U: float = 40.0,
) -> tuple[Bundle, dict]:
    rng = np.random.default_rng(seed)
    P = load_aero_params()
    P = replace(P, c_m=P.c_m * added_mass_scale, c_j=P.c_j * added_mass_scale)
    G0, G1, G2 = TransientAeroModel(P, "fum").coefficients()
    L = P.L
    amp = {"heave": 0.0075, "pitch": np.radians(0.83)}
    plan = []
    for motion in ("heave", "pitch"):
        for x in (-1.0, -0.4, 0.3, 0.9):
            plan.append((motion, 0.0, x * amp[motion]))
        for f in FREQS:
            plan.append((motion, f, amp[motion]))
    runs, meta = {}, {}
    for k, (motion, f, a) in enumerate(plan):
        rid = f"{motion[:2]}{k:02d}"
        dur = 1.2 if f == 0 else max(4.37 / f, 1.13)
        n = int(round(dur * FS))
        lead = int(0.3 * FS_HI)
        nh = n * 10 + lead
        th = (np.arange(nh) - lead) / FS_HI
        inp = 0 if motion == "heave" else 1
        scale = 1 / L if motion == "heave" else 1.0
        if f == 0:
            qv, qd, qdd = np.full(nh, a * scale), np.zeros(nh), np.zeros(nh)
        else:
            w = 2 * np.pi * f
            ph = rng.uniform(0, 2 * np.pi)
            h2 = 0.02 * a * scale  # shaker second harmonic
            qv = a * scale * np.sin(w * th + ph) + h2 * np.sin(2 * w * th + 2 * ph + 0.4)
            qd = a * scale * w * np.cos(w * th + ph) + 2 * w * h2 * np.cos(
                2 * w * th + 2 * ph + 0.4
            )
            qdd = -a * scale * w**2 * np.sin(w * th + ph) - 4 * w**2 * h2 * np.sin(
                2 * w * th + 2 * ph + 0.4
            )
        q = {"z": np.zeros(nh), "theta": np.zeros(nh)}
        q["z" if inp == 0 else "theta"] = qv
        sig = {}
        for i, c in enumerate(("CZ", "CMY")):
            mean = P.CZ_mean if c == "CZ" else P.CMY_mean
            y = mean + G0[i, inp] * qv + G1[i, inp] * (L / U) * qd + G2[i, inp] * (L / U) ** 2 * qdd
            if c == "CZ" and k2_heave:
                y = y + k2_heave * q["z"] ** 2
            # turbulence passes the balance as the aerodynamic response does
            y = y + rng.standard_normal(nh) * NOISE[c] * level * 0.5 * np.sqrt(10)
            ch = _chain("lag", lag[c]) if lag and c in lag else None
            if resonance is not None:
                ch = _chain("resonance", resonance)
            if ch is not None:
                y0 = y[0]
                _, y, _ = signal.lsim(ch, y - y0, th - th[0])
                y = y + y0
            sig[c] = y
        sig["CX"] = np.full(nh, 0.2299) + rng.standard_normal(nh) * NOISE["CX"] * np.sqrt(10)
        out = {}
        for c, y in sig.items():
            yd = signal.decimate(y, 10, ftype="fir", zero_phase=True)[lead // 10 :]
            out[c] = yd[:n] + _ar2(rng, n, NOISE.get(c, 0.004) * level * 0.85)
        t = np.arange(n) / FS
        if hum is not None:
            fh, ah = hum
            out["CZ"] = out["CZ"] + ah * np.sin(2 * np.pi * fh * t + rng.uniform(0, 2 * np.pi))
        qz = q["z"][lead::10][:n] * L
        qt = q["theta"][lead::10][:n]
        signals = {
            "z": qz + rng.standard_normal(n) * 2e-5,
            "theta": qt + rng.standard_normal(n) * 2e-5,
            **out,
        }
        m = {
            "motion": motion,
            "f_hz": f,
            "amplitude": abs(a),
            "amplitude_unit": "m" if motion == "heave" else "rad",
            "U_mps": U,
        }
        runs[rid] = Run(rid, t, signals, m)
        meta[rid] = m
    sig_meta = forced_oscillation_signals()
    body = {"L_m": L, "A_m2": P.A, "V_m3": P.V, "IV_m5": P.IV, "rho_kgm3": 1.2}
    side = {
        "format": FORMAT,
        "kind": "forced_oscillation",
        "description": "foreign test generator",
        "sample_rate_hz": FS,
        "signals": sig_meta,
        "body": body,
        "runs": meta,
    }
    b = Bundle(
        path=Path("foreign.csv"),
        sidecar_path=Path("foreign.json"),
        kind="forced_oscillation",
        description="foreign test generator",
        sample_rate_hz=FS,
        signals=sig_meta,
        body=body,
        vehicle={},
        runs=runs,
        sidecar=side,
    )
    truth = {"c_m": P.c_m, "c_j": P.c_j, "dCZ_dzL": P.dCZ_dzL}
    return b, truth


def coverage_table(names=("lag", "nl", "res", "hum", "null"), seeds=range(5)) -> None:
    """Print, per case and seed, the named effects, whether a step worsened the held-out
    error, and estimate / interval / truth of the main parameters (``python
    tests/fo_foreign.py``; ~2 min on one core for 25 runs)."""
    import time

    from aerohandling.identification.api import identify

    L = 1.044
    K2 = 0.72 * 1.6 / (0.0075 / L)
    cases = {
        "lag": ({"lag": {"CZ": 0.004}}, "qum",
                [("first_order_lag", "CZ", "tau_s", 0.004),
                 ("final", "CZ.added_mass/z.c_m", None, 1.787)]),
        "nl": ({"k2_heave": K2}, "fum", [("nonlinear_stiffness", "CZ", "k2", K2)]),
        "res": ({"resonance": (22.0, 0.05)}, "fum",
                [("sensor_resonance", c, p, v) for c in ("CZ", "CMY")
                 for p, v in (("fn_hz", 22.0), ("zeta", 0.05))]),
        "hum": ({"hum": (50.0, 0.003)}, "fum",
                [("periodic_disturbance", "CZ", "f_hz", 50.0),
                 ("periodic_disturbance", "CZ", "amplitude", 0.003)]),
        "null": ({}, "fum", [("final", "CZ.added_mass/z.c_m", None, 1.787),
                             ("final", "CMY.added_mass/theta.c_j", None, 0.608)]),
    }  # fmt: skip
    for name in names:
        for seed in seeds:
            kw, model, checks = cases[name]
            b, _ = foreign_bundle(seed=seed, **kw)
            t0 = time.perf_counter()
            r = identify(b, model)
            dt = time.perf_counter() - t0
            steps = r.report["steps"]
            named = [f"{s['effect']}[{s['channel']}/{s['target']}]" for s in steps]
            worse = sum(s["validation_nrmse_after"] > s["validation_nrmse_before"] for s in steps)
            out = []
            for eff, ch, par, truth in checks:
                if eff == "final":
                    v = r.report["final"]["parameters"].get(ch)
                    ci = r.report["final"]["ci95"].get(ch)
                    label = ch
                else:
                    ss = [s for s in steps if s["effect"] == eff and s["channel"] == ch]
                    label = f"{eff}/{ch}.{par}"
                    if not ss:
                        out.append(f"{label}: NOT NAMED")
                        continue
                    v, ci = ss[0]["parameters"][par], ss[0]["ci95"].get(par)
                cov = ci is not None and ci[0] < truth < ci[1]
                out.append(
                    f"{label} = {v:.4g} [{ci[0]:.4g}, {ci[1]:.4g}] truth {truth:.4g} "
                    + ("covers" if cov else "MISSES")
                )
            print(f"{name} seed {seed} ({dt:.1f} s): named {named}; steps worsening the "
                  f"held-out error {worse}; " + "; ".join(out), flush=True)  # fmt: skip


if __name__ == "__main__":
    coverage_table()
