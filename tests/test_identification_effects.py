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
