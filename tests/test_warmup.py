"""evaluation.warmup.compile_kernels: every kernel a campaign uses is compiled or loaded in the
calling process, and a second call compiles nothing."""

from __future__ import annotations

import json
from types import SimpleNamespace

from aerohandling.evaluation import warmup
from aerohandling.evaluation.campaign import CampaignSpec
from aerohandling.vehicle import plant as pl

SPEC = {
    "name": "warm",
    "configurations": ["baseline"],
    "reference": "baseline",
    "drivers": {"human": {"type": "two_point", "profile": "average"},
                "open_loop": {"type": "open_loop"}},
    "seeds": 1,
    "env": {"road_class": "A"},
    "scenarios": {"straight": {"scenario": "straight", "duration": 1.0, "drivers": ["human"]},
                  "weave": {"scenario": "weave", "duration": 1.0, "drivers": ["open_loop"]}},
}  # fmt: skip


def test_compile_kernels_compiles_every_plant_kernel_then_only_checks(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # the marker file, not numba's cache
    spec = CampaignSpec.model_validate(SPEC)
    assert not warmup.cache_is_warm(spec)  # no full warm-up recorded yet
    seconds = warmup.compile_kernels(spec)
    assert seconds > 0 and warmup.last["seconds"] == seconds
    assert warmup.last["skipped"] is False
    assert warmup.last["kernels"] >= 6
    for kernel in (pl._step_rk4_serial, pl._step_zoh_serial):
        assert kernel.signatures, kernel  # compiled (or loaded) in this process
    if warmup.threads.num_threads() > 1:
        assert pl._step_rk4_parallel.signatures and pl._step_zoh_parallel.signatures
    marker = tmp_path / "aerohandling" / "numba" / warmup.threads.kernel_source_hash()
    marker = marker / warmup.MARKER
    assert marker.is_file()
    # the same driver modules again: every kernel still cached and current, only checked
    warmup.compile_kernels(spec)
    assert warmup.last["skipped"] is True and warmup.last["compiled"] is False
    # a kernel the marker does not know (new or changed code): a full warm-up again
    doc = json.loads(marker.read_text())
    for entry in doc.values():
        entry["cached"].append("aerohandling.vehicle.plant.new_kernel")
    marker.write_text(json.dumps(doc))
    warmup.compile_kernels(spec)
    assert warmup.last["skipped"] is False and warmup.last["compiles"] == 0  # loads, no compile
    # a custom driver type: its kernels cannot be known, never skipped
    custom = SimpleNamespace(drivers={"mine": SimpleNamespace(type="mypkg.drivers:Mine")})
    assert warmup._key(custom) is None
