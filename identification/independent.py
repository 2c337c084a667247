"""Benchmark cases from generators independent of the identifier's models.

The detection benchmark of :mod:`.bench` draws its cases from :mod:`.synth`, which uses the
identifier's own simulator (:func:`.vehicle.simulate`) and the same harmonic formula as the
forced-oscillation model: a case the identifier gets right there says little about data made
elsewhere. The three generators here share **no model code** with :mod:`.vehicle`,
:mod:`.forced`, :mod:`.loads` or :mod:`.synth`; what they share is only the bundle format
(:class:`aerohandling.measurements.bundle.Bundle`, :class:`~...bundle.Run`) and, for the
vehicle tests, the environment's plant :class:`aerohandling.vehicle.plant.VehiclePlant` (the
env's 20-state model, not the identification's single track). One caveat for the
``tire_saturation`` cases: the plant's Magic Formula is the project's one tyre formula, so an
identifier whose single track uses it (issue #13 item 6) shares the tyre *shape* with this
generator; the rest (steering system, roll, load transfer, relaxation, ride, the RK4
integration at 1 kHz, the per-case car) is the env's alone. Every case is a pure function
of its seed (``numpy.random.default_rng(seed)``; same seed -> bit-identical bundle).

Vehicle tests (:func:`vehicle_case`)
    * model: the env plant, 20 states (yaw-roll single track with roll dynamics, steering
      system wheel -- torsion bar -- pinion with EPS assist, Coulomb friction and deadband,
      Magic-Formula tyres with load sensitivity and lateral load transfer, first-order slip
      relaxation, half-car ride), angle mode (the input is the steering-WHEEL RATE, so the
      road-wheel angle comes out of the steering system, with its compliance under aligning
      torque), against the identifier's 2-state linear single track per unit mass;
    * discretisation: fixed-step RK4 at 1 kHz (``VehiclePlant`` dt = 2 ms, 2 sub-steps), the
      wheel-rate input held over each 2 ms step; the log is point-sampled at 100 Hz (the
      identifier filters and decimates to 20 Hz and integrates its own way);
    * speed: v(t) a smooth random profile within 10-35 m/s; the plant's speed parameter (and
      its speed-dependent EPS assist) is updated every 2 ms step (the plant is a constant-speed
      model: the speed is quasi-static, ax = dv/dt is logged from the profile);
    * vehicles: mass, yaw inertia (dynamic index k^2/(a b) 0.8-1.2), a/L, wheelbase, axle
      cornering stiffnesses and steering ratio drawn per case within the
      ranges of ``configs/vehicles/hatchback_c_segment.yaml`` and domain §2 (C-segment to
      mid-size SUV), roll stiffness and tyre friction too (:data:`VEHICLE_RANGES`);
    * starts: initial lateral velocity and yaw rate not at the steady state of the initial
      steering angle;
    * steering: a random multisine (0.08-1.5 Hz, amplitudes ~ 1/f) plus random ramp-steps,
      scaled to a target lateral acceleration (linear range: peaks 0.2-0.35 g; the
      ``tire_saturation`` cases: track-style, mu 0.8-1.0, peaks 0.6-0.8 g); logged
      delta_sw = true + white noise (0.03 deg) + quantisation (0.1 deg, a CAN angle's step);
    * sensor noise: white plus a little coloured (AR(1), pole 0.995 at 100 Hz) on r, ay, p, q;
      the logged ay is the road-plane lateral acceleration (a roll-compensated IMU: body roll
      does not tilt it, a road bank does);
    * injected effects (:data:`VT_EFFECTS`), truths in the identifier's conventions and
      names (``time_delay``: tau_s = -(the CAN lateness), since the identifier's tau delays
      the model input; ``speed_dependent_understeer``: cf_speed_slope of c_f (1 + s (v - 20));
      the drawn sign applied to bias, tilt, bank, speed slope and coupling,
      :data:`SIGNED_VT`). The null cases are the same drives in the linear range with
      nothing injected.
    * what a null is null FOR: the identifier's base model (linear single track, steering
      ratio, no relaxation, rigid steering). So every case but ``tire_relaxation`` has a
      relaxation length of :data:`SIGMA_NULL` (0.025 m: a slip lag <= 2.5 ms, below the
      log step), every case a torsion bar of :data:`TORSION_BAR_STIFF` (steering compliance
      under aligning torque < 0.3 % of the road-wheel angle; the vocabulary's
      ``steering_compliance`` is not injected by this generator), and the declared steering
      ratio is the plant's one, which is then also the effective one. The plant's other
      extra physics stays in every case, nulls included, because a real car has it and the
      vocabulary has no effect for it at these sizes: lateral load transfer and the Magic-Formula
      tyres' curvature at 0.2-0.35 g (a few % of the cornering force at the peaks; the
      vocabulary's ``tire_saturation`` is for the track-style 0.6-0.8 g cases), the steering
      system's friction and EPS deadband (wheel-angle scale errors ~1e-4 rad at the stiff
      torsion bar, below the 0.1 deg quantisation) and the half-car ride (no yaw or ay
      coupling in a constant-speed plant). Body roll is the exception: the plant's roll
      stiffness is multiplied by :data:`ROLL_STIFF_FACTOR` (and the damping by its square
      root) unless ``body_roll=True`` (and for ``imu_misalignment``, which needs a roll
      rate to leak), because the identifier's single track has no roll
      degree of freedom and a real roll mode (0.02-0.04 rad/s rms here) is measured to buy a
      4-10 ms input delay (and with it relaxation or a roll-rate leak) on 12 of 20 nulls with
      the geometry free (docs/identification.md, "Limits"); ``benchmarks/
      bench_vehicle_roll_nulls.py`` measures exactly that, with the roll left in.
    * logged: t, v, delta_sw, r, ay, ax, p, q (+ beta for about a third of the cases); the
      sidecar carries the wheelbase, and for about half the cases the declared steering ratio,
      mass, CG position and yaw radius of gyration.

Forced oscillation (:func:`forced_case`)
    * model: the FUM of ``configs/aero/ahmed_12p5.yaml``, G(p) = G0 + G1 p + G2 p^2 (the
      coefficients from :class:`~aerohandling.aero_models.transient.TransientAeroModel`),
      evaluated in the TIME domain on a 4 kHz grid: G0 q + G1 (L/U) q' + G2 (L/U)^2 q'' with
      q' and q'' by central differences of the sampled motion (the identifier and synth use
      the phasor G(j w) X e^{j w t}); the measurement chain (first-order lag, balance
      resonance) as continuous transfer functions through ``scipy.signal.lsim`` from a
      lead-in (no start transient in the record), a pure delay by interpolation on the fine
      grid; then an FIR anti-alias filter and decimation by 10 to 400 Hz
      (``scipy.signal.decimate``, zero phase);
    * records: non-integer cycle counts (3.3-6.8 cycles, at least 0.8 s), random phase;
      the usual 8 frequencies 1-12 Hz, each x 0.85-1.05 per case; one speed 30-45 m/s;
      motion amplitudes x 0.8-1.2 of 8 mm and 0.878 deg; 4 static runs per motion;
    * noise: turbulence as a continuous second-order low-pass (corner 6-15 Hz) of white noise
      on the fine grid, passing through the chain, plus AR(2) sensor noise at 400 Hz with
      poles other than synth's; noise levels drawn per case (0.7-1.5 x the example's);
    * effects (:data:`FO_EFFECTS`), with the issue's failing cases: a first-order lag on CZ
      only, a heave-input nonlinearity at 30-80 % of the linear part (72 % among them), a
      balance resonance at 18-30 Hz (22 Hz among them), a mains hum line (50 or 60 Hz).

Load series (:func:`load_case`)
    * model: FFT synthesis (Gaussian spectral amplitudes, random phases) of a von Karman-like
      spectrum S(f) ~ (1 + (f/fc)^2)^(-5/6) with a corner at St 0.03-0.08 (the identifier's
      load model is a low-order AR spectrum fitted per channel and speed; synth uses
      first-order low-pass AR processes); 500 Hz, 10 s runs, 2 runs per speed, one speed or
      three (30/40/50 m/s); 8 % white sensor noise; channels independent (``correlated``
      adds a shared part: the identifier's vocabulary calls that ``coupling``);
    * effects (:data:`LT_EFFECTS`): line (``periodic_disturbance``, 7-14 Hz), balance
      resonance (9-16 Hz, zeta 0.02-0.06, continuous TF), band = the wake peak
      (``coloured_disturbance``: a Gaussian bump in the synthesised spectrum at St 0.12-0.3,
      15 % wide, fixed in St across speeds; the null has no wake peak, since the
      identifier's vocabulary names a wake peak ``coloured_disturbance``), drift, offset
      (the second run's zero), coupling (CMZ += kappa CY).

Every case returns :class:`Case`: the bundle, the model to identify it with, the injected
effect and its truth (parameter name -> value, the identifier's parameter names), plus the
base truths (``base``), the conditions drawn (``meta``) and, for vehicle tests, noise-free
signals (``clean``: true and sensed r, roll rate, ay) for the physics tests.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from aerohandling.measurements.bundle import FORMAT, Bundle, Run, forced_oscillation_signals

VT, FO, LT = "vehicle_test", "forced_oscillation", "load_time_series"


@dataclass
class Case:
    """One benchmark case."""

    kind: str
    bundle: Bundle
    model: str  # base model to identify with
    effect: str | None
    truth: dict[str, float] = field(default_factory=dict)  # the effect's parameters
    channel: str | None = None  # the channel the effect is (mainly) on
    base: dict[str, float] = field(default_factory=dict)  # base-model truths (vehicle, body)
    meta: dict[str, Any] = field(default_factory=dict)  # conditions drawn
    clean: dict[str, np.ndarray] = field(default_factory=dict)  # noise-free signals (tests)

    def __post_init__(self) -> None:
        self.truth = {k: float(v) for k, v in self.truth.items()}
        self.base = {k: float(v) for k, v in self.base.items()}


def _bundle(kind, name, desc, fs, sig_meta, runs, body=None, vehicle=None) -> Bundle:
    side = {
        "format": FORMAT,
        "kind": kind,
        "description": desc,
        "sample_rate_hz": fs,
        "signals": sig_meta,
    }
    if body:
        side["body"] = body
    if vehicle:
        side["vehicle"] = vehicle
    if kind != VT:
        side["runs"] = {rid: r.meta for rid, r in runs.items()}
    return Bundle(
        Path(f"{name}.csv"),
        Path(f"{name}.json"),
        kind,
        desc,
        fs,
        sig_meta,
        body or {},
        vehicle or {},
        runs,
        side,
    )


def _ar1(rng, n, std, pole, lead=2000):
    """AR(1) coloured noise with standard deviation ``std``."""
    e = rng.standard_normal(n + lead) * np.sqrt(1 - pole**2)
    return signal.lfilter([1.0], [1.0, -pole], e)[lead:] * std


# =============================================================================== vehicle tests

#: effects the vehicle generator injects: (low, high) of the size drawn uniformly per case,
#: the truth parameter's name, the channel it is on. Sizes: what a road or track log shows.
VT_EFFECTS: dict[str, tuple[float, float, str, str]] = {
    "sensor_bias": (0.004, 0.012, "bias", "r"),  # yaw-rate bias, rad/s (sign random)
    # the logged (CAN) angle is LATE against the IMU by the drawn size s: dsw_log(t) =
    # dsw_true(t - s); the identifier's tau_s delays the model input, dsw_log(t - tau), so
    # the truth in its convention is tau_s = -s (negative)
    "time_delay": (0.05, 0.15, "tau_s", "r"),
    "first_order_lag": (0.05, 0.15, "tau_s", "r"),  # IMU yaw-rate filter, s
    "tire_relaxation": (0.6, 1.5, "sigma_m", "r"),  # relaxation length, m (others: SIGMA_NULL)
    "tire_saturation": (0.8, 1.0, "mu", "ay"),  # peak friction; high-ay drive (0.6-0.8 g)
    # r_meas = r + sin(tilt) p, 2-6 deg, sign random
    "imu_misalignment": (0.035, 0.1, "tilt_rad", "r"),
    "road_bank": (0.02, 0.05, "bank_rad", "ay"),  # crossfall, rad (sign random)
    "steering_friction": (0.015, 0.05, "play_rad", "r"),  # wheel-to-rack play (a width)
    # c_f (1 + cf_speed_slope (v - 20 m/s)) as the identifier's single track writes it;
    # size per m/s, sign random
    "speed_dependent_understeer": (0.008, 0.02, "cf_speed_slope", "r"),
    "coloured_disturbance": (0.8, 2.0, "fn_hz", "r"),  # aero yaw-moment gusts (band centre)
    "coupling": (0.08, 0.2, "kappa", "ay"),  # ay += kappa ax (sign random)
}
#: effects whose drawn sign is applied (both signs physical); play is a width, a delay of
#: the CAN angle, a filter, a relaxation length, a friction and a gust band have one sign
SIGNED_VT = ("sensor_bias", "imu_misalignment", "road_bank", "speed_dependent_understeer",
             "coupling")  # fmt: skip
#: relaxation length of every case but ``tire_relaxation``, m: the plant needs > 0 and its
#: RK4 sub-step (1 ms) needs v / sigma * 1 ms < 2.8 up to 35 m/s (0.01 m diverges); at
#: 0.025 m the slip lag sigma / v is <= 2.5 ms, a quarter of the 10 ms log step (the base
#: single track has no relaxation, so a null must not carry a detectable one: the yaw-rate
#: change from 0.025 to 0.05 m, about that from 0 to 0.025 m, is < 10 % of the yaw-rate
#: noise on a null drive (measured 2-3 %), see tests)
SIGMA_NULL = 0.025
#: torsion-bar stiffness of every case, N m/rad: 100 x the hatchback's 150 [est] so that the
#: steering system's compliance under aligning torque is negligible for the identifier's
#: base model (measured: road-wheel angle / (wheel angle / ratio) within 0.3 % of 1, see
#: tests); the file's 150 N m/rad gives ~6.5 % less road-wheel angle
TORSION_BAR_STIFF = 15000.0
#: roll stiffness multiplier of every case unless ``body_roll=True`` [est]: x40 brings the
#: roll-rate rms from 0.02-0.04 to below 0.001 rad/s, where the missing roll degree of
#: freedom of the identifier's single track costs nothing measurable (4 of 4 declared nulls
#: clean against 0 of 4 with the roll left in)
ROLL_STIFF_FACTOR = 40.0
#: per-case vehicle ranges (uniform), C-segment hatchback to mid-size SUV: domain §2 and
#: configs/vehicles/hatchback_c_segment.yaml (mass 1400, Iz 2500, a 1.05, L 2.62, c_f 85 k,
#: c_r 125 k, ratio 15, sigma 0.45) [est] ranges around them
VEHICLE_RANGES: dict[str, tuple[float, float]] = {
    "mass": (1150.0, 2000.0),  # kg
    "wheelbase": (2.5, 2.9),  # m
    "front_share": (0.36, 0.48),  # a / L
    "dynamic_index": (0.8, 1.2),  # k^2 / (a b)
    "cf_per_kg": (50.0, 75.0),  # front axle cornering stiffness / mass, N/rad/kg
    "cr_over_cf": (1.25, 1.7),  # rear / front (understeer)
    "ratio": (13.0, 17.5),  # steering ratio
    "roll_stiffness_per_kg": (45.0, 65.0),  # N m/rad/kg
}
FS_LOG = 100.0  # Hz, the log's rate
DT_SIM = 0.002  # s, plant step (2 RK4 sub-steps: 1 kHz)
DSW_NOISE = np.radians(0.03)  # rad, white steering-angle noise
DSW_QUANT = np.radians(0.1)  # rad, CAN steering-angle resolution [est]: typical 0.1 deg
NOISE_VT = {"r": 0.003, "ay": 0.12, "p": 0.004, "q": 0.004, "beta": 0.002, "v": 0.03}
COLOURED_VT = {"r": 0.001, "ay": 0.04, "p": 0.001, "q": 0.001}  # AR(1) part, pole 0.995
G = 9.80665


def _vehicle_params(rng, mu: float, sigma_override: float | None = None, body_roll=False):
    """A random car: the hatchback file with chassis, tyres, steering drawn per case; the roll
    stiffened by :data:`ROLL_STIFF_FACTOR` unless ``body_roll``."""
    from aerohandling.core.config import read_yaml, validate_mapping
    from aerohandling.vehicle.params import VehicleParams, _resolve

    d = read_yaml(_resolve("hatchback_c_segment", "vehicles"))
    u = {k: float(rng.uniform(*r)) for k, r in VEHICLE_RANGES.items()}
    m = u["mass"]
    L = u["wheelbase"]
    a = u["front_share"] * L
    b = L - a
    iz = u["dynamic_index"] * a * b * m
    cf = u["cf_per_kg"] * m
    cr = cf * u["cr_over_cf"]
    sigma = sigma_override if sigma_override is not None else SIGMA_NULL
    ch = d["chassis"]
    ch["mass"]["value"] = m
    ch["sprung_mass"]["value"] = 0.89 * m  # hatchback file ratio 1250 / 1400
    ch["yaw_inertia"]["value"] = iz
    ch["cg_to_front_axle"]["value"] = a
    ch["cg_to_rear_axle"]["value"] = b
    d["ride"]["cg_to_front_axle"]["value"] = a
    d["ride"]["cg_to_rear_axle"]["value"] = b
    d["ride"]["sprung_mass"]["value"] = 0.89 * m
    roll_k = 1.0 if body_roll else ROLL_STIFF_FACTOR
    d["roll"]["roll_stiffness"]["value"] = u["roll_stiffness_per_kg"] * m * roll_k
    d["roll"]["roll_damping"]["value"] *= float(np.sqrt(roll_k))
    ty = d["tyres"]
    ty["cornering_stiffness_front"]["value"] = cf
    ty["cornering_stiffness_rear"]["value"] = cr
    ty["relaxation_length"]["value"] = sigma
    ty["friction_coefficient"]["value"] = mu
    d["steering"]["ratio"]["value"] = u["ratio"]
    d["steering"]["torsion_bar_stiffness"]["value"] = TORSION_BAR_STIFF
    params = validate_mapping(d, VehicleParams, "independent vehicle")
    base = {
        "mass_kg": m,
        "wheelbase_m": L,
        "a_m": a,
        "b_m": b,
        "k2_m2": iz / m,
        "cf": cf / m,
        "cr": cr / m,
        "steering_ratio": u["ratio"],
        "sigma_m": sigma,
        "mu": mu,
        "yaw_inertia_kgm2": iz,
    }
    return params, base


def _speed_profile(rng, t):
    """Smooth speed within 10-35 m/s: a mean plus two slow sinusoids, clipped softly."""
    v0 = rng.uniform(14.0, 30.0)
    v = v0 + rng.uniform(2.0, 6.0) * np.sin(
        2 * np.pi * t / rng.uniform(25, 50) + rng.uniform(0, 6.3)
    )
    v += rng.uniform(0.5, 2.5) * np.sin(2 * np.pi * t / rng.uniform(6, 12) + rng.uniform(0, 6.3))
    return 10.0 + 25.0 / (1.0 + np.exp(-(v - 22.5) / 6.0))  # logistic map into (10, 35)


def _steering_shape(rng, t):
    """Unit-rms steering-wheel angle shape: multisine 0.08-1.5 Hz (~1/f) plus ramp-steps."""
    fr = np.sort(rng.uniform(0.08, 1.5, 12))
    x = np.zeros_like(t)
    for f in fr:
        x += np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) / (0.3 + f)
    # three ramp-steps (0.3-0.8 s ramps), held 2-5 s, random sign
    for _ in range(3):
        t0 = rng.uniform(0, max(t[-1] - 6, 0.5))
        w = rng.uniform(0.3, 0.8)
        hold = rng.uniform(2, 5)
        s = np.clip((t - t0) / w, 0, 1) - np.clip((t - t0 - w - hold) / w, 0, 1)
        x += rng.choice([-1.0, 1.0]) * 1.5 * s
    return x / np.std(x)


def _linear_ay_gain(base, v):
    """Steady-state lateral acceleration per steering-wheel angle of the linear car at v."""
    L, a, b = base["wheelbase_m"], base["a_m"], base["b_m"]
    K = (b / base["cf"] - a / base["cr"]) / L  # understeer gradient, rad/(m/s^2)... per unit mass
    return v**2 / (L + K * v**2) / base["steering_ratio"]


def _backlash(x, width):
    """Play of total ``width``: the output follows x only when x pushes it at an edge."""
    y = np.empty_like(x)
    yk = x[0]
    h = 0.5 * width
    for i, xi in enumerate(x):
        if xi - yk > h:
            yk = xi - h
        elif yk - xi > h:
            yk = xi + h
        y[i] = yk
    return y


def _band_noise_ct(rng, n, dt, fn, zeta, lead=4000):
    """Band-limited random signal: white noise through 2 zeta wn s / (s^2 + 2 zeta wn s +
    wn^2) by bilinear discretisation at dt; unit rms."""
    wn = 2 * np.pi * fn
    b, a = signal.bilinear([2 * zeta * wn, 0.0], [1.0, 2 * zeta * wn, wn**2], 1.0 / dt)
    x = signal.lfilter(b, a, rng.standard_normal(n + lead))[lead:]
    return x / np.std(x)


def simulate_plant(
    params: Any,
    v: np.ndarray,
    dsw: np.ndarray,
    x0: np.ndarray | None = None,
    mz: np.ndarray | None = None,
    fy: np.ndarray | None = None,
    cf_slope_per_mps: float = 0.0,
    log_every: int = 5,
    tyre_model: str = "magic_formula",
) -> dict[str, np.ndarray]:
    """Drive the env plant (:class:`~aerohandling.vehicle.plant.VehiclePlant`, angle mode,
    RK4 with 2 sub-steps of :data:`DT_SIM` / 2) along the steering-wheel angle ``dsw`` (rad,
    on the :data:`DT_SIM` grid; the plant's input is its rate, held over each step) at speed
    ``v`` (m/s, same grid: the speed parameter and the EPS assist updated every step), with
    aero yaw moment ``mz`` and side force ``fy`` (N m, N); ``cf_slope_per_mps``: front axle
    cornering stiffness c_f (1 - slope (v - 20 m/s)). Returns r, ay (kinematic, dvy/dt + v r),
    p (roll rate), q (ISO pitch rate), beta, vy, delta (road-wheel angle) every
    ``log_every``-th step, the initial state first."""
    from aerohandling.vehicle import plant as pl

    n_sim = dsw.size
    opts = pl.PlantOptions(speed=float(v[0]), steering_mode="angle", tyre_model=tyre_model,
                           integrator="rk4", substeps=2, dt=DT_SIM, parallel=False)  # fmt: skip
    plant = pl.VehiclePlant(params, 1, opts)
    plant.reset(x0)
    rate = np.diff(dsw) / DT_SIM
    mz = np.zeros(n_sim) if mz is None else mz
    fy = np.zeros(n_sim) if fy is None else fy
    n_log = (n_sim - 1) // log_every + 1
    rec = {k: np.empty(n_log) for k in ("r", "ay", "p", "q", "beta", "vy", "delta")}
    i_sp, i_as, i_cf = pl.PIDX["speed"], pl.PIDX["assist"], pl.PIDX["c_f"]
    cf0 = plant.p[0, i_cf]
    u = np.zeros((1, pl.N_U))

    def sample(j):
        x, y = plant.x[0], plant.y[0]
        rec["r"][j] = x[pl.R]
        rec["ay"][j] = y[pl.O_AY]
        rec["p"][j] = x[pl.P]
        rec["q"][j] = -x[pl.DTH]  # ISO pitch rate (nose down +); the ride's theta is nose up
        rec["beta"][j] = y[pl.O_BETA]
        rec["vy"][j] = x[pl.VY]
        rec["delta"][j] = y[pl.O_DELTA]

    sample(0)
    for k in range(n_sim - 1):
        vk = float(v[k])
        plant.p[0, i_sp] = vk
        plant.p[0, i_as] = pl.assist_gain(params, vk)
        if cf_slope_per_mps:
            plant.p[0, i_cf] = cf0 * (1.0 - cf_slope_per_mps * (vk - 20.0))
        u[0, pl.U_STEER] = rate[k]
        u[0, pl.U_MZ] = mz[k]
        u[0, pl.U_FY] = fy[k]
        plant.step(u)
        if (k + 1) % log_every == 0:
            sample((k + 1) // log_every)
    return rec


def vehicle_case(
    effect: str | None = None, seed: int = 0, duration: float = 60.0, body_roll: bool = False
) -> Case:
    """A road (or, for ``tire_saturation``, track) log of the env plant with ``effect``
    injected (``None``: a linear-range null); ``body_roll``: the plant's own roll stiffness
    (otherwise x :data:`ROLL_STIFF_FACTOR`). See the module docstring."""
    from aerohandling.vehicle import plant as pl

    if effect is not None and effect not in VT_EFFECTS:
        raise ValueError(f"unknown vehicle effect {effect!r}: allowed {sorted(VT_EFFECTS)}")
    rng = np.random.default_rng(seed)
    lo, hi, pname, channel = VT_EFFECTS[effect] if effect else (0.0, 0.0, "", "r")
    # the size and sign are drawn for a null too: the null of a seed has the same car and
    # the same drive as the effect cases of that seed
    u_size = rng.random()
    size = float(lo + (hi - lo) * u_size) if effect else 0.0
    sign = float(rng.choice([-1.0, 1.0]))
    if effect in SIGNED_VT:
        size *= sign
    saturating = effect == "tire_saturation"
    mu = size if saturating else 1.0
    sigma = size if effect == "tire_relaxation" else None
    # a roll-rate leak needs a roll rate: the misalignment cases keep the plant's roll
    params, base = _vehicle_params(rng, mu, sigma, body_roll or effect == "imu_misalignment")
    n_sim = int(round(duration / DT_SIM)) + 1
    ts = np.arange(n_sim) * DT_SIM
    v = _speed_profile(rng, ts)
    if saturating:  # a track: higher, steadier speed band
        v = 18.0 + 0.5 * (v - 10.0)
    shape = _steering_shape(rng, ts)
    gain = _linear_ay_gain(base, v)
    target_peak = rng.uniform(0.6, 0.8) * G * 1.25 if saturating else rng.uniform(0.2, 0.35) * G
    ay_lin = shape * gain
    scale = target_peak / np.quantile(np.abs(ay_lin), 0.995)
    dsw_true = shape * scale  # steering-wheel angle the driver applies, rad
    # what reaches the column: play between wheel and rack
    dsw_col = _backlash(dsw_true, size) if effect == "steering_friction" else dsw_true
    # gusts of aero yaw moment: band centre 0.8-2 Hz, zeta 0.3, rms (0.03-0.06) x m g L / 10
    # [est] (100-300 N m: what a gusty cross wind gives a car at these speeds)
    mz = np.zeros(n_sim)
    gust = {}
    if effect == "coloured_disturbance":
        std = float(rng.uniform(0.03, 0.06)) * base["mass_kg"] * G * base["wheelbase_m"] / 10
        mz = _band_noise_ct(rng, n_sim, DT_SIM, size, 0.3) * std
        gust = {"std_Nm": std, "zeta": 0.3}
    bank = size if effect == "road_bank" else 0.0
    fy = np.full(n_sim, -base["mass_kg"] * G * np.sin(bank))
    # non-steady start: wheel at its initial angle, pinion with it, vy and r off steady state
    x0 = np.zeros(pl.N_X)
    x0[pl.TSW] = dsw_col[0]
    x0[pl.TP] = dsw_col[0]
    x0[pl.VY] = rng.uniform(-0.4, 0.4)
    x0[pl.R] = rng.uniform(-0.06, 0.06)
    # truth in the single track's convention c_f (1 + s (v - 20)); the plant helper takes
    # the loss rate, c_f (1 - slope (v - 20))
    slope = -size if effect == "speed_dependent_understeer" else 0.0
    step_every = int(round(1.0 / (FS_LOG * DT_SIM)))
    rec = simulate_plant(params, v, dsw_col, x0, mz, fy, slope, step_every)
    n_log = rec["r"].size
    tl = np.arange(n_log) / FS_LOG
    idx = np.arange(n_log) * step_every
    vl = v[idx]
    r_true = rec["r"].copy()
    # lateral acceleration in the road plane: the kinematic one plus the bank's gravity part
    ay = rec["ay"] + G * np.sin(bank)
    r = r_true.copy()
    truth: dict[str, float] = {}
    if effect:
        truth[pname] = -size if effect == "time_delay" else size
    if effect == "imu_misalignment":
        r = r + np.sin(size) * rec["p"]
    if effect == "first_order_lag":  # sensor filter, applied at the simulation rate
        r_fine = np.interp(ts, tl, r_true)
        al = np.exp(-DT_SIM / size)
        r = signal.lfilter([1 - al], [1, -al], r_fine, zi=[r_fine[0] * al])[0][idx]
    if effect == "sensor_bias":
        r = r + size
    ax = np.gradient(vl, 1 / FS_LOG)
    if effect == "coupling":
        ay = ay + size * ax
    if effect == "coloured_disturbance":
        truth.update(gust)
    dsw_log = dsw_true[idx]
    if effect == "time_delay":  # the logged (CAN) angle is late against the IMU (tau = -size)
        dsw_log = np.interp(tl - size, ts, dsw_true, left=dsw_true[0])
    dsw_log = dsw_log + rng.standard_normal(n_log) * DSW_NOISE
    dsw_log = np.round(dsw_log / DSW_QUANT) * DSW_QUANT

    def noisy(name, x):
        out = x + rng.standard_normal(n_log) * NOISE_VT[name]
        if name in COLOURED_VT:
            out = out + _ar1(rng, n_log, COLOURED_VT[name], 0.995)
        return out

    log_beta = bool(rng.random() < 1 / 3)
    declared = bool(rng.random() < 0.5)
    sig = {
        "v": vl + rng.standard_normal(n_log) * NOISE_VT["v"],
        "delta_sw": dsw_log,
        "r": noisy("r", r),
        "ay": noisy("ay", ay),
        "ax": ax + rng.standard_normal(n_log) * 0.08,
        "p": noisy("p", rec["p"]),
        "q": noisy("q", rec["q"]),
    }
    sig_meta = {
        "t": {"unit": "s"},
        "v": {"unit": "m/s", "role": "input"},
        "delta_sw": {"unit": "rad", "role": "input"},
        "r": {"unit": "rad/s", "role": "output"},
        "ay": {"unit": "m/s^2", "role": "output"},
        "ax": {"unit": "m/s^2", "role": "output"},
        "p": {"unit": "rad/s", "role": "output"},
        "q": {"unit": "rad/s", "role": "output"},
    }
    if log_beta:
        sig["beta"] = rec["beta"] + rng.standard_normal(n_log) * NOISE_VT["beta"]
        sig_meta["beta"] = {"unit": "rad", "role": "output"}
    veh: dict[str, Any] = {"name": "independent plant car", "wheelbase_m": base["wheelbase_m"]}
    if declared:
        veh.update(
            steering_ratio=base["steering_ratio"],
            mass_kg=base["mass_kg"],
            a_m=base["a_m"],
            yaw_radius_of_gyration_m=float(np.sqrt(base["k2_m2"])),
            yaw_inertia_kgm2=base["yaw_inertia_kgm2"],
        )
    desc = f"independent vehicle test (env plant, RK4 1 kHz, 100 Hz log): {effect or 'nothing'}"
    runs = {"0": Run("0", tl, sig, {})}
    b = _bundle(VT, f"ind_vehicle_{effect or 'none'}", desc, FS_LOG, sig_meta, runs, vehicle=veh)
    meta = {
        "ay_peak_g": float(np.max(np.abs(rec["ay"])) / G),
        "v_range": [float(vl.min()), float(vl.max())],
        "beta_logged": log_beta,
        "declared": declared,
        "r0": float(x0[pl.R]),
        "vy0": float(x0[pl.VY]),
    }
    clean = {"r_true": r_true, "r_sensor": r, "p_true": rec["p"], "ay_sensor": ay,
             "ay_kin": rec["ay"], "ax": ax, "delta_sw_true": dsw_true[idx],
             "delta": rec["delta"]}  # fmt: skip
    return Case(VT, b, "single_track", effect, truth, channel, base, meta, clean)


# ========================================================================= forced oscillation

#: effects of the forced-oscillation generator: (low, high) size, truth parameter, channel
FO_EFFECTS: dict[str, tuple[float, float, str, str]] = {
    "added_mass": (0.5, 1.0, "c_m", "CZ"),  # fraction of the seed's c_m, c_j (QUM identifies)
    "aero_stiffness": (0.2, 0.5, "dG0", "CZ"),
    "aero_damping": (0.25, 0.6, "dG1", "CZ"),
    "time_delay": (0.001, 0.004, "tau_s", "CZ"),  # all outputs
    "first_order_lag": (0.002, 0.006, "tau_s", "CZ"),  # CZ only (the case)
    "sensor_resonance": (18.0, 30.0, "fn_hz", "CZ"),  # balance mode, all outputs
    "nonlinear_stiffness": (0.3, 0.8, "k2", "CZ"),  # heave k2 at this fraction of the linear
    "offset": (0.0015, 0.005, "offset", "CZ"),
    "drift": (0.002, 0.006, "rate_per_s", "CZ"),
    "coupling": (0.1, 0.3, "kappa", "CZ"),  # CZ += kappa CMY
    "periodic_disturbance": (0.0015, 0.004, "f_hz", "CZ"),  # mains hum 50/60 Hz, amplitude
    "coloured_disturbance": (0.003, 0.006, "fn_hz", "CZ"),  # band 20-35 Hz, rms
}
FS_FINE = 4000.0
FS_FO = 400.0
NOISE_FO = {"CX": 0.0045, "CZ": 0.0064, "CMY": 0.0031}  # the example's static-run levels


def _lsim(num, den, u, dt):
    """Continuous transfer function num/den driven by u on a uniform grid, from rest (the
    caller prepends a lead-in): what ``scipy.signal.lsim`` computes (exact for an input
    linear between samples), through the exact first-order-hold discretisation and
    ``lfilter`` (lsim's own loop is in Python, ~100 x slower on these lengths)."""
    b, a = _foh(tuple(map(float, num)), tuple(map(float, den)), float(dt))
    return signal.lfilter(b, a, u)


@functools.lru_cache(maxsize=64)
def _foh(num: tuple[float, ...], den: tuple[float, ...], dt: float):
    b, a, _ = signal.cont2discrete((num, den), dt, method="foh")
    return np.ravel(b), np.ravel(a)


def forced_case(effect: str | None = None, seed: int = 0, noise: float = 1.0) -> Case:
    """A shaker campaign (8 static, 16 dynamic runs at one speed) from the FUM by the
    time-domain route, with ``effect`` injected. See the module docstring. ``noise`` scales
    every noise (0: the noise-free response, for the physics tests; the random draws are
    the same)."""
    from dataclasses import replace

    from aerohandling.aero_models.ahmed import load_aero_params
    from aerohandling.aero_models.transient import TransientAeroModel

    if effect is not None and effect not in FO_EFFECTS:
        raise ValueError(
            f"unknown forced-oscillation effect {effect!r}: allowed {sorted(FO_EFFECTS)}"
        )
    rng = np.random.default_rng(seed)
    P = load_aero_params()
    L, A = P.L, P.A
    lo, hi, pname, channel = FO_EFFECTS[effect] if effect else (0.0, 0.0, "", "CZ")
    u_size = rng.random()
    size = float(lo + (hi - lo) * u_size) if effect else 0.0
    level = float(rng.uniform(0.7, 1.5))
    U = float(rng.uniform(30.0, 45.0))
    truth: dict[str, float] = {}
    if effect == "added_mass":
        P = replace(P, c_m=P.c_m * size, c_j=P.c_j * size)
        truth = {"c_m": P.c_m, "c_j": P.c_j}
    G0, G1, G2 = (np.array(g, float) for g in TransientAeroModel(P, "fum").coefficients())
    if effect == "aero_stiffness":
        G0d = G0.copy()
        G0d[0, 0] += size
        truth = {"dG0": size}
    else:
        G0d = G0
    if effect == "aero_damping":
        G1 = G1.copy()
        G1[0, 0] += size
        truth = {"dG1": size}
    amp = {
        "heave": 0.008 * rng.uniform(0.8, 1.2),
        "pitch": np.radians(0.878) * rng.uniform(0.8, 1.2),
    }
    k2 = 0.0
    if effect == "nonlinear_stiffness":
        qmax = amp["heave"] / L
        k2 = size * abs(G0[0, 0]) / qmax
        truth = {"k2": k2, "fraction_of_linear": size}
    hum = 0.0
    if effect == "periodic_disturbance":
        hum = float(rng.choice([50.0, 60.0]))
        truth = {"f_hz": hum, "amplitude": size}
    band_fn = 0.0
    if effect == "coloured_disturbance":
        band_fn = float(rng.uniform(20.0, 35.0))
        truth = {"fn_hz": band_fn, "std": size}
    if effect == "sensor_resonance":
        truth = {"fn_hz": size, "zeta": 0.04}
    if effect in ("time_delay", "first_order_lag"):
        truth = {"tau_s": size}
    if effect in ("offset", "drift", "coupling"):
        truth = {pname: size}
    freqs = np.sort(np.array([1, 2, 3, 4, 6, 8, 10, 12], float) * rng.uniform(0.85, 1.05, 8))
    turb_fc = float(rng.uniform(6.0, 15.0))
    dt = 1.0 / FS_FINE
    dec = int(FS_FINE / FS_FO)
    plan = []
    for motion in ("heave", "pitch"):
        for x in (-1.0, -0.5, 0.5, 1.0):
            plan.append((motion, 0.0, x * amp[motion]))
        for f in freqs:
            plan.append((motion, float(f), amp[motion]))
    runs: dict[str, Run] = {}
    lead_s = 0.5
    for k, (motion, f, a) in enumerate(plan):
        rid = f"{motion[0]}{k:02d}"
        if f == 0:
            dur = 1.0
        else:
            dur = max(rng.uniform(3.3, 6.8) / f, 0.8)
        n_out = int(round(dur * FS_FO))
        n_lead = int(round(lead_s * FS_FINE))
        n_f = n_out * dec + n_lead + 400  # 400 samples after for the decimation edges
        tf = (np.arange(n_f) - n_lead) * dt
        qz = np.zeros(n_f)
        qt = np.zeros(n_f)
        if f == 0:
            if motion == "heave":
                qz[:] = a / L
            else:
                qt[:] = a
        else:
            ph = rng.uniform(0, 2 * np.pi)
            s = np.sin(2 * np.pi * f * tf + ph)
            if motion == "heave":
                qz = a / L * s
            else:
                qt = a * s
        q = np.vstack([qz, qt])
        dq = np.gradient(q, dt, axis=1)
        ddq = np.gradient(dq, dt, axis=1)
        tau = L / U
        G0r = G0d if f > 0 else G0
        lin = G0r @ q + G1 @ dq * tau + G2 @ ddq * tau**2
        lin[0] += k2 * qz**2
        turb = {}
        for c in ("CX", "CZ", "CMY"):
            wn = 2 * np.pi * turb_fc
            w = rng.standard_normal(n_f)
            x = _lsim([wn**2], [1.0, 1.4 * wn, wn**2], w, dt)
            turb[c] = x / (np.std(x[n_lead:]) + 1e-30) * NOISE_FO[c] * level * 0.8 * noise
        out = {"CX": 0.2299 + turb["CX"], "CZ": lin[0] + turb["CZ"], "CMY": lin[1] + turb["CMY"]}
        if effect == "coupling":
            out["CZ"] = out["CZ"] + size * out["CMY"]
        if effect == "first_order_lag":
            out["CZ"] = _lsim([1.0], [size, 1.0], out["CZ"], dt)
        if effect == "sensor_resonance":
            wn = 2 * np.pi * size
            for c in out:
                m0 = out[c][:n_lead].mean() if n_lead else 0.0
                out[c] = _lsim([wn**2], [1.0, 2 * 0.04 * wn, wn**2], out[c] - m0, dt) + m0
        if effect == "time_delay":
            for c in out:
                out[c] = np.interp(tf - size, tf, out[c])
        out["CZ"] = out["CZ"] + P.CZ_mean
        out["CMY"] = out["CMY"] + P.CMY_mean
        # anti-alias + decimate (FIR, zero phase), then cut lead-in and tail
        sl = slice(n_lead // dec, n_lead // dec + n_out)
        sig = {}
        for c, x in out.items():
            sig[c] = signal.decimate(x, dec, ftype="fir", zero_phase=True)[sl]
        zlog = signal.decimate(qz * L, dec, ftype="fir", zero_phase=True)[sl]
        thlog = signal.decimate(qt, dec, ftype="fir", zero_phase=True)[sl]
        t = np.arange(n_out) / FS_FO
        a_ar = np.array([1.0, -1.1, 0.3])  # sensor AR(2), poles 0.5 and 0.6
        for c in sig:
            e = signal.lfilter([1.0], a_ar, rng.standard_normal(n_out + 500))[500:]
            sig[c] = sig[c] + e / np.std(e) * NOISE_FO[c] * level * 0.6 * noise
        if effect == "offset" and f > 0:
            sig["CZ"] = sig["CZ"] + size
        if effect == "drift":
            sig["CZ"] = sig["CZ"] + size * (t - t.mean())
        if effect == "periodic_disturbance":
            sig["CZ"] = sig["CZ"] + size * np.sin(2 * np.pi * hum * t + rng.uniform(0, 6.3))
        if effect == "coloured_disturbance":
            sig["CZ"] = sig["CZ"] + _band_noise_ct(rng, n_out, 1 / FS_FO, band_fn, 0.1) * size
        signals = {
            "z": zlog + rng.standard_normal(n_out) * 2e-5 * noise,
            "theta": thlog + rng.standard_normal(n_out) * 2e-5 * noise,
            **sig,
        }
        meta = {
            "motion": motion,
            "f_hz": f,
            "amplitude": a,
            "amplitude_unit": "m" if motion == "heave" else "rad",
            "U_mps": U,
        }
        runs[rid] = Run(rid, t, signals, meta)
    sig_meta = forced_oscillation_signals()
    body = {"L_m": L, "A_m2": A, "V_m3": P.V, "IV_m5": P.IV, "rho_kgm3": 1.2}
    desc = (
        f"independent forced oscillation (FUM, time domain 4 kHz -> 400 Hz): {effect or 'nothing'}"
    )
    b = _bundle(FO, f"ind_fo_{effect or 'none'}", desc, FS_FO, sig_meta, runs, body=body)
    model = "qum" if effect == "added_mass" else "fum"
    base = {"c_m": P.c_m, "c_j": P.c_j}
    meta = {"U_mps": U, "noise_level": level, "turbulence_fc_hz": turb_fc}
    return Case(FO, b, model, effect, truth, channel, base, meta)


# =============================================================================== load series

#: effects of the load-series generator: (low, high) size, truth parameter, channel
LT_EFFECTS: dict[str, tuple[float, float, str, str]] = {
    "periodic_disturbance": (0.15, 0.4, "f_hz", "CY"),  # line at 7-14 Hz, amplitude / rms
    "sensor_resonance": (0.02, 0.06, "fn_hz", "CY"),  # balance mode 9-16 Hz: zeta
    "coloured_disturbance": (0.5, 1.0, "st", "CY"),  # wake peak at St 0.12-0.3, rms / rms
    "drift": (0.05, 0.15, "rate_per_s", "CY"),  # CY per s, in units of rms / 10 s
    "offset": (0.2, 0.5, "max_abs_offset", "CY"),  # second run's zero shift / rms
    "coupling": (0.3, 0.8, "kappa", "CMZ"),  # CMZ += kappa CY
}
FS_LT = 500.0
LOAD_RMS_LT = {"CY": 0.012, "CMZ": 0.005, "CMX": 0.0035}


def _fft_process(rng, n, fs, psd_fn):
    """A stationary Gaussian series with one-sided PSD ``psd_fn(f)`` by FFT synthesis
    (random phases, Rayleigh amplitudes); unit rms."""
    f = np.fft.rfftfreq(n, 1 / fs)
    S = psd_fn(f)
    S[0] = 0.0
    spec = np.sqrt(S) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    x = np.fft.irfft(spec, n)
    return x / np.std(x)


def load_case(
    effect: str | None = None, seed: int = 0, duration: float = 10.0, correlated: bool = False
) -> Case:
    """Load fluctuations of a 28 % hatchback model at one or three speeds by FFT synthesis
    of a von Karman-like spectrum, with ``effect`` injected (``coloured_disturbance``: the
    wake peak). ``correlated``: CMZ and CMX share 40 % of CY's smooth part (coherent loads;
    the identifier calls that ``coupling``, so the benchmark's nulls leave it off)."""
    if effect is not None and effect not in LT_EFFECTS:
        raise ValueError(f"unknown load-series effect {effect!r}: allowed {sorted(LT_EFFECTS)}")
    rng = np.random.default_rng(seed)
    L, A = 1.183, 0.16668
    D = np.sqrt(A)
    lo, hi, pname, channel = LT_EFFECTS[effect] if effect else (0.0, 0.0, "", "CY")
    u_size = rng.random()
    size = float(lo + (hi - lo) * u_size) if effect else 0.0
    speeds = (40.0,) if rng.random() < 0.5 else (30.0, 40.0, 50.0)
    st_c = rng.uniform(0.03, 0.08)
    line_f = float(rng.uniform(7.0, 14.0))
    res_f = float(rng.uniform(9.0, 16.0))
    st_band = float(rng.uniform(0.12, 0.3))
    n = int(duration * FS_LT)
    t = np.arange(n) / FS_LT
    runs: dict[str, Run] = {}
    truth: dict[str, float] = {}
    y = LOAD_RMS_LT["CY"]
    if effect == "periodic_disturbance":
        truth = {"f_hz": line_f, "amplitude": size * y * np.sqrt(2)}  # peak amplitude
    if effect == "sensor_resonance":
        truth = {"fn_hz": res_f, "zeta": size}
    if effect == "coloured_disturbance":
        truth = {"st": st_band, "std": size * y}
    if effect == "drift":
        truth = {"rate_per_s": size * y / 10.0}
    if effect == "offset":
        truth = {"max_abs_offset": size * y}
    if effect == "coupling":
        truth = {"kappa": size}
    k = 0
    for U in speeds:
        fc, fw = st_c * U / D, st_band * U / D

        def smooth(f, fc=fc):
            return (1 + (f / fc) ** 2) ** (-5 / 6)

        def wake(f, fw=fw):  # the wake peak: a Gaussian bump, 15 % wide
            return np.exp(-0.5 * ((f - fw) / (0.15 * fw)) ** 2)

        for _ in range(2):
            sig = {}
            common = np.zeros(n)
            for c, rms in LOAD_RMS_LT.items():  # CY first
                x = _fft_process(rng, n, FS_LT, smooth)
                if correlated:
                    x = 0.4 * common + np.sqrt(1 - 0.16) * x if c != "CY" else x
                sig[c] = x * rms + rng.standard_normal(n) * 0.08 * rms
                if c == "CY":
                    common = x
            rid = f"r{k:02d}"
            if effect == "periodic_disturbance":
                sig["CY"] = sig["CY"] + size * y * np.sqrt(2) * np.sin(
                    2 * np.pi * line_f * t + rng.uniform(0, 6.3)
                )
            if effect == "sensor_resonance":
                wn = 2 * np.pi * res_f
                for c in sig:
                    pad = np.r_[np.zeros(2000), sig[c]]
                    sig[c] = _lsim([wn**2], [1.0, 2 * size * wn, wn**2], pad, 1 / FS_LT)[2000:]
            if effect == "coloured_disturbance":
                sig["CY"] = sig["CY"] + _fft_process(rng, n, FS_LT, wake) * size * y
            if effect == "drift":
                sig["CY"] = sig["CY"] + truth["rate_per_s"] * (t - t.mean())
            if effect == "offset" and k == 1:
                sig["CY"] = sig["CY"] + size * y
            if effect == "coupling":
                sig["CMZ"] = sig["CMZ"] + size * sig["CY"]
            m = {"U_mps": U, "config": "baseline"}
            runs[rid] = Run(rid, t.copy(), sig, m)
            k += 1
    sig_meta = {"t": {"unit": "s"}, **{c: {"unit": "1", "role": "output"} for c in LOAD_RMS_LT}}
    body = {"L_m": L, "A_m2": A, "U_mps": speeds[0]}
    desc = f"independent load series (FFT synthesis, von Karman + wake peak): {effect or 'nothing'}"
    b = _bundle(LT, f"ind_loads_{effect or 'none'}", desc, FS_LT, sig_meta, runs, body=body)
    meta = {"speeds": list(speeds), "st_corner": st_c, "correlated": correlated}
    return Case(LT, b, "spectral", effect, truth, channel, {}, meta)


GENERATORS = {VT: vehicle_case, FO: forced_case, LT: load_case}
EFFECTS_BY_KIND = {VT: VT_EFFECTS, FO: FO_EFFECTS, LT: LT_EFFECTS}


def case(kind: str, effect: str | None, seed: int) -> Case:
    """The case of ``kind`` with ``effect`` (None: a null) for ``seed``."""
    if kind not in GENERATORS:
        raise ValueError(f"unknown data kind {kind!r}: allowed {sorted(GENERATORS)}")
    return GENERATORS[kind](effect, seed)


def write(c: Case, path: str | Path) -> Path:
    """Write a case's bundle to disk (CSV + sidecar, :func:`~...bundle.write_bundle`), e.g. to
    run ``aerohandling identify`` on it."""
    from aerohandling.measurements.bundle import write_bundle

    b = c.bundle
    runs = {rid: {"t": r.t, **r.signals} for rid, r in b.runs.items()}
    return write_bundle(
        path,
        b.kind,
        b.sample_rate_hz,
        runs,
        {k: v for k, v in b.signals.items() if k != "t"},
        body=b.body or None,
        runs_meta={rid: r.meta for rid, r in b.runs.items()} if b.kind != VT else None,
        vehicle=b.vehicle or None,
        description=b.description,
    )


if __name__ == "__main__":  # python -m aerohandling.identification.independent KIND EFFECT SEED OUT
    import json
    import sys

    if len(sys.argv) != 5:
        sys.exit(f"usage: {Path(sys.argv[0]).name} KIND EFFECT|none SEED OUT.csv")
    kind, eff, seed, out = sys.argv[1:]
    c = case(kind, None if eff == "none" else eff, int(seed))
    p = write(c, out)
    print(p, json.dumps({"model": c.model, "effect": c.effect, "truth": c.truth}))
