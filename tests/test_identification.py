"""Identification (aerohandling.identification): statistics, the loop on the shipped example,
the CLI end to end, refusals of malformed bundles, determinism."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from aerohandling.cli import main
from aerohandling.identification import EFFECTS, MODELS, identify
from aerohandling.identification.stats import (
    ccf_test,
    fit_noise,
    holm,
    ljung_box,
    nrmse,
    psd_peaks,
)
from aerohandling.identification.synth import forced_oscillation, write

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "examples" / "ahmed_forced_oscillation.csv.gz"
FORMAT_EFFECTS = (
    "added_mass aero_damping aero_stiffness time_delay first_order_lag sensor_resonance "
    "nonlinear_stiffness offset drift coupling periodic_disturbance coloured_disturbance "
    "tire_relaxation steering_compliance sensor_bias"
).split()


# ----------------------------------------------------------------------------- statistics


def test_holm_matches_definition():
    p = [0.01, 0.04, 0.03, 0.005]
    adj = holm(p)
    # sorted 0.005, 0.01, 0.03, 0.04 -> 4*0.005, 3*0.01, max(2*0.03, .), max(0.04, .)
    assert adj == pytest.approx([0.03, 0.06, 0.06, 0.02])


def test_ljung_box_and_noise_model_on_ar2():
    rng = np.random.default_rng(1)
    segs = [signal.lfilter([1], [1, -0.86, 0.14], rng.standard_normal(3000)) for _ in range(4)]
    assert ljung_box(segs)[1] < 1e-10  # coloured
    nz = fit_noise(segs, 400.0)
    assert nz.order >= 2 and nz.ar[:2] == pytest.approx([0.86, -0.14], abs=0.04)
    white = [nz.whiten(s) for s in segs]
    assert ljung_box(white, dof=nz.order)[1] > 0.001
    assert nz.sigma == pytest.approx(1.0, rel=0.05)


def test_ccf_test_is_calibrated_for_a_sinusoidal_input():
    """Ljung's bound holds for white residuals whatever the input; the chi^2 statistic must
    use the input's correlation (a sine has rank 2), else a sinusoid input rejects far too
    often."""
    rng = np.random.default_rng(2)
    t = np.arange(2000) / 400
    rej = 0
    for _ in range(200):
        u = [np.sin(2 * np.pi * 3 * t + rng.uniform(0, 6))]
        e = [rng.standard_normal(t.size)]
        rej += ccf_test(e, u)[2] < 0.05
    assert rej / 200 < 0.1


def test_psd_peak_found_and_none_in_white_noise():
    rng = np.random.default_rng(3)
    t = np.arange(8000) / 400
    noise = [rng.standard_normal(t.size)]
    assert not [p for p in psd_peaks(noise, 400, 400)[0] if p.ratio > 1.5]
    line = [noise[0] + 0.5 * np.sin(2 * np.pi * 37.0 * t)]
    peaks = psd_peaks(line, 400, 400)[0]
    assert peaks and abs(peaks[0].f_hz - 37.0) <= 1.0


def test_nrmse():
    y = [np.array([0.0, 1.0, 2.0])]
    assert nrmse(y, y) == 0.0
    assert nrmse(y, [np.full(3, 1.0)]) == pytest.approx(1.0)


def test_registry_has_the_format_vocabulary_and_models():
    assert set(FORMAT_EFFECTS) <= set(EFFECTS)
    assert {"qum", "fum", "single_track", "spectral"} <= set(MODELS)


# ----------------------------------------------------------------------------- example


@pytest.fixture(scope="module")
def example_qum():
    if not EXAMPLE.exists():
        pytest.skip("example data missing")
    return identify(EXAMPLE, "qum")


def test_example_qum_finds_added_mass(example_qum):
    rep = example_qum.report
    steps = rep["steps"]
    assert steps[0]["effect"] == "added_mass" and steps[0]["channel"] == "CZ"
    c_m = steps[0]["parameters"]["c_m"]
    assert abs(c_m - 1.787) / 1.787 < 0.05
    lo, hi = steps[0]["ci95"]["c_m"]
    assert lo < c_m < hi and lo > 0
    # CZ error before and after: all dynamic runs and the heave runs alone
    assert steps[0]["nrmse_before"]["CZ"] == pytest.approx(0.64, abs=0.03)
    assert steps[0]["nrmse_after"]["CZ"] == pytest.approx(0.20, abs=0.03)
    assert rep["baseline"]["nrmse_groups"]["CZ/heave"] == pytest.approx(0.78, abs=0.03)
    assert rep["final"]["nrmse_groups"]["CZ/heave"] == pytest.approx(0.18, abs=0.02)
    assert steps[0]["delta_bic"] < -1000
    # the free-fit reference: ~0.65 only by a stiffness far from the static one
    ff = rep["baseline"]["free_fit_reference"]["CZ/heave"]
    assert ff["nrmse"] == pytest.approx(0.65, abs=0.03) and ff["dC_dzL"] > 2 * ff["static_dC_dzL"]


def test_example_qum_added_inertia_within_its_interval(example_qum):
    steps = {(s["effect"], s["channel"]): s for s in example_qum.report["steps"]}
    s = steps[("added_mass", "CMY")]
    c_j = s["parameters"]["c_j"]
    lo, hi = s["ci95"]["c_j"]
    assert lo < 0.608 < hi  # the data resolve c_j to about +-10 % (static stiffness error)
    assert 0.5 < c_j < 0.75
    fin = example_qum.report["final"]
    assert fin["residual_white"] and fin["unexplained"] == []
    assert len(example_qum.report["steps"]) == 2


def test_example_fum_nothing_missing():
    if not EXAMPLE.exists():
        pytest.skip("example data missing")
    rep = identify(EXAMPLE, "fum").report
    assert rep["steps"] == []
    assert rep["final"]["residual_white"]
    assert rep["baseline"]["nrmse"]["CZ"] == pytest.approx(rep["final"]["nrmse"]["CZ"])
    assert rep["final"]["parameters"]["CZ.added_mass/z.c_m"] == pytest.approx(1.787, rel=0.05)


# ----------------------------------------------------------------------------- CLI


def _fig_count(html: str) -> int:
    imgs = re.findall(r"src=[\"']data:image/png;base64,([A-Za-z0-9+/=]+)[\"']", html)
    for b in imgs:
        assert base64.b64decode(b)[:8] == b"\x89PNG\r\n\x1a\n"
    return len(imgs)


@pytest.mark.slow  # reduced variant: test_cli_qum_steps_in_json
def test_cli_end_to_end_and_deterministic(tmp_path, capsys):
    if not EXAMPLE.exists():
        pytest.skip("example data missing")
    out1, out2 = tmp_path / "a", tmp_path / "b"
    assert main(["identify", str(EXAMPLE), "--model", "fum", "--out", str(out1)]) == 0
    text = capsys.readouterr().out
    assert "base model 'fum'" in text and "no missing effect" in text
    assert main(["identify", str(EXAMPLE), "--model", "fum", "--out", str(out2)]) == 0
    j1 = (out1 / "identification.json").read_bytes()
    assert j1 == (out2 / "identification.json").read_bytes()
    doc = json.loads(j1)
    assert doc["format"] == "aerohandling-identification/1"
    assert doc["data"] == EXAMPLE.name and doc["base_model"] == "fum"
    for key in ("nrmse", "bic", "tests"):
        assert key in doc["baseline"]
    assert {"ljung_box_p", "harmonic_p"} <= set(doc["baseline"]["tests"])
    assert set(doc["final"]) >= {"model", "nrmse", "residual_white", "unexplained"}
    assert isinstance(doc["steps"], list)
    html = (out1 / "report.html").read_text()
    assert html.lower().startswith("<!doctype html>") and _fig_count(html) >= 5
    for title in ("Fits", "Residual PSD", "Lissajous", "gain and phase", "cross-correlation"):
        assert title in html
    assert not [p for p in out1.iterdir() if p.name.startswith(".")]  # no temp files left


def test_cli_qum_steps_in_json(tmp_path, example_qum):
    """The JSON of a run with steps carries FORMAT.md §2's step fields."""
    from aerohandling.identification import write_outputs

    pj, ph = write_outputs(example_qum, tmp_path / "q")
    doc = json.loads(pj.read_text())
    s = doc["steps"][0]
    for key in (
        "effect",
        "channel",
        "parameters",
        "ci95",
        "delta_bic",
        "nrmse_before",
        "nrmse_after",
        "evidence",
    ):
        assert key in s
    assert s["evidence"]
    assert doc["final"]["model"] == "qum+added_mass[CZ/z]+added_mass[CMY/theta]"
    assert _fig_count(ph.read_text()) >= 5


# ----------------------------------------------------------------------------- refusals


@pytest.fixture(scope="module")
def good_bundle(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    syn = forced_oscillation(None, "large", "white", 1.0, (40.0,), seed=0, freqs=(2, 4, 8))
    return write(syn, d / "fo.csv")


def _copy(src: Path, dst_dir: Path, name: str = "fo") -> tuple[Path, Path]:
    csv = dst_dir / f"{name}.csv"
    side = dst_dir / f"{name}.json"
    csv.write_text(src.read_text())
    side.write_text(src.with_suffix(".json").read_text())
    return csv, side


def _edit_csv(csv: Path, fn) -> None:
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(fn(lines)) + "\n")


def _edit_json(side: Path, fn) -> None:
    meta = json.loads(side.read_text())
    fn(meta)
    side.write_text(json.dumps(meta))


def _set_cell(col: str, row: int, value: str):
    def fn(lines):
        head = lines[0].split(",")
        cells = lines[row].split(",")
        cells[head.index(col)] = value
        lines[row] = ",".join(cells)
        return lines

    return fn


def _drop_col(col: str):
    def fn(lines):
        i = lines[0].split(",").index(col)
        return [",".join(c for k, c in enumerate(ln.split(",")) if k != i) for ln in lines]

    return fn


def _truncate_run(rid: str, keep: int):
    def fn(lines):
        out, cnt = [lines[0]], 0
        for ln in lines[1:]:
            if ln.startswith(rid + ","):
                cnt += 1
                if cnt > keep:
                    continue
            out.append(ln)
        return out

    return fn


CASES = {
    "missing sidecar": (lambda c, s: s.unlink(), ["fo.csv", "sidecar"]),
    "unknown kind": (lambda c, s: _edit_json(s, lambda m: m.update(kind="wind")), ["kind"]),
    "missing column": (lambda c, s: _edit_csv(c, _drop_col("CMY")), ["CMY"]),
    "non-numeric": (lambda c, s: _edit_csv(c, _set_cell("CZ", 5, "abc")), ["CZ", "not numeric"]),
    "NaN": (lambda c, s: _edit_csv(c, _set_cell("z", 7, "nan")), ["'z'", "NaN"]),
    "t not increasing": (
        lambda c, s: _edit_csv(c, _set_cell("t", 4, "0.0")),
        ["'t'", "increasing"],
    ),
    "too few samples": (lambda c, s: _edit_csv(c, _truncate_run("h00", 5)), ["h00", "samples"]),
    "run without metadata": (
        lambda c, s: _edit_json(s, lambda m: m["runs"].pop("h00")),
        ["h00", "runs"],
    ),
    "no static run": (
        lambda c, s: _edit_json(
            s, lambda m: [r.update(f_hz=5.0) for r in m["runs"].values() if r["f_hz"] == 0]
        ),
        ["static"],
    ),
    "body length missing": (
        lambda c, s: _edit_json(s, lambda m: m["body"].pop("L_m")),
        ["body.L_m"],
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_bundle_refused_nothing_written(case, good_bundle, tmp_path, capsys):
    csv, side = _copy(good_bundle, tmp_path)
    edit, words = CASES[case]
    edit(csv, side)
    out = tmp_path / "out"
    rc = main(["identify", str(csv), "--model", "qum", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert not out.exists()
    for w in words:
        assert w in err, (case, err)


def test_wrong_model_for_kind_refused(tmp_path, capsys):
    real = ROOT / "data" / "real" / "comma2k19_rav4_segment.csv"
    if not real.exists():
        pytest.skip("real data missing")
    out = tmp_path / "o"
    assert main(["identify", str(real), "--model", "qum", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "single_track" in err and real.name in err and not out.exists()


def test_unknown_model_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit):
        main(["identify", "x.csv", "--model", "nope", "--out", "o"])


# ----------------------------------------------------------------------------- behaviour


def test_single_frequency_added_mass_not_identifiable():
    """An s^2 term cannot be told from a stiffness change with one dynamic frequency."""
    syn = forced_oscillation(
        "added_mass", "large", "white", 1.0, (40.0,), seed=3, freqs=(10,), cycles=40
    )
    rep = identify(syn.bundle, "qum").report
    ni = [u for u in rep["final"]["not_identifiable"] if u["effect"] == "added_mass"]
    assert ni and "not identifiable" in ni[0]["reason"]
    assert not any(s["effect"] == "added_mass" for s in rep["steps"])


def test_unexplained_structure_reported_with_frequency():
    """A line the candidates cannot take (its frequency forced outside the periodic search by
    a second, unrelated line) ends under 'unexplained' with a frequency, or is explained;
    never silently dropped."""
    syn = forced_oscillation("periodic_disturbance", "large", "coloured", 1.0, (40.0,), seed=5)
    rep = identify(syn.bundle, "fum").report
    found = [s for s in rep["steps"] if s["effect"] == "periodic_disturbance"]
    if found:
        assert abs(found[0]["parameters"]["f_hz"] - 17.3) < 0.1
    else:
        assert any(u["frequency_hz"] for u in rep["final"]["unexplained"])


def test_near_tie_is_decided_by_the_held_out_error():
    """Within the near-tie margin the candidate with the lower held-out free-run NRMSE is
    applied; outside it, or where a tied candidate has no held-out error, the lowest dBIC."""
    from aerohandling.identification.core import AMBIGUOUS, _choose

    a = ("a", -100.0, 1, {}, {}, 0.50, 0.40)  # best dBIC, worse on held-out data
    b = ("b", -100.0 + AMBIGUOUS / 2, 1, {}, {}, 0.50, 0.35)
    c = ("c", -100.0 + 2 * AMBIGUOUS, 1, {}, {}, 0.50, 0.10)  # not a tie
    assert _choose([a, b, c])[0] == "b"
    assert _choose([a, c])[0] == "a"
    assert _choose([a, ("b", b[1], 1, {}, {}, None, None)])[0] == "a"
    assert _choose([]) is None
