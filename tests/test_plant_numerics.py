"""Plant numerics: batching, determinism, long runs, bad input, parameter validation, road."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.signal import cont2discrete, welch

from aerohandling.core.config import ConfigError
from aerohandling.vehicle import PlantOptions, VehiclePlant, load_vehicle
from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.linear import zoh
from aerohandling.vehicle.params import load_ride
from aerohandling.vehicle.road import RoadProfile, iso8608_psd


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def _inputs(n: int, steps: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    u = np.zeros((steps, n, pl.N_U))
    u[:, :, pl.U_STEER] = 0.05 * rng.standard_normal((steps, n))
    u[:, :, pl.U_FY] = 200 * rng.standard_normal((steps, n))
    u[:, :, pl.U_MZ] = 150 * rng.standard_normal((steps, n))
    u[:, :, pl.U_MX] = 80 * rng.standard_normal((steps, n))
    u[:, :, pl.U_ZF0] = 0.003 * rng.standard_normal((steps, n))
    return u


@pytest.mark.parametrize(
    "opts",
    [
        PlantOptions(),
        PlantOptions(tyre_model="linear"),
        PlantOptions(steering_mode="torque"),
    ],
    ids=["rk4-mf", "zoh", "rk4-torque"],
)
def test_batched_equals_single_bitwise(vehicle, opts):
    n, steps = 70, 200  # serial by default (use_parallel); test_threads: parallel == serial
    u = _inputs(n, steps, 1)
    batch = VehiclePlant(vehicle, n, opts)
    for k in range(steps):
        batch.step(u[k])
    for car in (0, 33, 69):
        single = VehiclePlant(vehicle, 1, opts)
        for k in range(steps):
            y = single.step(u[k, car : car + 1])
        assert np.array_equal(single.x[0], batch.x[car])
        assert np.array_equal(y[0], batch.y[car])


def test_same_inputs_bit_identical(vehicle):
    u = _inputs(3, 300, 7)
    runs = []
    for _ in range(2):
        plant = VehiclePlant(vehicle, 3)
        for k in range(300):
            plant.step(u[k])
        runs.append(plant.x.copy())
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("minutes", [pytest.param(60, marks=pytest.mark.slow), 6])
def test_one_simulated_hour_stays_bounded(vehicle, minutes):
    """One hour (reduced: 6 min) at 120 km/h, hands on (a proportional lane keeper), random
    aero and road."""
    plant = VehiclePlant(vehicle, 1)
    road = RoadProfile("B", [3])
    rng = np.random.default_rng(3)
    u = plant.zero_input()
    steps = minutes * 6000
    noise = rng.standard_normal((steps // 1000 + 1, 1000, 3))
    peak = np.zeros(pl.N_X)
    yaw = np.empty(steps // 10)
    U = plant.speed
    for k in range(steps):
        x = plant.x[0]
        if k % 1000 == 0:
            blk = noise[k // 1000]
        target = -15.0 * (0.05 * x[pl.Y] + 0.5 * x[pl.PSI])  # steering-wheel angle, rad
        u[0, pl.U_STEER] = np.clip(5.0 * (target - x[pl.TSW]), -5, 5)
        u[0, pl.U_FY : pl.U_MX + 1] = blk[k % 1000] * (150.0, 100.0, 60.0)
        if k % 10 == 0:
            u[0, pl.U_ZF0 : pl.U_ZR0 + 1] = road.heights(np.array([U * k * 0.01]), 2.62)[0]
        plant.step(u)
        if k % 10 == 0:
            np.maximum(peak, np.abs(plant.x[0]), out=peak)
            yaw[k // 10] = plant.x[0, pl.R]
    assert np.isfinite(plant.x).all()
    assert peak[pl.Y] < 1.0 and peak[pl.R] < 0.2 and peak[pl.PHI] < 0.05
    assert peak[pl.Z] < 0.05 and peak[pl.ZF] < 0.05
    # stationary, not growing: the yaw-rate rms of the last sixth within 25 % of the first
    # sixth's (the hour: 0.0565 and 0.0612 rad/s measured); the slow lateral wander needs
    # minutes to build up, so the reduced run's last minute is held to the hour's value
    w = yaw.size // 6
    first, last = yaw[100 : 100 + w].std(), yaw[-w:].std()
    assert last == pytest.approx(first if minutes >= 60 else 0.0612, rel=0.25)


def test_nan_and_inf_inputs_raise(vehicle):
    plant = VehiclePlant(vehicle, 2)
    u = plant.zero_input()
    u[1, pl.U_MZ] = np.nan
    before = plant.x.copy()
    with pytest.raises(ValueError, match=r"car 1, 'M_z'"):
        plant.step(u)
    assert np.array_equal(before, plant.x)  # nothing was advanced
    u[1, pl.U_MZ] = np.inf
    with pytest.raises(ValueError, match="non-finite input"):
        plant.step(u)
    with pytest.raises(ValueError, match="shape"):
        plant.step(np.zeros((3, pl.N_U)))


def test_bad_options_raise(vehicle):
    with pytest.raises(ValueError, match="integrator"):
        VehiclePlant(vehicle, 1, PlantOptions(integrator="euler"))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="speed"):
        VehiclePlant(vehicle, 1, PlantOptions(speed=-3.0))
    with pytest.raises(ValueError, match="dt"):
        VehiclePlant(vehicle, 1, PlantOptions(dt=0.0))


def _write(tmp_path, mutate) -> str:
    from aerohandling.core.config import config_path

    data = yaml.safe_load(config_path("vehicles", "hatchback_c_segment.yaml").read_text())
    mutate(data)
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_negative_mass_names_file_field_and_range(tmp_path):
    path = _write(tmp_path, lambda d: d["chassis"]["mass"].update(value=-1400.0))
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    msg = str(err.value)
    assert path in msg and "chassis.mass" in msg and "> 0" in msg


def test_wrong_type_and_missing_field(tmp_path):
    path = _write(tmp_path, lambda d: d["tyres"]["relaxation_length"].update(value="long"))
    with pytest.raises(ConfigError, match=r"tyres\.relaxation_length\.value"):
        load_vehicle(path)
    path = _write(tmp_path, lambda d: d["tyres"]["relaxation_length"].update(value=True))
    with pytest.raises(ConfigError, match=r"tyres\.relaxation_length\.value': value must be a"):
        load_vehicle(path)  # a YAML boolean is not the number 1
    path = _write(tmp_path, lambda d: d["steering"].pop("ratio"))
    with pytest.raises(ConfigError, match=r"steering\.ratio': missing required field"):
        load_vehicle(path)


def test_parameter_without_provenance_is_refused(tmp_path):
    path = _write(tmp_path, lambda d: d["roll"]["roll_stiffness"].pop("source"))
    with pytest.raises(ConfigError, match=r"roll\.roll_stiffness.*'estimate: true'"):
        load_vehicle(path)


def test_unknown_vehicle_lists_allowed():
    with pytest.raises(ConfigError, match="allowed .*hatchback_c_segment"):
        load_vehicle("no_such_car")


def test_ride_section_of_vehicle_file():
    r = load_ride("hatchback_c_segment")
    assert r.ride.unsprung_mass.value == 32.8


@pytest.mark.parametrize("length", [pytest.param(10_000.0, marks=pytest.mark.slow), 3_000.0])
def test_iso8608_profile_psd_and_rear_delay(length):
    road = RoadProfile("B", [11])
    ds = 0.1
    s = np.arange(0.0, length, ds)
    h = np.empty((s.size, 2))
    for i, sj in enumerate(s):
        h[i] = road.heights(np.array([sj]), 2.62)[0]
    n, g = welch(h[:, 0], fs=1 / ds, nperseg=4096)
    band = (n > 0.05) & (n < 2.0)
    ratio = g[band] / iso8608_psd(n[band], "B", cutoff=0.01)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.1)
    # the rear axle reads the same profile 2.62 m later (26.2 samples at 0.1 m)
    road2 = RoadProfile("B", [11])
    front_later = np.array([road2.heights(np.array([sj]), 0.0)[0, 0] for sj in s[:5000] - 2.62])
    assert np.allclose(front_later[100:], h[100:5000, 1], atol=1e-12)


def test_road_classes_scale_by_four():
    a, c = RoadProfile("A", [1]), RoadProfile("C", [1])
    assert c.stationary_std / a.stationary_std == pytest.approx(4.0)
    with pytest.raises(ValueError, match="allowed"):
        RoadProfile("E", [1])


def test_zoh_is_the_exact_discretisation(vehicle):
    """zoh: exact for x' = A x + B u with u held (first-order lag, ramp integrator) and the
    same as scipy's zero-order hold on the plant's linear model; StateSpace.discretize is it."""
    a, b, dt = -4.0, 2.0, 0.05
    ad, bd = zoh(np.array([[a]]), np.array([[b, 0.0]]), dt)
    assert ad[0, 0] == pytest.approx(np.exp(a * dt), rel=1e-14)
    assert bd[0] == pytest.approx([b / a * (np.exp(a * dt) - 1.0), 0.0], rel=1e-14)
    ad, bd = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), dt)
    np.testing.assert_allclose(ad, [[1.0, dt], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(bd[:, 0], [dt * dt / 2, dt], atol=1e-15)
    ss = pl.linearize(pl.pack_parameters(vehicle, linear=True))
    ad, bd = zoh(ss.A, ss.B, 0.01)
    ref = cont2discrete((ss.A, ss.B, ss.C, ss.D), 0.01, method="zoh")
    np.testing.assert_allclose(ad, ref[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bd, ref[1], rtol=1e-12, atol=1e-14)
    same = ss.discretize(0.01)
    assert np.array_equal(same[0], ad) and np.array_equal(same[1], bd)
