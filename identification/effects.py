"""The effect library: the FORMAT.md §2 vocabulary as a registry of augmentations, and the
parts of the effects that are the same in every model family.

Each :class:`EffectSpec` says which bundle kinds it applies to, which residual findings call
for it (diagnostic *families*: ``forcing`` = structure at the input / forcing frequencies,
``mean``, ``trend``, ``spectral`` = residual PSD peak, ``whiteness`` = Ljung-Box on the whitened
residual), its parameters and what it does. A model module builds the candidate
:class:`~.core.Term` s (``problem.candidates``) and its ``problem.design`` knows how each term
changes the prediction.

Shared here (one implementation, parameterised where the families differ): the terms of
``drift``, ``coupling``, ``periodic_disturbance``, ``sensor_resonance`` and
``coloured_disturbance``; the design columns of ``drift`` and ``periodic_disturbance``; the
frequency search, report and plausibility test of ``periodic_disturbance``; the noise-model
factors of ``sensor_resonance`` and ``coloured_disturbance``. What an effect does to a family's
prediction where the families differ in substance (the measurement chain of a harmonic model
against a time-domain simulation, a coupling to another channel's dynamic part against one to
a raw signal) stays in the family's module.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .core import ChannelFit, Finding, Param, Term
from .stats import wald_p

FO, VT, LT = "forced_oscillation", "vehicle_test", "load_time_series"


@dataclass(frozen=True)
class EffectSpec:
    name: str
    kinds: tuple[str, ...]
    families: tuple[str, ...]
    parameters: tuple[str, ...]
    description: str


_SPECS = (
    EffectSpec(
        "added_mass",
        (FO,),
        ("forcing", "mean"),
        ("c_m", "c_j"),
        "s^2 term of Eq. 14 (heave, c_m) or Eq. 15 (pitch, c_j): G2 = -2 c_m V/(A L), "
        "-2 c_j IV/(A L^3)",
    ),
    EffectSpec(
        "aero_stiffness",
        (FO,),
        ("forcing", "mean"),
        ("dG0",),
        "dynamic stiffness different from the static derivative: G0 += dG0 in the dynamic runs",
    ),
    EffectSpec(
        "aero_damping",
        (FO,),
        ("forcing", "mean"),
        ("dG1",),
        "extra rate term: G1 += dG1 (heave; pitch damping is already free through R*)",
    ),
    EffectSpec(
        "time_delay",
        (FO, VT),
        ("forcing",),
        ("tau_s",),
        "pure delay e^{-s tau} of the measurement chain (FO) or of the CAN input against the "
        "IMU outputs (vehicle, either sign)",
    ),
    EffectSpec(
        "first_order_lag",
        (FO, VT),
        ("forcing",),
        ("tau_s",),
        "1/(1 + tau s) on the measured output (sensor filter)",
    ),
    EffectSpec(
        "sensor_resonance",
        (FO, VT, LT),
        ("forcing", "spectral", "whiteness"),
        ("fn_hz", "zeta"),
        "second-order mode of the balance / mount in cascade with the output (also colours "
        "the noise: PSD peak at fn, fixed in Hz across speeds)",
    ),
    EffectSpec(
        "nonlinear_stiffness",
        (FO,),
        ("forcing", "mean"),
        ("k2", "k3"),
        "k2 q^2 or k3 q^3 on the motion input (2nd / 3rd harmonics, static curvature)",
    ),
    EffectSpec("offset", (FO, LT), ("mean",), ("offset",), "constant added in the dynamic runs"),
    EffectSpec("drift", (FO, VT, LT), ("trend",), ("rate_per_s",), "linear drift within each run"),
    EffectSpec(
        "coupling",
        (FO, VT, LT),
        ("forcing", "mean"),
        ("kappa",),
        "crosstalk from another channel (balance interaction; phone-frame yaw misalignment "
        "putting ax into ay; coherent load channels)",
    ),
    EffectSpec(
        "periodic_disturbance",
        (FO, LT),
        ("spectral", "whiteness"),
        ("f_hz", "amplitude"),
        "sinusoid at a frequency not a forcing harmonic (narrow PSD line)",
    ),
    EffectSpec(
        "coloured_disturbance",
        (FO, VT, LT),
        ("spectral", "whiteness"),
        ("fn_hz", "zeta"),
        "band-limited random disturbance (broad PSD bump, noise-model factor); for loads it "
        "collapses on the Strouhal number across speeds",
    ),
    EffectSpec(
        "tire_relaxation",
        (VT,),
        ("forcing",),
        ("sigma_m",),
        "first-order lag of the slip angles with time constant sigma / v",
    ),
    EffectSpec(
        "steering_compliance",
        (VT,),
        ("forcing",),
        ("k_c",),
        "road-wheel angle reduced in proportion to the front lateral force",
    ),
    EffectSpec(
        "sensor_bias",
        (VT,),
        ("mean", "forcing"),
        ("bias",),
        "constant bias of an output (yaw rate, lateral acceleration) or of the steering angle",
    ),
    EffectSpec(
        "tire_saturation",
        (VT,),
        ("amplitude", "forcing"),
        ("mu",),
        "Magic-Formula saturation of both axles (peak friction mu, shape fixed): the linear "
        "model's error grows with |ay|",
    ),
    EffectSpec(
        "imu_misalignment",
        (VT,),
        ("geometry",),
        ("e",),
        "a tilted yaw gyro sees the roll (p) or pitch (q) rate: r_meas = r + e p (+ e q); "
        "an ay tilt is a constant g sin(tilt), reported with the ay sensor_bias",
    ),
    EffectSpec(
        "road_bank",
        (VT,),
        ("mean", "forcing"),
        ("bank_rad",),
        "constant road crossfall per run: gravity -g sin(bank) on the body (steering needed "
        "to go straight) while the accelerometer reads tyre forces only",
    ),
    EffectSpec(
        "steering_friction",
        (VT,),
        ("hysteresis", "forcing"),
        ("play_rad",),
        "on-centre friction / hysteresis: a play band (full width, rad at the steering "
        "wheel) between the steering wheel and the road wheels",
    ),
    EffectSpec(
        "speed_dependent_understeer",
        (VT,),
        ("speed", "forcing"),
        ("cf_speed_slope",),
        "front cornering stiffness changing with speed, c_f (1 + s (v - 20 m/s))",
    ),
)

#: name -> specification
EFFECTS: dict[str, EffectSpec] = {s.name: s for s in _SPECS}

#: extra families per (kind, effect): on a vehicle test the base model's free cornering
#: stiffnesses absorb most of a lag or skew, whose remaining trace is a coloured residual
EXTRA_FAMILIES: dict[tuple[str, str], tuple[str, ...]] = {
    (VT, "time_delay"): ("whiteness",),
    (VT, "first_order_lag"): ("whiteness",),
    (VT, "tire_relaxation"): ("whiteness",),
    (VT, "steering_friction"): ("whiteness",),
    (VT, "speed_dependent_understeer"): ("whiteness",),
}


def effects_for(kind: str, families: set[str]) -> list[EffectSpec]:
    """Effects applicable to ``kind`` that one of the diagnosed ``families`` calls for."""
    return [
        s
        for s in _SPECS
        if kind in s.kinds
        and (set(s.families) | set(EXTRA_FAMILIES.get((kind, s.name), ()))) & families
    ]


# ----------------------------------------------------------------------------- shared parts

#: noise-shape effects: a channel's noise model holds at most one of them (a second factor
#: would trade against the first)
NOISE_SHAPE = ("coloured_disturbance", "sensor_resonance")

#: a second-order noise-model factor (kind 'resonance' or 'band', centre frequency, damping
#: ratio of the poles, damping ratio of the zeros; :func:`~.stats.fit_noise`)
NoiseFactor = tuple[str, float, float, float]

NlValues = Mapping[tuple[int, str], float]  # nonlinear parameter values by (term, name)


def drift_term(channel: str) -> Term:
    """``drift``: a linear trend within each run, ``rate_per_s`` in channel units per s."""
    return Term("drift", channel, "", (Param("rate_per_s", 0.0),), primary="rate_per_s")


def drift_column(t: np.ndarray, t_ref: float | None = None) -> np.ndarray:
    """Design column of ``drift`` in one run: time about the run's mean time (s), or about
    ``t_ref`` (the estimation part's mean time, so a held-out block continues the line)."""
    return t - (t.mean() if t_ref is None else t_ref)


def coupling_term(channel: str, source: str) -> Term:
    """``coupling``: ``kappa`` x (the family's signal of ``source``) added to ``channel``.

    The term is the same in every family; the column is not (another channel's dynamic part
    through the chain, a raw signal, a demeaned load channel): see each ``design``."""
    return Term("coupling", channel, source, (Param("kappa", 0.0),), primary="kappa")


# -- periodic_disturbance ---------------------------------------------------------------


def narrow_line(peaks: Iterable[Finding]) -> tuple[float, float] | None:
    """(frequency (Hz), bin width (Hz)) of the first residual PSD peak no wider than three
    bins (a line, not a band); None if there is none."""
    for pk in peaks:
        extra = dict(pk.extra)
        if extra.get("width_hz", 0.0) <= 3.0 * extra.get("df", 1.0):
            return float(pk.frequency_hz), extra.get("df", 1.0)
    return None


def line_search(segments: Sequence[tuple[np.ndarray, np.ndarray]], f0: float, df: float) -> float:
    """Frequency (Hz) in f0 +- df of the sinusoid (free amplitude and phase per run) that
    explains most of the residual; ``segments`` are (time (s), residual) per run; the grid
    step is a tenth of the longest record's resolution."""
    step = 0.1 / max(t[-1] for t, _ in segments)
    grid = np.arange(max(0.2, f0 - df), f0 + df + step, step)
    best = (-1.0, f0)
    for f in grid:
        tot = 0.0
        for t, e in segments:
            w = 2 * np.pi * f * t
            c, sn = np.cos(w), np.sin(w)
            G = np.array([[c @ c, c @ sn], [c @ sn, sn @ sn]])
            b = np.array([c @ e, sn @ e])
            try:
                tot += float(b @ np.linalg.solve(G, b))
            except np.linalg.LinAlgError:  # a run too short to tell cos from sin: no evidence
                continue
        if tot > best[0]:
            best = (tot, float(f))
    return best[1]


def periodic_term(channel: str, f_hz: float, n_runs: int, *, noise: bool) -> Term:
    """``periodic_disturbance`` at ``f_hz`` (searched, then held: one BIC parameter more,
    ``extra_k``); the cosine and sine amplitudes ``a_i``, ``b_i`` of every run are linear.

    ``noise``: the family's noise model depends on the line (fitted to a residual with the
    line removed), so the fit must rebuild it for this term."""
    params = [Param(f"a_{ri}", 0.0) for ri in range(n_runs)]
    params += [Param(f"b_{ri}", 0.0) for ri in range(n_runs)]
    info = (("f_hz", f_hz), ("extra_k", 1))
    return Term(
        "periodic_disturbance",
        channel,
        f"{f_hz:.2f}Hz",
        tuple(params),
        primary=None,
        noise=noise,
        info=info,
    )


def periodic_column(t: np.ndarray, term: Term, pname: str, run_index: int) -> np.ndarray:
    """Design column of amplitude ``pname`` (``a_i``: cosine, ``b_i``: sine) of a
    ``periodic_disturbance`` term in run ``run_index`` with time ``t`` (s): zero outside run
    i."""
    if int(pname.split("_")[1]) != run_index:
        return np.zeros(t.size)
    w = 2 * np.pi * term.get("f_hz")
    return np.cos(w * t) if pname.startswith("a_") else np.sin(w * t)


def periodic_report(
    fit: ChannelFit, ti: int, times: Sequence[np.ndarray] | None = None
) -> dict[str, float]:
    """Reported ``periodic_disturbance``: its frequency (Hz) and rms over runs of the line's
    amplitude sqrt(a_i^2 + b_i^2) (channel units). With ``times`` (each run's time, s) the
    frequency is the one refined on the whitened criterion (:func:`refine_line`, the
    centre of :func:`periodic_intervals`), ``f_hz_searched`` the held grid value."""
    vals = fit.term_values(ti)
    a = np.array([vals[k] for k in vals if k.startswith("a_")])
    b = np.array([vals[k] for k in vals if k.startswith("b_")])
    f0 = fit.terms[ti].get("f_hz")
    out = {"f_hz": f0, "amplitude": _line_amplitude(fit, ti, a, b)}
    if times is not None:
        out = {"f_hz": refine_line(fit, ti, times)["f_hz"], "f_hz_searched": f0,
               "amplitude": out["amplitude"]}  # fmt: skip
    return out


def _line_amplitude(fit: ChannelFit, ti: int, a: np.ndarray, b: np.ndarray) -> float:
    """rms line amplitude with the noise bias removed: E[a^2 + b^2] = A^2 + var a + var b,
    so A^2 is estimated as mean(a^2 + b^2 - var a - var b) (floored at 0)."""
    v = [
        fit.cov[j, j]
        for j, (i, n) in enumerate(fit.names)
        if i == ti and (n.startswith("a_") or n.startswith("b_"))
    ]
    m2 = float(np.mean(a**2 + b**2)) - 2 * float(np.mean(v)) if v else float(np.mean(a**2 + b**2))
    return float(np.sqrt(max(m2, 0.0)))


def refine_line(
    fit: ChannelFit, ti: int, times: Sequence[np.ndarray], steps: int = 6
) -> dict[str, Any]:
    """The ``periodic_disturbance`` frequency refined on the fit's own WHITENED criterion.

    The frequency was searched on a 0.1 / T grid on the unwhitened model-free residual and
    then held; that leaves up to 0.05 / T of grid error and the pull of coloured noise, both
    larger than the line's standard error on a strong line. Here the line (shared f, per-run
    cosine and sine amplitudes) is put back into the fit's residual and re-fitted by
    variable projection with Gauss-Newton steps in f (the rest of the model and the
    whitening filter held at the fit; each step halved until the whitened RSS falls, at
    most 0.2 / T). Returns ``f_hz``, ``a``, ``b`` (per run), the whitened ``info`` of f
    (sum over runs of ||(I - P_i) W d/df||^2) and ``rss`` / ``rss0`` (whitened, after /
    before). ``times``: the time (s) of each run, in the fit's run order."""
    vals = fit.term_values(ti)
    f0 = float(fit.terms[ti].get("f_hz"))
    # a fit of the estimation part (a candidate of the held-out loop) has the leading block
    # of each run: its time is the leading part of the run's
    times = [t[: e.size] for t, e in zip(times, fit.residual, strict=True)]
    n_runs = len(times)
    a0 = np.array([vals.get(f"a_{i}", 0.0) for i in range(n_runs)])
    b0 = np.array([vals.get(f"b_{i}", 0.0) for i in range(n_runs)])
    w0 = 2 * np.pi * f0
    # the residual with the fitted line added back: what the line must explain
    ys = [e + a0[i] * np.cos(w0 * t) + b0[i] * np.sin(w0 * t)
          for i, (t, e) in enumerate(zip(times, fit.residual, strict=True))]  # fmt: skip
    wy = fit.noise.whiten_all(ys)
    T = max(float(t[-1] - t[0]) for t in times)
    max_step = 0.2 / max(T, 1e-9)

    def evaluate(f: float):
        w = 2 * np.pi * f
        wc = fit.noise.whiten_all([np.cos(w * t) for t in times])
        ws = fit.noise.whiten_all([np.sin(w * t) for t in times])
        a, b, res, Bs = np.zeros(n_runs), np.zeros(n_runs), [], []
        rss = 0.0
        for i in range(n_runs):
            B = np.column_stack([wc[i], ws[i]])
            c = np.linalg.lstsq(B, wy[i], rcond=None)[0]
            a[i], b[i] = c
            r = wy[i] - B @ c
            res.append(r)
            Bs.append(B)
            rss += float(r @ r)
        # the derivative column of a cos + b sin in f, whitened, projected off cos and sin
        d = fit.noise.whiten_all(
            [
                2 * np.pi * t * (-a[i] * np.sin(w * t) + b[i] * np.cos(w * t))
                for i, t in enumerate(times)
            ]  # fmt: skip
        )
        g = info = 0.0
        for i in range(n_runs):
            B = Bs[i]
            dp = d[i] - B @ np.linalg.lstsq(B, d[i], rcond=None)[0]
            info += float(dp @ dp)
            g += float(dp @ res[i])
        return rss, a, b, g, info

    f = f0
    rss, a, b, g, info = evaluate(f)
    rss0 = rss
    for _ in range(steps):
        if not info > 0:
            break
        step = float(np.clip(g / info, -max_step, max_step))
        for _half in range(6):
            cand = evaluate(f + step)
            if cand[0] < rss:
                f += step
                rss, a, b, g, info = cand
                break
            step *= 0.5
        else:
            break
        if abs(step) < 1e-6 / max(T, 1e-9):
            break
    return {"f_hz": f, "a": a, "b": b, "info": info, "rss": rss, "rss0": rss0}


def periodic_intervals(
    fit: ChannelFit, ti: int, times: Sequence[np.ndarray]
) -> dict[str, list[float]]:
    """95 % intervals of the reported ``periodic_disturbance`` (:func:`periodic_report`).

    ``amplitude``: delta method from the fit's covariance of the per-run amplitudes.
    ``f_hz``: centred at the frequency refined on the whitened criterion
    (:func:`refine_line`), with the Gauss-Newton standard error of a frequency shared by
    the runs, s^2 / sum_i ||(I - P_i) W d/df (a_i cos + b_i sin)||^2 with W the fit's
    whitening filter and P_i the projection on run i's whitened cosine and sine (the
    amplitudes are refitted with the frequency), s^2 the whitened residual variance.
    ``times``: the time (s) of each run, in the fit's run order."""
    from .core import Z95

    vals = fit.term_values(ti)
    n_runs = len(times)
    a = np.array([vals.get(f"a_{i}", 0.0) for i in range(n_runs)])
    b = np.array([vals.get(f"b_{i}", 0.0) for i in range(n_runs)])
    A = _line_amplitude(fit, ti, a, b)
    idx = [fit.names.index((ti, f"a_{i}")) for i in range(n_runs)]
    idx += [fit.names.index((ti, f"b_{i}")) for i in range(n_runs)]
    g = np.r_[a, b] / max(n_runs * A, 1e-300)
    sa = float(np.sqrt(max(g @ fit.cov[np.ix_(idx, idx)] @ g, 0.0)))
    ref = refine_line(fit, ti, times)
    f1, info = ref["f_hz"], ref["info"]
    s2 = (fit.rss - ref["rss0"] + ref["rss"]) / max(fit.n, 1)
    sf = float(np.sqrt(s2 / info)) if info > 0 else float("inf")
    return {
        "f_hz": [f1 - Z95 * sf, f1 + Z95 * sf],
        "amplitude": [A - Z95 * sa, A + Z95 * sa],
    }


def joint_wald_p(fit: ChannelFit, ti: int) -> float:
    """p-value of the joint Wald test that every parameter of term ``ti`` is zero, with the
    fit's full (HAC + fixed-parameter) covariance: the plausibility test of effects with one
    amplitude per run (a line, per-run offsets), whose single intervals say little."""
    idx = [j for j, (i, _) in enumerate(fit.names) if i == ti]
    return wald_p(fit.theta[idx], fit.cov[np.ix_(idx, idx)])


# -- sensor_resonance and coloured_disturbance ---------------------------------------------


def resonance_term(
    channel: str,
    fn_grid: Sequence[float],
    fn_bounds: tuple[float, float],
    zeta_bounds: tuple[float, float],
    zeta_grid: Sequence[float],
    floor: bool = False,
) -> Term:
    """``sensor_resonance``: a second-order mode in cascade with the output (natural
    frequency ``fn_hz`` searched from ``fn_grid`` in ``fn_bounds``, Hz; damping ratio
    ``zeta`` from 0.05 in ``zeta_bounds``). A noise term: the mode colours the noise.

    ``floor``: part of the noise does not pass the mode (sensor and amplifier noise added
    after the balance), so the noise model's factor is a peak of finite height over a floor
    (zeros damped ``zeta`` x ``ratio``, ``ratio`` searched in [1, 200]) rather than a pure
    pole pair; a pure pole pair then forces the AR part to fill the notch its inverse digs,
    which pulls ``fn_hz`` and ``zeta`` off the truth."""
    params = [
        Param("fn_hz", fn_grid[0], *fn_bounds, False, tuple(fn_grid), "Hz"),
        Param("zeta", 0.05, *zeta_bounds, False, tuple(zeta_grid)),
    ]
    if floor:
        params.append(Param("ratio", 5.0, 1.0, 200.0, False, (5.0,)))
    return Term("sensor_resonance", channel, "", tuple(params), primary=None, noise=True)


def damping_at_lower_bound(fit: ChannelFit, ti: int, rel: float = 0.1) -> bool:
    """Does the fitted resonance's damping ratio sit at (within ``rel`` of) the lower bound
    of its range? Then the data ask for a narrower peak than any mode allowed: a line
    (``periodic_disturbance``, e.g. mains hum), not a resonance."""
    zeta = next(p for p in fit.terms[ti].params if p.name == "zeta")
    return bool(fit.term_values(ti)["zeta"] <= zeta.lower * (1.0 + rel))


def resonant(fit: ChannelFit, ti: int) -> bool:
    """Is the fitted resonance distinctly resonant: the 95 % interval of its damping ratio
    ends below the upper bound of its search range?"""
    zeta = next(p for p in fit.terms[ti].params if p.name == "zeta")
    return not fit.ci95(ti, "zeta")[1] >= zeta.upper  # written so: a NaN interval passes


def band_term(channel: str, centre: Param, zeta_grid: Sequence[float]) -> Term:
    """``coloured_disturbance``: an additive band-limited disturbance, a peak factor of the
    noise model at ``centre`` (``fn_hz`` in Hz, or a Strouhal number ``st`` for loads), pole
    damping ``zeta`` and zero/pole damping ``ratio`` (> 1: a peak; the null is 1, no band)."""
    return Term(
        "coloured_disturbance",
        channel,
        "",
        (
            centre,
            Param("zeta", 0.1, 0.005, 0.5, False, tuple(zeta_grid)),
            Param("ratio", 3.0, 1.0, 40.0, False, (2.0, 5.0)),
        ),
        primary="ratio",
        null=1.0,
        noise=True,
    )


def noise_factors(
    terms: Sequence[Term], nl: NlValues, band_centre: str = "fn_hz"
) -> list[NoiseFactor]:
    """Noise-model factors of the structure's resonance and band terms, in term order: a
    resonance is a pole pair (zeros undamped: 0), a band a peak whose zeros have damping
    ``zeta`` x ``ratio`` (below 1). ``band_centre`` names the band's centre parameter (its
    value is returned as is: a Strouhal number stays one)."""
    out: list[NoiseFactor] = []
    for i, t in enumerate(terms):
        if t.effect == "sensor_resonance":
            z = nl[(i, "zeta")]
            zd = min(0.999, z * nl[(i, "ratio")]) if (i, "ratio") in nl else 0.0
            out.append(("resonance", nl[(i, "fn_hz")], z, zd))
        elif t.effect == "coloured_disturbance":
            z = nl[(i, "zeta")]
            out.append(("band", nl[(i, band_centre)], z, min(0.999, z * nl[(i, "ratio")])))
    return out
