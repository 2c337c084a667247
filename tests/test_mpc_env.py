"""The MPC driver through the Gymnasium environment (the driver protocol end to end)."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.drivers.mpc import MPCDriver
from aerohandling.drivers.rollout import rollout


@pytest.mark.parametrize(
    "configuration", [pytest.param("baseline", marks=pytest.mark.slow), "combi_lamp_vg"]
)
def test_mpc_keeps_the_lane_60_s(configuration):
    driver = MPCDriver()
    rec = rollout(driver, seed=3, duration=60.0, configuration=configuration, road_class="A",
                  initial_offset_std=0.2)  # fmt: skip
    assert rec.completed and rec.steps == 6000
    assert np.abs(rec["y"][500:]).max() < 0.05  # after the initial offset is taken out
    stats = driver.mpc.stats
    assert stats["failures"] == 0 and stats["solves"] >= 1200
