"""Every model family's session satisfies the written :class:`Session` protocol, and the
optional report sections are stated (None / {}) rather than probed for."""

from __future__ import annotations

import pytest

from aerohandling.identification.models import MODELS
from aerohandling.identification.protocols import Session
from aerohandling.identification.synth import forced_oscillation, load_series, vehicle_test


def _bundles():
    return {
        "qum": forced_oscillation(None, seed=3).bundle,
        "fum": forced_oscillation(None, seed=3).bundle,
        "single_track": vehicle_test(None, "large", 5).bundle,
        "spectral": load_series(None, "large", (40.0,), 7, duration=10.0).bundle,
    }


@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_model_builds_a_session(model):
    session = MODELS[model].build(_bundles()[model], model)
    assert isinstance(session, Session)
    assert session.kind == MODELS[model].kind and session.model == model
    assert session.problems
    static, free = session.static_parameters(), session.free_fit_reference()
    assert static is None or isinstance(static, dict)
    assert free is None or isinstance(free, dict)
    # which families have which optional section (what the report writes)
    assert (static is not None) == (model != "spectral")
    assert (free is not None) == (model in ("qum", "fum"))


def test_an_object_lacking_a_member_is_not_a_session():
    class Partial:
        kind = "forced_oscillation"
        model = "qum"

        def run_loop(self, max_steps, log=None):
            raise NotImplementedError

    assert not isinstance(Partial(), Session)
