"""The effect parts shared by the model families (aerohandling.identification.effects)."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.identification.core import Finding, Param
from aerohandling.identification.effects import (
    band_term,
    line_search,
    narrow_line,
    noise_factors,
    periodic_column,
    periodic_term,
    resonance_term,
)


def test_line_search_finds_the_line_between_bins():
    rng = np.random.default_rng(4)
    segs = []
    for k in range(3):
        t = np.arange(2000) / 400.0
        segs.append((t, np.sin(2 * np.pi * 17.3 * t + k) + 0.3 * rng.standard_normal(t.size)))
    assert line_search(segs, 17.0, 1.0) == pytest.approx(17.3, abs=0.02)


def test_narrow_line_skips_bands():
    band = Finding("spectral", "CZ", "", 1e-6, 25.0, None, (("width_hz", 6.0), ("df", 1.0)))
    line = Finding("spectral", "CZ", "", 1e-6, 17.0, None, (("width_hz", 1.0), ("df", 0.5)))
    assert narrow_line([band]) is None
    assert narrow_line([band, line]) == (17.0, 0.5)


def test_periodic_term_columns_belong_to_their_run():
    term = periodic_term("CZ", 10.0, 2, noise=False)
    assert [p.name for p in term.params] == ["a_0", "a_1", "b_0", "b_1"]
    assert term.target == "10.00Hz" and term.get("extra_k") == 1
    t = np.arange(8) / 80.0
    assert np.allclose(periodic_column(t, term, "a_1", 1), np.cos(2 * np.pi * 10 * t))
    assert np.allclose(periodic_column(t, term, "b_0", 0), np.sin(2 * np.pi * 10 * t))
    assert not periodic_column(t, term, "a_1", 0).any()


def test_noise_factors_of_resonance_and_band():
    res = resonance_term("CZ", (80.0,), (20.0, 180.0), (0.005, 0.7), (0.03,))
    band = band_term("CY", Param("st", 0.2, 0.01, 1.0, False, (0.2,)), (0.1,))
    nl = {(0, "fn_hz"): 80.0, (0, "zeta"): 0.04, (1, "st"): 0.2, (1, "zeta"): 0.1}
    nl[(1, "ratio")] = 20.0  # zero damping capped below 1
    assert noise_factors([res, band], nl, band_centre="st") == [
        ("resonance", 80.0, 0.04, 0.0),
        ("band", 0.2, 0.1, 0.999),
    ]


def test_damping_at_its_lower_bound_is_flagged():
    from types import SimpleNamespace

    from aerohandling.identification.effects import damping_at_lower_bound, resonance_term

    t = resonance_term("CZ", (50.0,), (10.0, 100.0), (0.005, 0.7), (0.03,))

    def fit(zeta):
        return SimpleNamespace(terms=(t,), term_values=lambda ti: {"fn_hz": 50.0, "zeta": zeta})

    assert damping_at_lower_bound(fit(0.005), 0)
    assert damping_at_lower_bound(fit(0.0054), 0)
    assert not damping_at_lower_bound(fit(0.04), 0)


def _line_step(rep):
    return next((s for s in rep["steps"] if s["effect"] == "periodic_disturbance"), None)


def test_load_line_frequency_interval_covers_after_refinement():
    """The reviewer's case (load series seed 0, truth 7.1157 Hz): the grid-searched,
    unwhitened frequency 7.0985 Hz with [7.0885, 7.1085] missed it; refined on the whitened
    criterion the interval covers (10 seeds: 4/8 -> 8/8 covered, 2 without a line step)."""
    from aerohandling.identification.api import identify
    from aerohandling.identification.independent import case

    c = case("load_time_series", "periodic_disturbance", 0)
    s = _line_step(identify(c.bundle, c.model).report)
    lo, hi = s["ci95"]["f_hz"]
    assert lo <= c.truth["f_hz"] <= hi
    assert lo < s["parameters"]["f_hz"] < hi and hi - lo < 0.03
    assert s["parameters"]["f_hz"] != s["parameters"]["f_hz_searched"]


def test_hum_is_a_line_not_a_resonance_at_its_damping_bound():
    """Forced-oscillation hum (seed 3, 50 Hz): once accepted as sensor_resonance with zeta
    at its lower bound 0.005; now that candidate is implausible (reason stated) and the line
    wins, its interval covering 50 Hz."""
    from aerohandling.identification.api import identify
    from aerohandling.identification.independent import case

    c = case("forced_oscillation", "periodic_disturbance", 3)
    rep = identify(c.bundle, c.model).report
    assert [s["effect"] for s in rep["steps"]] == ["periodic_disturbance"]
    lo, hi = rep["steps"][0]["ci95"]["f_hz"]
    assert lo <= 50.0 <= hi
    res = [a for a in rep["candidates"] if a["effect"] == "sensor_resonance" and a["round"] == 1]
    assert res and not res[0]["accepted"] and "lower bound" in res[0]["reason"]
