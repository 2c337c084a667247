"""Wake fluctuation model: spectra, seed evidence per configuration, generators, calibration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from aerohandling.aero_models import fluctuation as fl
from aerohandling.core.config import ConfigError
from aerohandling.identification.wake_spectra import calibrate
from aerohandling.measurements.bundle import write_bundle

FS = 100.0  # full-scale generator rate, Hz


def band_power_st(cfg, ch, lo, hi, n=400):
    st = np.linspace(lo, hi, n)
    return np.trapezoid(fl.psd_st(cfg, st)[ch], st)


def ratio(cfg, ch, lo, hi, ref="baseline"):
    return band_power_st(cfg, ch, lo, hi) / band_power_st(ref, ch, lo, hi)


@pytest.fixture(scope="module")
def cfgs():
    return {n: fl.load_fluctuation_config(n) for n in fl.CONFIG_NAMES}


# ---------------------------------------------------------------------------------- configs


def test_configs_load_and_round_trip(cfgs, tmp_path):
    for name, cfg in cfgs.items():
        assert cfg.name == name
        p = cfg.to_yaml(tmp_path / f"{name}.yaml")
        assert fl.load_fluctuation_config(p) == cfg


def test_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="unknown configuration 'no_such_configuration'.*allowed"):
        fl.load_fluctuation_config("no_such_configuration")
    with pytest.raises(ConfigError, match="'nowhere/my_vg.yaml' not found"):
        fl.load_fluctuation_config("nowhere/my_vg.yaml")
    d = fl.load_fluctuation_config("baseline").model_dump(mode="json")
    del d["antisymmetric"]["components"][1]["zeta"]
    import yaml

    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError, match="needs 'zeta'"):
        fl.load_fluctuation_config(p)
    d = fl.load_fluctuation_config("baseline").model_dump(mode="json")
    d["gains"]["CY"] = {"value": -0.38}
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError, match="gains.CY"):
        fl.load_fluctuation_config(p)
    with pytest.raises(ValueError, match="no balance"):
        fl.build_blocks("baseline", scale="full", balance=True)


def test_baseline_levels_within_domain_ranges():
    # domain.md §2 working ranges
    assert 0.005 <= fl.rms("baseline", "CY") <= 0.02
    assert 0.002 <= fl.rms("baseline", "CMZ") <= 0.008
    assert 0.002 <= fl.rms("baseline", "CMX") <= 0.006


def test_vg_keeps_the_mean_coefficients(cfgs):
    assert cfgs["combi_lamp_vg"].mean.values() == cfgs["baseline"].mean.values()
    for cfg in cfgs.values():
        assert [cfg.mean.CY.value, cfg.mean.CMZ.value, cfg.mean.CMX.value] == [0.0, 0.0, 0.0]


# ------------------------------------------------------------------------- seed evidence


def test_l1_r1_correlation_signs(cfgs):
    rho = {n: fl.correlation_coefficient(c) for n, c in cfgs.items()}
    assert rho["baseline"] < -0.4  # Fig. 10: negative
    assert rho["combi_lamp_spoiler"] >= 0.0  # Fig. 10: not negative
    assert rho["combi_lamp_vg"] < -0.3  # Fig. 13: antisymmetry stays with the VG...
    assert abs(rho["combi_lamp_vg"]) < abs(rho["baseline"])  # ...slightly lowered
    lags = np.linspace(-2, 2, 9)
    cc = fl.cross_correlation("baseline", lags)
    assert cc[4] == pytest.approx(rho["baseline"], abs=1e-12)
    assert np.all(cc < 0) and np.all(np.abs(cc) <= np.abs(cc[4]) + 1e-12)


def test_vg_lowers_the_fluctuation_level_itself(cfgs):
    for ch in ("Cp_L1", "CMZ", "CMX", "CY"):
        assert fl.rms(cfgs["combi_lamp_vg"], ch) < 0.75 * fl.rms(cfgs["baseline"], ch)


@pytest.mark.parametrize("ch", ["CMZ", "CMX"])
def test_reductions_in_the_seed_bands(ch):
    # full-scale LES, Fig. 8
    assert ratio("roof_side_spoiler", ch, 0.05, 0.1) < 0.6
    assert ratio("combi_lamp_spoiler", ch, 0.002, 0.1) < 0.5
    # 28 % model, Fig. 11: spoilers reduce at St < 0.02-0.03, VG further, ~ combined level
    for dev in ("roof_side_spoiler", "combi_lamp_spoiler"):
        assert ratio(dev, ch, 0.002, 0.025) < 0.6
    vg = ratio("combi_lamp_vg", ch, 0.002, 0.03)
    comb = ratio("combined_spoiler", ch, 0.002, 0.03)
    assert vg < ratio("roof_side_spoiler", ch, 0.002, 0.03)
    assert vg < ratio("combi_lamp_spoiler", ch, 0.002, 0.03)
    assert comb < min(
        ratio(d, ch, 0.002, 0.03) for d in ("roof_side_spoiler", "combi_lamp_spoiler")
    )
    assert 0.8 < vg / comb < 1.25
    # the devices act on the rear wake: spectra converge where body noise dominates
    for dev in fl.CONFIG_NAMES:
        assert ratio(dev, ch, 0.5, 1.5) > 0.75


def test_seed_band_rms_of_rear_pressures(cfgs):
    assert fl.SEED_BANDS_ST[0][1] == pytest.approx(fl.SEED_BANDS_HZ[0][1] * 1.458 / 33.3, abs=1e-3)
    base = [fl.rms("baseline", "Cp_L1", band=b) for b in fl.SEED_BANDS_HZ]
    roof = [fl.rms("roof_side_spoiler", "Cp_L1", band=b) for b in fl.SEED_BANDS_HZ]
    combi = [fl.rms("combi_lamp_spoiler", "Cp_L1", band=b) for b in fl.SEED_BANDS_HZ]
    for b, r, c in zip(base, roof, combi, strict=True):
        assert r < 0.85 * b  # Fig. 9: roof-side spoiler lowers (Cp)rms at the pillars
        assert abs(c / b - 1) < 0.15  # "almost unchanged" for the combi-lamp spoiler
    # yaw moment band rms drops with every device in both seed bands
    for dev in fl.CONFIG_NAMES[1:]:
        for b in fl.SEED_BANDS_HZ:
            assert fl.rms(dev, "CMZ", band=b) < 0.85 * fl.rms("baseline", "CMZ", band=b)


def test_antisymmetric_mode_signs():
    # a > 0: L1 up, R1 down -> pushed right (CY < 0), nose left (CMZ > 0), right side down
    blocks = fl.build_blocks("baseline")
    r0 = fl.covariance_function(blocks, [0.0])[0]
    i = {c: k for k, c in enumerate(fl.CHANNELS)}
    d = r0[:, i["Cp_L1"]] - r0[:, i["Cp_R1"]]  # cov(channel, L1 - R1)
    assert d[i["CY"]] < 0 and d[i["CMZ"]] > 0 and d[i["CMX"]] > 0


# ---------------------------------------------------------------------- analytic spectra


def test_sampled_psd_is_the_aliased_continuous_psd():
    blocks = fl.build_blocks("baseline")
    f = np.array([0.1, 1.0, 5.0, 20.0, 45.0])
    sampled = fl.spectral_matrix(blocks, f, 1 / FS)[:, 1, 1].real
    k = np.arange(-3000, 3001)
    fa = np.abs(f[:, None] + k[None, :] * FS).ravel()
    cont = fl.spectral_matrix(blocks, fa)[:, 1, 1].real.reshape(f.size, k.size)
    assert np.allclose(sampled, cont.sum(axis=1), rtol=1e-4, atol=0)


def test_variance_equals_psd_integral_and_st_similarity():
    v = fl.rms("baseline", "CMZ") ** 2
    assert fl.rms("baseline", "CMZ", band=(0.0, 1e4)) ** 2 == pytest.approx(v, rel=1e-3)
    st = np.geomspace(1e-3, 1.0, 50)
    full, model = fl.psd_st("baseline", st, "full"), fl.psd_st("baseline", st, "model")
    for ch in fl.CHANNELS:
        assert np.allclose(full[ch], model[ch], rtol=1e-9)
    sc = fl.load_scale("model")
    assert sc.frequency(0.1) == pytest.approx(0.1 * 40.0 / np.sqrt(2.126 * 0.28**2), rel=1e-4)


def test_balance_resonance_peak_at_11p7_hz_for_the_scale_model():
    f = np.linspace(2, 40, 3801)
    with_b = fl.psd("baseline", f, scale="model", balance=True)["CMZ"]
    without = fl.psd("baseline", f, scale="model")["CMZ"]
    assert f[np.argmax(with_b)] == pytest.approx(11.7, abs=0.1)
    k = np.searchsorted(f, 11.7)
    assert with_b[k] > 30 * without[k]
    # Fig. 11: "otherwise, no distinct peak": any local rise of the model spectrum is < 15 %
    assert np.max(without / np.minimum.accumulate(without)) < 1.15
    assert fl.load_scale("model").strouhal(11.7) == pytest.approx(0.119, abs=1e-3)
    # pressures are not measured through the balance
    p_b = fl.psd("baseline", f, scale="model", balance=True)["Cp_L1"]
    assert np.allclose(p_b, fl.psd("baseline", f, scale="model")["Cp_L1"])


# ---------------------------------------------------------------------------- generators


def welch(x, fs, nperseg):
    f, p = signal.welch(x, fs=fs, nperseg=nperseg, axis=-1)
    return f, p.reshape(-1, f.size).mean(axis=0)


BANDS_HZ = [(0.05, 0.3), (0.3, 1.0), (1.0, 2.15), (2.15, 6.0), (6.0, 40.0)]


def assert_bands(f, est, target, tol):
    for lo, hi in BANDS_HZ:
        sel = (f >= lo) & (f < hi)
        r = est[sel].mean() / target[sel].mean()
        assert abs(r - 1) < tol, f"band {lo}-{hi} Hz: estimate/target = {r:.3f}"


@pytest.fixture(scope="module")
def stream_record():
    g = fl.WakeFluctuationGenerator("baseline", dt=1 / FS, seeds=range(24))
    return g, g.advance(30000)


def test_streaming_psd_matches_target(stream_record):
    g, rec = stream_record
    for ch in ("CY", "CMZ", "CMX", "Cp_L1"):
        f, p = welch(rec.channel(ch), FS, 2048)
        assert_bands(f, p, g.psd(f)[ch], tol=0.08)
    x = rec.channel("CMZ")
    assert x.var() == pytest.approx(fl.rms("baseline", "CMZ") ** 2, rel=0.06)


def test_streaming_correlation_and_band_rms(stream_record):
    g, rec = stream_record
    l1, r1 = rec.channel("Cp_L1"), rec.channel("Cp_R1")
    rho = np.mean([np.corrcoef(a, b)[0, 1] for a, b in zip(l1, r1, strict=True)])
    assert rho == pytest.approx(fl.correlation_coefficient("baseline"), abs=0.04)
    assert np.mean(l1) == pytest.approx(-0.25, abs=0.005)
    for band in fl.SEED_BANDS_HZ:
        est = np.sqrt(np.mean(fl.band_rms(rec.channel("CMZ"), FS, band) ** 2))
        assert est == pytest.approx(fl.rms("baseline", "CMZ", band=band), rel=0.08)


def test_block_method_psd_and_csd_match_target():
    g = fl.WakeFluctuationGenerator("combi_lamp_spoiler", dt=1 / FS, seeds=[5, 6, 7])
    rec = g.generate(duration=3000.0)
    for ch in ("CMZ", "CMX", "Cp_R1"):
        f, p = welch(rec.channel(ch), FS, 2048)
        assert_bands(f, p, g.psd(f)[ch], tol=0.08)
    # L1/R1 cross-spectrum (real, positive at low St for this configuration)
    f, c = signal.csd(rec.channel("Cp_L1"), rec.channel("Cp_R1"), fs=FS, nperseg=2048, axis=-1)
    c = c.mean(axis=0).real
    target = fl.csd("combi_lamp_spoiler", f, "Cp_L1", "Cp_R1", fs=FS).real
    sel = (f > 0.05) & (f < 1.0)
    assert np.sum(c[sel]) == pytest.approx(np.sum(target[sel]), rel=0.15)
    rho = np.mean(
        [np.corrcoef(a, b)[0, 1] for a, b in zip(*rec.Cp.transpose(2, 0, 1), strict=True)]
    )
    assert rho > 0.0


def test_block_equals_streaming_and_step_equals_advance():
    g = fl.WakeFluctuationGenerator("combi_lamp_vg", dt=0.01, seeds=[3, 4])
    blk = g.generate(n_steps=3000)
    st = g.advance(3000)
    assert np.allclose(blk.C, st.C, rtol=0, atol=1e-13)
    assert np.allclose(blk.Cp, st.Cp, rtol=0, atol=1e-13)
    g.reset()
    steps = [g.step() for _ in range(300)]
    assert np.array_equal(np.stack([s.C for s in steps], axis=1), st.C[:, :300])
    assert np.array_equal(np.stack([s.Cp for s in steps], axis=1), st.Cp[:, :300])


def test_batched_equals_single_bitwise():
    seeds = list(range(100, 1124))
    big = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=seeds).advance(40)
    for i in (0, 1, 511, 1022, 1023):
        one = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[seeds[i]]).advance(40)
        assert np.array_equal(big.C[i], one.C[0]) and np.array_equal(big.Cp[i], one.Cp[0])
    # block size of the noise draws has no effect
    a = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=seeds[:3], block_steps=5)
    assert np.array_equal(a.advance(40).C, big.C[:3])


def test_determinism_and_per_car_reset():
    a = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[1, 2, 3])
    b = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[1, 2, 3])
    ra, rb = a.advance(500), b.advance(500)
    assert np.array_equal(ra.C, rb.C)
    assert not np.allclose(ra.C[0], ra.C[1])
    a.reset()
    assert np.array_equal(a.advance(500).C, ra.C)
    a.advance(17)
    a.reset(seeds=[42], cars=[2])
    after = a.advance(100)
    one = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[42]).advance(100)
    assert np.array_equal(after.C[2], one.C[0])
    a.reset(seeds=[7, 8, 9])
    assert np.array_equal(
        a.advance(10).C[1],
        fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=8).advance(10).C[0],
    )


def test_loads_only_generator_has_the_same_load_spectra():
    g = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=range(8), pressures=False)
    s = g.step()
    assert s.Cp is None and s.C.shape == (8, 3)
    f = np.array([0.2, 1.0, 3.0])
    full = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[0]).psd(f)
    assert np.allclose(g.psd(f)["CMZ"], full["CMZ"])


def test_scale_model_record_shows_the_balance_peak():
    fs = 500.0
    g = fl.WakeFluctuationGenerator(
        "baseline", dt=1 / fs, seeds=[1, 2], scale="model", balance=True
    )
    rec = g.generate(duration=200.0)
    f, p = welch(rec.channel("CMZ"), fs, 2048)
    sel = (f > 3) & (f < 60)
    assert f[sel][np.argmax(p[sel])] == pytest.approx(11.7, abs=0.5)
    target = g.psd(f)["CMZ"]
    for lo, hi in [(0.7, 3.0), (3.0, 10.0), (10.0, 14.0), (14.0, 60.0)]:
        sel = (f >= lo) & (f < hi)
        assert p[sel].mean() / target[sel].mean() == pytest.approx(1.0, abs=0.1)


# --------------------------------------------------------------------------- calibration


def _truth():
    d = fl.load_fluctuation_config("baseline").model_dump(mode="python")
    a = d["antisymmetric"]["components"]
    a[0]["rms"]["value"] *= 1.5
    a[0]["st"]["value"] *= 1.8
    a[1]["st"]["value"], a[1]["zeta"]["value"] = 0.05, 0.35
    d["local"]["CMZ"]["components"][0]["rms"]["value"] *= 0.6
    d["gains"]["CMX"]["value"] = 0.12
    d["symmetric"]["components"][0]["rms"]["value"] *= 1.6
    d["name"] = "truth"
    return fl.FluctuationConfig.model_validate(d)


CAL_BANDS_ST = [
    (0.003, 0.01),
    (0.01, 0.02),
    (0.02, 0.044),
    (0.044, 0.094),
    (0.094, 0.2),
    (0.2, 0.4),
]


@pytest.mark.slow  # reduced variant: test_calibration_of_a_scale_model_record_with_balance
@pytest.mark.parametrize("pressures", [False, True])
def test_calibration_reproduces_the_measured_psd(tmp_path, pressures):
    truth = _truth()
    sc = fl.load_scale("full")
    rec = fl.WakeFluctuationGenerator(truth, dt=1 / FS, seeds=[11, 12, 13]).generate(duration=600.0)
    runs = {}
    for i in range(3):
        sig = {"CY": rec.C[i, :, 0], "CMZ": rec.C[i, :, 1], "CMX": rec.C[i, :, 2]}
        if pressures:
            sig |= {"p_L1": rec.Cp[i, :, 0], "p_R1": rec.Cp[i, :, 1]}
        runs[f"r{i}"] = sig
    body = {"L_m": sc.length.value, "A_m2": sc.area.value, "U_mps": sc.speed.value}
    path = write_bundle(tmp_path / "loads.csv.gz", "load_time_series", FS, runs, body=body)
    fit = calibrate(path, "baseline", name="fitted")
    assert fit.name == "fitted"
    assert "loads.csv.gz" in fit.antisymmetric.components[0].rms.source
    channels = fl.CHANNELS if pressures else fl.LOAD_CHANNELS
    for ch in channels:
        for lo, hi in CAL_BANDS_ST:
            r = band_power_st(fit, ch, lo, hi, 100) / band_power_st(truth, ch, lo, hi, 100)
            assert abs(r - 1) < 0.15, f"{ch} St {lo}-{hi}: fitted/true band power {r:.3f}"
    if pressures:
        assert fl.correlation_coefficient(fit) == pytest.approx(
            fl.correlation_coefficient(truth), abs=0.05
        )
    # the fitted generator reproduces the measured Welch PSD; its YAML reads back
    back = fl.load_fluctuation_config(fit.to_yaml(tmp_path / "fitted.yaml"))
    assert back == fit
    syn = fl.WakeFluctuationGenerator(back, dt=1 / FS, seeds=[1, 2, 3]).generate(duration=600.0)
    for ch in ("CMZ", "CMX"):
        f, p_meas = welch(rec.channel(ch), FS, 2048)
        _, p_syn = welch(syn.channel(ch), FS, 2048)
        for lo, hi in BANDS_HZ[:4]:
            sel = (f >= lo) & (f < hi)
            assert p_syn[sel].mean() / p_meas[sel].mean() == pytest.approx(1.0, abs=0.2)


def test_calibration_of_a_scale_model_record_with_balance(tmp_path):
    truth = _truth()
    fs = 500.0
    sc = fl.load_scale("model")
    g = fl.WakeFluctuationGenerator(truth, dt=1 / fs, seeds=[1, 2], scale="model", balance=True)
    rec = g.generate(duration=150.0)
    runs = {f"r{i}": {c: rec.C[i, :, k] for k, c in enumerate(fl.LOAD_CHANNELS)} for i in range(2)}
    body = {"L_m": sc.length.value, "A_m2": sc.area.value, "U_mps": 40.0}
    path = write_bundle(tmp_path / "wt.csv", "load_time_series", fs, runs, body=body)
    fit = calibrate(path, "baseline", scale="model", balance=True)
    for lo, hi in CAL_BANDS_ST[1:]:
        r = band_power_st(fit, "CMZ", lo, hi, 100) / band_power_st(truth, "CMZ", lo, hi, 100)
        assert abs(r - 1) < 0.2, f"St {lo}-{hi}: {r:.3f}"


def test_calibrate_refuses_other_kinds(tmp_path):
    from aerohandling.measurements.bundle import BundleError

    path = write_bundle(
        tmp_path / "veh.csv",
        "vehicle_test",
        100.0,
        {k: np.zeros(100) for k in ("delta_sw", "v", "r", "ay")},
    )
    with pytest.raises(BundleError, match="load_time_series"):
        calibrate(path)


def test_pickle_round_trip_continues_the_stream():
    import pickle

    g = fl.WakeFluctuationGenerator("baseline", dt=0.01, seeds=[1, 2])
    g.advance(33)
    h = pickle.loads(pickle.dumps(g))
    a, b = g.advance(50), h.advance(50)
    assert np.array_equal(a.C, b.C) and np.array_equal(a.Cp, b.Cp)
    assert a.t[0] == pytest.approx(0.33)


@pytest.mark.slow
@pytest.mark.parametrize("name", fl.CONFIG_NAMES)
def test_long_records_match_every_configuration_tightly(name):
    g = fl.WakeFluctuationGenerator(name, dt=1 / FS, seeds=range(4))
    rec = g.generate(duration=7200.0)
    f = None
    for ch in ("CMZ", "CMX", "Cp_L1"):
        f, p = welch(rec.channel(ch), FS, 4096)
        assert_bands(f, p, g.psd(f)[ch], tol=0.05)
    rho = np.mean(
        [np.corrcoef(a, b)[0, 1] for a, b in zip(*rec.Cp.transpose(2, 0, 1), strict=True)]
    )
    assert rho == pytest.approx(fl.correlation_coefficient(name), abs=0.02)
