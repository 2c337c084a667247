"""evaluation.warmup.compile_kernels: every kernel a campaign uses is compiled or loaded in the
calling process, and a second call compiles nothing."""

from __future__ import annotations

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


def test_compile_kernels_compiles_every_plant_kernel_then_only_loads():
    spec = CampaignSpec.model_validate(SPEC)
    seconds = warmup.compile_kernels(spec)
    assert seconds > 0 and warmup.last["seconds"] == seconds
    assert warmup.last["kernels"] >= 6
    for kernel in (pl._step_rk4_serial, pl._step_zoh_serial):
        assert kernel.signatures, kernel  # compiled (or loaded) in this process
    if warmup.threads.num_threads() > 1:
        assert pl._step_rk4_parallel.signatures and pl._step_zoh_parallel.signatures
    warmup.compile_kernels(spec)
    assert warmup.last["compiled"] is False and warmup.last["compiles"] == 0
