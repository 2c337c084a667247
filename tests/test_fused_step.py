"""The fused step (aerohandling.envs.fused) against the trajectories of the unfused one."""

from __future__ import annotations

import numpy as np
import pytest
from lane_keep_reference import REFERENCE, SETUPS, run_setup


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as d:
        return {k: d[k] for k in d.files}


@pytest.mark.parametrize("name", list(SETUPS))
def test_fused_step_is_bitwise_the_recorded_reference(name, reference):
    got = run_setup(name)
    keys = sorted(k.split("/", 1)[1] for k in reference if k.startswith(f"{name}/"))
    assert keys and sorted(got) == keys
    bad = {}
    for k in keys:
        want, have = reference[f"{name}/{k}"], got[k]
        assert have.shape == want.shape, (name, k)
        if not np.array_equal(have, want):
            bad[k] = float(np.max(np.abs(have.astype(float) - want.astype(float))))
    assert not bad, f"{name}: not bitwise equal (max deviation per field): {bad}"
