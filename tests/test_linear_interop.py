"""The linear plant handed to scipy.signal and python-control: same responses, same names."""

from __future__ import annotations

import sys
import warnings

import control  # the optional extra 'control', in 'test'
import numpy as np
import pytest
from scipy import signal

from aerohandling.vehicle import linearize, load_vehicle, pack_parameters
from aerohandling.vehicle.analysis import closed_form, steady_cornering

U = 120 / 3.6  # m/s
F = np.geomspace(0.05, 5.0, 60)  # Hz
DT = 0.01  # s, the plant's control step


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def plant(vehicle):
    """Linear plant at 120 km/h, angle interface (input 'steer' = steering-wheel rate, rad/s),
    with the yaw rate r appended as an output."""
    ss = linearize(pack_parameters(vehicle, U, "angle", "linear", linear=True))
    return ss.with_state_outputs(["r"])


def direct(A, B, C, D, s, i, o):
    """C (s I - A)^-1 B + D for one input/output pair, evaluated without the library."""
    eye = np.eye(A.shape[0])
    return np.array([C[o] @ np.linalg.solve(sk * eye - A, B[:, i]) + D[o, i] for sk in s])


def rel(a, b):
    return float(np.max(np.abs(a - b) / np.abs(b)))


@pytest.mark.parametrize("out", ["r", "a_y"])
def test_control_and_scipy_frequency_responses_equal_the_plants(plant, out):
    h = plant.frequency_response(F, "steer", out)
    o, i = plant.output_index(out), plant.input_index("steer")
    assert rel(h, direct(plant.A, plant.B, plant.C, plant.D, 2j * np.pi * F, i, o)) < 1e-12
    hc = plant.to_control()(2j * np.pi * F)[o, i]
    assert rel(hc, h) < 1e-10
    # scipy evaluates via a transfer function: SISO only, and it warns about the badly
    # conditioned polynomial of 20 states (measured error still ~2e-11)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", signal.BadCoefficients)
        _, hs = signal.freqresp(plant.sub(["steer"], [out]).to_scipy(), 2 * np.pi * F)
    assert rel(hs, h) < 1e-10
    # 'steer' is a rate command (theta_sw' = u): the response is the steering-wheel-angle
    # response over j omega
    ang = plant.sub(["steer"], [out]).state_as_input("theta_sw", drop=("omega_sw", "y", "psi"))
    h_ang = ang.frequency_response(F, "theta_sw", out)
    assert rel(h * 2j * np.pi * F, h_ang) < 1e-10


@pytest.mark.parametrize("out", ["r", "a_y"])
def test_discrete_versions_are_the_plants_zoh(plant, out):
    o, i = plant.output_index(out), plant.input_index("steer")
    hd = plant.frequency_response(F, "steer", out, dt=DT)
    Ad, Bd = plant.discretize(DT)
    z = np.exp(2j * np.pi * F * DT)
    assert rel(hd, direct(Ad, Bd, plant.C, plant.D, z, i, o)) < 1e-12
    cd = plant.to_control(DT)
    assert cd.dt == DT and cd.isdtime(strict=True)
    assert rel(cd(z)[o, i], hd) < 1e-10
    sd = plant.to_scipy(DT)
    assert sd.dt == DT
    np.testing.assert_array_equal(sd.A, Ad)
    np.testing.assert_array_equal(sd.B, Bd)
    # scipy's own ZOH of the continuous object agrees with the plant's discretiser
    ref = plant.to_scipy().to_discrete(DT, method="zoh")
    np.testing.assert_allclose(sd.A, ref.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sd.B, ref.B, rtol=0, atol=1e-12 * np.abs(ref.B).max())
    # far below Nyquist the sampled response approaches the continuous one (ZOH delay dt/2)
    h = plant.frequency_response(F[:5], "steer", out)
    assert rel(hd[:5] * np.exp(1j * np.pi * F[:5] * DT), h) < 1e-3


def test_names_carried_to_control(plant):
    c = plant.to_control(name="plant_120")
    assert c.name == "plant_120"
    assert tuple(c.state_labels) == plant.states
    assert tuple(c.input_labels) == plant.inputs
    assert tuple(c.output_labels) == plant.outputs
    assert c.output_labels[-1] == "r" and c.input_labels[0] == "steer"
    sub = c[["a_y", "r"], ["steer"]]  # python-control indexes by the carried names
    np.testing.assert_allclose(sub(2j * np.pi * 1.0)[1, 0], plant.frequency_response(1.0, 0, "r"))


def test_dc_gain_equals_closed_form_yaw_rate_gain(vehicle, plant):
    """From the steering-wheel angle (theta_sw held as an input), r / delta in steady state is
    the closed-form single-track gain U / (L + K U^2) that the physics tests use."""
    ang = plant.sub(["steer"], ["a_y", "delta", "r"]).state_as_input(
        "theta_sw", drop=("omega_sw", "y", "psi")
    )
    assert ang.inputs == ("steer", "theta_sw")
    dc = control.dcgain(ang.to_control())
    np.testing.assert_allclose(dc, ang.dc_gain(), rtol=1e-12, atol=1e-15)
    j = ang.input_index("theta_sw")
    r_swa = dc[ang.output_index("r"), j]
    delta_swa = dc[ang.output_index("delta"), j]
    cf = closed_form(vehicle, U)
    assert r_swa / delta_swa == pytest.approx(cf.yaw_rate_gain, rel=5e-3)
    sc = steady_cornering(vehicle, 0.02, U)
    assert r_swa == pytest.approx(sc.yaw_rate / 0.02, rel=1e-10)
    ay_swa = dc[ang.output_index("a_y"), j]
    assert ay_swa == pytest.approx(sc.lateral_acceleration / 0.02, rel=1e-10)
    # the same steady state through scipy: the step response settles on the DC gain
    t = np.linspace(0.0, 20.0, 4001)
    _, yr = signal.step(ang.sub(["theta_sw"], ["r"]).to_scipy(), T=t)
    assert yr[-1] == pytest.approx(r_swa, rel=1e-4)


def test_state_as_input_refuses_a_state_something_reads(plant):
    with pytest.raises(ValueError, match=r"output 'y_dot' reads it; select outputs with sub"):
        plant.state_as_input("theta_sw", drop=("omega_sw", "y", "psi"))
    with pytest.raises(ValueError, match=r"cannot drop 'psi': state 'y' depends on it"):
        plant.sub(["steer"], ["a_y"]).state_as_input("theta_sw", drop=("psi",))
    with pytest.raises(KeyError, match=r"unknown state 'theta_sww'"):
        plant.state_as_input("theta_sww")


def test_bad_dt_and_missing_control(plant, monkeypatch):
    for bad in (0.0, -0.01, float("nan")):
        with pytest.raises(ValueError, match=r"dt must be a positive sample time in s"):
            plant.to_scipy(bad)
    monkeypatch.setitem(sys.modules, "control", None)  # as if python-control were absent
    with pytest.raises(ImportError, match=r"pip install 'aerohandling\[control\]'"):
        plant.to_control()
