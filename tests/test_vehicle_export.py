"""An identified single track exported as a vehicle YAML: loads, drives, round-trips."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import gymnasium as gym
import numpy as np
import pytest
import yaml

import aerohandling.envs  # noqa: F401  (registers the env)
from aerohandling.core.config import ConfigError
from aerohandling.vehicle import load_vehicle
from aerohandling.vehicle.export import vehicle_yaml, write_vehicle_yaml
from aerohandling.vehicle.params import DEFAULT_VEHICLE
from aerohandling.vehicle.single_track import SingleTrackParams

IDENT = SingleTrackParams(
    wheelbase=2.70, a=1.15, k2=1.62, steering_ratio=13.8, cf=72.0, cr=95.0,
    relaxation_length=0.6, mu_f=0.95, mu_r=0.95,
)  # fmt: skip


def assert_same(a: SingleTrackParams, b: SingleTrackParams) -> None:
    for f in fields(SingleTrackParams):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert x == pytest.approx(y, rel=1e-12, abs=1e-15), f.name


def test_export_loads_round_trips_and_marks_provenance(tmp_path):
    path = write_vehicle_yaml(
        tmp_path / "car.yaml", IDENT, mass=1650.0, name="rav4_identified",
        source="data/real/x.csv", date="2026-12-18",
    )  # fmt: skip
    vp = load_vehicle(path)
    back = SingleTrackParams.from_vehicle(vp)
    assert_same(back, IDENT)
    assert vp.chassis.mass.value == 1650.0
    assert vp.tyres.cornering_stiffness_front.value == pytest.approx(72.0 * 1650)
    assert vp.chassis.yaw_inertia.value == pytest.approx(1.62 * 1650)
    src = "identified from data/real/x.csv (aerohandling identify, 2026-12-18)"
    assert vp.steering.ratio.source == src and not vp.steering.ratio.estimate
    assert vp.tyres.friction_coefficient.source == src
    assert "vehicle.mass_kg" in vp.chassis.mass.source
    # the rest is the template's, marked
    assert vp.roll.roll_stiffness.estimate
    assert vp.roll.roll_stiffness.note.startswith("template hatchback_c_segment: not identified")
    assert vp.roll.roll_stiffness.value == 75000.0
    # sprung mass and inertias scaled with the mass
    assert vp.chassis.sprung_mass.value == pytest.approx(1250.0 * 1650 / 1400)
    assert vp.ride.cg_to_front_axle.value == 1.15
    text = path.read_text()
    assert text.startswith("# Vehicle rav4_identified: single track identified from")


def test_linear_identification_round_trips_with_flags_and_no_mass():
    lin = replace(IDENT, relaxation_length=0.0, mu_f=math.inf, mu_r=math.inf)
    doc = vehicle_yaml(lin, mass=None, name="lin", source="a.csv", date="2026-01-01")
    data = yaml.safe_load(doc)
    assert data["chassis"]["mass"]["estimate"] is True
    assert data["tyres"]["relaxation_length"]["estimate"] is True  # the template's
    assert data["tyres"]["friction_coefficient"]["estimate"] is True
    from aerohandling.core.config import validate_mapping
    from aerohandling.vehicle.params import VehicleParams

    vp = validate_mapping(data, VehicleParams, "doc")
    assert_same(SingleTrackParams.from_vehicle(vp, saturation=False, relaxation=False), lin)
    assert vp.chassis.mass.value == 1400.0


def test_what_a_vehicle_file_cannot_hold_is_named():
    p = replace(IDENT, mu_r=1.1, steering_play=0.02, cf_speed_slope=-0.004)
    doc = vehicle_yaml(p, mass=1500.0, name="x", source="b.csv", date="2026-01-01")
    head = [ln for ln in doc.splitlines() if ln.startswith("#")]
    assert any("mu_f 0.95, mu_r 1.1" in ln for ln in head)
    assert any("steering_play = 0.02" in ln and "cf_speed_slope = -0.004" in ln for ln in head)
    assert yaml.safe_load(doc)["tyres"]["friction_coefficient"]["value"] == 0.95


def test_an_implausible_identification_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match="steering.ratio"):
        vehicle_yaml(replace(IDENT, steering_ratio=57.0), mass=None, name="x", source="c")
    with pytest.raises(ValueError, match="mass must be a positive number"):
        vehicle_yaml(IDENT, mass=-3.0, name="x", source="c")


def test_exported_vehicle_drives_the_lane_keep_env(tmp_path):
    path = write_vehicle_yaml(tmp_path / "car.yaml", IDENT, mass=1650.0, name="id",
                              source="d.csv", date="2026-01-01")  # fmt: skip
    env = gym.make("aerohandling/LaneKeep-v0", vehicle=str(path), privileged_info=True)
    obs, info = env.reset(seed=3)
    for k in range(100):
        obs, rew, term, trunc, info = env.step(np.array([0.3 * np.sin(0.1 * k)], np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(rew) and not term
    env.close()
    # the same steering on the template car gives a different response: the file is used
    env2 = gym.make("aerohandling/LaneKeep-v0", privileged_info=True)
    obs2, _ = env2.reset(seed=3)
    for k in range(100):
        obs2, *_ = env2.step(np.array([0.3 * np.sin(0.1 * k)], np.float32))
    env2.close()
    assert not np.allclose(obs, obs2)


def test_aero_reference_point_is_mid_wheelbase_forward_positive():
    """ref_point_x is the reference point minus the CG, x forward (params.AeroBody): the
    template's car (a 1.05, L 2.62) exports its own -0.26 m, and the template's text says
    what the value is."""
    vp = load_vehicle(DEFAULT_VEHICLE)
    p = SingleTrackParams.from_vehicle(vp)
    d = yaml.safe_load(vehicle_yaml(p, mass=vp.chassis.mass.value, name="x", source="self"))
    assert vp.aero.ref_point_x.value == pytest.approx(-0.26)
    assert d["aero"]["ref_point_x"]["value"] == pytest.approx(vp.aero.ref_point_x.value)
    assert d["aero"]["ref_point_x"]["value"] == pytest.approx((p.a - p.b) / 2)
    assert "(a - b)/2" in vp.aero.ref_point_x.source and "(a+b)/2 - a" not in (
        vp.aero.ref_point_x.source
    )


def test_assumed_fields_are_marked_estimates_not_identified():
    """A geometry the identification assumed (a sidecar without vehicle.a_m) is written as an
    estimate with the reason, not as identified; an unknown field name is refused."""
    p = SingleTrackParams(2.6, 1.1, 1.6, 15.0, 60.0, 90.0)
    doc = yaml.safe_load(vehicle_yaml(p, mass=1500.0, name="x", source="d.csv",
                                      estimated={"a": "default a/L = 0.42"}))  # fmt: skip
    for sec in ("chassis", "ride"):
        q = doc[sec]["cg_to_front_axle"]
        assert q["estimate"] is True and "default a/L = 0.42" in q["note"]
        assert "source" not in q
    assert doc["steering"]["ratio"]["source"].startswith("identified from d.csv")
    assert doc["chassis"]["yaw_inertia"]["source"].startswith("identified from d.csv")
    with pytest.raises(ValueError, match="unknown field.*'mass'"):
        vehicle_yaml(p, mass=None, name="x", source="d.csv", estimated={"mass": "?"})
