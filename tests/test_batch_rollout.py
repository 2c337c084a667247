"""Batched rollouts and batched campaigns: every car bit for bit its single run."""

from __future__ import annotations

import numpy as np
import pytest

from aerohandling.drivers.base import BatchDriver, PerCarDriver
from aerohandling.drivers.registry import OpenLoopDriver, build_batch_driver, build_driver
from aerohandling.drivers.rollout import CHANNELS, rollout, rollout_batch

ENV = {"road_class": "A", "speed_kmh": 120.0}


def _options(scenario: str, configurations=("baseline", "combi_lamp_vg")) -> list[dict]:
    return [{**ENV, "configuration": c, "scenario": scenario} for c in configurations]


def _assert_same(single, batched) -> None:
    assert (batched.seed, batched.steps, batched.terminated) == (
        single.seed,
        single.steps,
        single.terminated,
    )
    assert batched.fs == single.fs and batched.meta == single.meta
    assert set(batched.signals) == set(CHANNELS) == set(single.signals)
    for c in CHANNELS:
        assert batched.signals[c].dtype == single.signals[c].dtype, c
        assert np.array_equal(batched.signals[c], single.signals[c]), c


@pytest.mark.parametrize(
    ("kind", "profile", "scenario", "duration"),
    [
        ("mpc", None, "straight", 2.0),
        ("mpc", "human_like", "straight", 2.0),
        ("two_point", "average", "straight", 2.0),
        ("crossover", "distracted", "lane_change", 2.0),
        ("learned", None, "straight", 2.0),
        ("open_loop", None, "weave", 3.0),
    ],
)
def test_batch_equals_single_runs(kind, profile, scenario, duration):
    # two configurations (two cores in lock step) x two seeds, cars interleaved
    opts = _options(scenario) * 2
    seeds = [5, 5, 8, 8]
    drv = build_batch_driver(kind, len(seeds), profile)
    assert isinstance(drv, BatchDriver)
    batched = rollout_batch(drv, seeds, duration, opts)
    assert len(batched) == len(seeds)
    for seed, o, b in zip(seeds, opts, batched, strict=True):
        _assert_same(rollout(build_driver(kind, profile), seed, duration, **o), b)
    # the configuration matters: the paired cars differ, the seeds' do too
    assert not np.array_equal(batched[0]["M_z_aero"], batched[1]["M_z_aero"])
    assert not np.array_equal(batched[0]["y"], batched[2]["y"])


class _Constant:
    """Holds one action: 0.3 of full steering rate leaves the lane within about a second."""

    privileged = False

    def __init__(self, value: float) -> None:
        self.value, self.name = value, f"constant_{value}"

    def reset(self, info, seed=None) -> None:
        return None

    def act(self, observation, info) -> np.ndarray:
        return np.array([self.value], dtype=np.float32)


def test_cars_that_terminate_early_stop_recording_like_single_runs():
    # a lane change: the human follows it, the steering-free car leaves the lane when the lane
    # moves (~6 s), the bad driver within a second; the others keep driving after each ends
    makers = [
        lambda: build_driver("two_point", "average"),
        lambda: _Constant(0.3),
        lambda: OpenLoopDriver(),
        lambda: build_driver("two_point", "attentive"),
    ]
    seeds = [1, 2, 3, 4]
    opts = _options("lane_change", ["baseline"] * 2 + ["combi_lamp_vg"] * 2)
    batched = rollout_batch([m() for m in makers], seeds, 9.0, opts)
    singles = [rollout(m(), s, 9.0, **o) for m, s, o in zip(makers, seeds, opts, strict=True)]
    for s, b in zip(singles, batched, strict=True):
        _assert_same(s, b)
    assert [b.terminated for b in batched] == [False, True, True, False]
    assert batched[1].steps < 150 < batched[2].steps < 900 == batched[0].steps
    assert batched[1]["t"].size == batched[1].steps + 1


class _Counting(_Constant):
    """A constant steer that counts its act calls (a driver's run-time figure)."""

    def reset(self, info, seed=None):
        self.calls = 0

    def act(self, observation, info):
        self.calls += 1
        return super().act(observation, info)


def test_a_finished_car_is_not_driven_on():
    # the 0.3 car leaves the lane within a second of a 9 s lane change, the steering-free one
    # on the straight drives on: the first driver is asked no more, so its figures are those of
    # its run alone
    drivers = [_Counting(0.3), _Counting(0.0)]
    opts = _options("lane_change", ["baseline"]) + _options("straight", ["baseline"])
    out = rollout_batch(drivers, [2, 3], 9.0, opts)
    alone = _Counting(0.3)
    single = rollout(alone, 2, 9.0, **opts[0])
    _assert_same(single, out[0])
    assert out[0].terminated and not out[1].terminated
    assert drivers[0].calls == alone.calls == out[0].steps < out[1].steps == drivers[1].calls


def test_zero_duration_and_bad_arguments_are_refused_by_name():
    (r,) = rollout_batch([OpenLoopDriver()], [3], 0.001, _options("straight")[:1])
    assert r.steps == 0 and r["t"].tolist() == [0.0]
    with pytest.raises(ValueError, match="at least one seed"):
        rollout_batch([], [], 1.0)
    with pytest.raises(ValueError, match="2 drivers for 3 seeds"):
        rollout_batch([OpenLoopDriver(), OpenLoopDriver()], [1, 2, 3], 1.0)
    with pytest.raises(ValueError, match="env_options has 2 entries for 3 seeds"):
        rollout_batch([OpenLoopDriver()] * 3, [1, 2, 3], 1.0, _options("straight"))
    with pytest.raises(ValueError, match="PerCarDriver 'open_loop' has 2 drivers.*3 infos"):
        PerCarDriver([OpenLoopDriver()] * 2).reset_batch([{}] * 3, [1, 2, 3])
    with pytest.raises(ValueError, match="at least one driver"):
        PerCarDriver([])
    with pytest.raises(ValueError, match=r"drivers \['mpc'\] differ from 'open_loop' in priv"):
        PerCarDriver([OpenLoopDriver(), build_driver("mpc")])
    with pytest.raises(ValueError, match=r"n >= 1 cars, got 0"):
        build_batch_driver("mpc", 0)

    class Wide(_Constant):
        def act(self, observation, info):
            return np.zeros(2, dtype=np.float32)

    with pytest.raises(ValueError, match=r"returned an action of shape \(2,\).*shape \(1,\)"):
        rollout_batch([Wide(0.0)], [1], 0.1)

    class Short:  # a batch driver that answers for too few cars
        name, privileged = "short", False

        def reset_batch(self, infos, seeds):
            return None

        def act_batch(self, observations, infos):
            return np.zeros((1, 1), dtype=np.float32)

    with pytest.raises(ValueError, match=r"act_batch returned shape \(1, 1\); allowed \(2, 1\)"):
        rollout_batch(Short(), [1, 2], 0.1)


def test_registry_batches_stateful_drivers_one_instance_per_car():
    mpc = build_batch_driver("mpc", 3)
    assert isinstance(mpc, PerCarDriver) and len({id(d) for d in mpc.drivers}) == 3
    assert mpc.privileged and mpc.name == "mpc"
    human = build_batch_driver("two_point", 2, "relaxed", name="h")
    assert len({id(d) for d in human.drivers}) == 2 and human.name == "h"
    assert not human.privileged


# -- campaigns as batches -----------------------------------------------------------------------
CAMPAIGN = {
    "name": "batched",
    "reference": "baseline",
    "configurations": ["baseline", "combi_lamp_vg"],
    "drivers": {
        "mpc": {"type": "mpc"},
        "human": {"type": "two_point"},
        "ol": {"type": "open_loop"},
    },  # fmt: skip
    "seeds": 3,
    "min_pairs": 3,
    "env": {"road_class": "A"},
    "scenarios": {
        "straight": {"scenario": "straight", "duration": 1.5, "drivers": ["mpc", "human"]},
        "weave": {"scenario": "weave", "duration": 12.0, "drivers": ["ol"]},
    },
    "metrics": ["yaw_rate_rms", "steering_torque_rms", "sdlp", "weave_yaw_gain"],
}


def _rows(path):
    from aerohandling.evaluation.store import ResultStore

    with ResultStore(path) as st:
        rows = st.metric_rows("batched")
        runs = {(r["configuration"], r["driver"], r["scenario"], r["seed"]): r for r in st.runs()}
    keyed = {
        (r["configuration"], r["driver"], r["scenario"], r["seed"], r["metric"]): r["value"]
        for r in rows
    }
    return keyed, runs


def _same_values(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        np.array_equal(np.float64(a[k]), np.float64(b[k]), equal_nan=True) for k in a
    )


def test_batched_campaign_stores_what_the_single_run_path_stores(tmp_path, monkeypatch):
    import json

    from aerohandling.evaluation import runner
    from aerohandling.evaluation.campaign import CampaignSpec
    from aerohandling.evaluation.store import ResultStore

    spec = CampaignSpec.model_validate(CAMPAIGN)
    data = spec.model_dump()
    # the old path: every run alone through execute_run (LaneKeepEnv, one driver)
    with ResultStore(tmp_path / "single.sqlite") as st:
        singles = {}
        for key in spec.runs("v"):
            out = runner.execute_run(data, key, True)
            st.write_run(out.result)
            singles[key.as_tuple()] = out
    # batched, interrupted after two runs of the first batch are stored, then resumed
    real_write, writes = ResultStore.write_run, {"n": 0}

    def write_then_stop(self, result):
        writes["n"] += 1
        if writes["n"] == 3:
            raise KeyboardInterrupt
        return real_write(self, result)

    monkeypatch.setattr(ResultStore, "write_run", write_then_stop)
    batches = []
    real_batch = runner.execute_batch
    monkeypatch.setattr(runner, "execute_batch", lambda d, jobs: batches.append(jobs) or
                        real_batch(d, jobs))  # fmt: skip
    out = tmp_path / "out"
    out.mkdir()
    with ResultStore(out / "results.sqlite") as st, pytest.raises(KeyboardInterrupt):
        runner.run_campaign(spec, st, out, "v", backend="inline")
    assert len(batches) == 1 and len(batches[0]) == 3
    monkeypatch.setattr(ResultStore, "write_run", real_write)
    batches.clear()
    with ResultStore(out / "results.sqlite") as st:
        counts = runner.run_campaign(spec, st, out, "v", backend="inline")
    assert counts["ran"] == 16 and counts["skipped"] == 2 and counts["total"] == 18
    # only the missing runs are batched again (the first batch's third with the rest of its
    # group); no batch mixes scenario or driver
    assert sorted(len(b) for b in batches) == [3, 3, 3, 3, 4]
    assert all(len({(k.scenario, k.driver) for k, _ in b}) == 1 for b in batches)
    a, runs_a = _rows(tmp_path / "single.sqlite")
    b, runs_b = _rows(out / "results.sqlite")
    assert len(a) == 12 * 3 + 6 and _same_values(a, b)  # straight: 3 metrics, weave: 1
    for k, ra in runs_a.items():
        rb = runs_b[k]
        assert (ra["terminated"], ra["steps"]) == (rb["terminated"], rb["steps"])
        ea, eb = json.loads(ra["extra"]), json.loads(rb["extra"])
        da, db = ea.pop("driver_diagnostics", {}), eb.pop("driver_diagnostics", {})
        assert ea == eb and da.keys() == db.keys()
        # the MPC's solver counts per run (its solve times are wall time)
        assert {k: v for k, v in da.items() if "time" not in k} == {
            k: v for k, v in db.items() if "time" not in k
        }
    mpc_extra = json.loads(runs_b[("baseline", "mpc", "straight", 0)]["extra"])
    assert mpc_extra["driver_diagnostics"]
    # files per run as before: the trace and aero spectra equal the single run's
    for key in spec.runs("v"):
        single = singles[key.as_tuple()]
        with np.load(runner.trace_path(out, key)) as z:
            assert all(np.array_equal(z[c], single.trace[c]) for c in single.trace)
        with np.load(runner.aero_psd_path(out, key)) as z:
            assert all(np.array_equal(z[c], single.aero_psd[c]) for c in single.aero_psd)


def test_plan_batches_splits_groups_for_the_workers_and_bounds_them():
    from aerohandling.evaluation.campaign import CampaignSpec
    from aerohandling.evaluation.runner import MAX_BATCH, plan_batches

    spec = CampaignSpec.model_validate({**CAMPAIGN, "seeds": 40})
    jobs = [(k, False) for k in spec.runs("v")]  # 3 groups of 80 runs
    plan = plan_batches(spec, jobs, workers=2)
    assert sorted(k.as_tuple() for b in plan for k, _ in b) == sorted(k.as_tuple() for k, _ in jobs)
    assert max(len(b) for b in plan) <= min(MAX_BATCH, -(-240 // 8)) and len(plan) >= 8
    # costliest first: 12 s open loop, then 1.5 s MPC, then 1.5 s human
    assert list(dict.fromkeys(b[0][0].driver for b in plan)) == ["ol", "mpc", "human"]
    assert [len(b) for b in plan_batches(spec, jobs[:5], workers=1)] == [2, 2, 1]
    assert all(len(b) == 1 for b in plan_batches(spec, jobs, workers=2, max_batch=1))
    with pytest.raises(ValueError, match="max_batch must be >= 1, got 0"):
        plan_batches(spec, jobs, max_batch=0)


def _tiny_campaign(tmp_path) -> str:
    import yaml

    spec = {**CAMPAIGN, "drivers": {"ol": {"type": "open_loop"}}, "seeds": 2, "min_pairs": 3}
    spec["scenarios"] = {"straight": {"scenario": "straight", "duration": 0.5}}
    spec["metrics"] = ["yaw_rate_rms"]
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


@pytest.mark.parametrize("compiled", [True, False])
def test_kernels_warm_once_in_the_parent_before_workers(tmp_path, monkeypatch, capsys, compiled):
    import json
    import sys
    import types

    from aerohandling.cli import main
    from aerohandling.evaluation import runner

    calls = []
    fake = types.ModuleType("aerohandling.evaluation.warmup")
    fake.last = {"compiled": compiled}

    def compile_kernels(spec=None):
        calls.append(("warm", spec.name))
        return 12.34

    fake.compile_kernels = compile_kernels
    import aerohandling.evaluation as evaluation_package

    monkeypatch.setitem(sys.modules, "aerohandling.evaluation.warmup", fake)
    monkeypatch.setattr(evaluation_package, "warmup", fake, raising=False)  # if imported

    def pool_here(execute, data, batches, finish, workers):  # no processes: the order counts
        calls.append(("workers", workers))
        for b in batches:
            for out in execute(data, b):
                finish(out)

    monkeypatch.setattr(runner, "_run_pool", pool_here)
    out = tmp_path / "out"
    argv = ["evaluate", "--campaign", _tiny_campaign(tmp_path), "--out", str(out)]
    assert main([*argv, "--workers", "2", "--no-progress", "--export", ""]) == 0
    assert calls == [("warm", "batched"), ("workers", 2)]
    text = capsys.readouterr().out
    assert ("compiled the numba kernels in 12.3 s" in text) is compiled
    doc = json.loads((out / "summary.json").read_text())
    assert doc["kernel_warmup_s"] == 12.34 and doc["kernels_compiled"] is compiled
    if not compiled:
        return
    # inline: no workers, no warm-up
    calls.clear()
    assert main([*argv[:-1], str(tmp_path / "o2"), "--backend", "inline", "--no-progress",
                 "--export", ""]) == 0  # fmt: skip
    assert calls == [] and "kernel_warmup_s" not in json.loads(
        (tmp_path / "o2" / "summary.json").read_text()
    )


def test_evaluate_refuses_a_bad_max_batch_before_writing(tmp_path):
    from aerohandling.evaluation.evaluate import evaluate

    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match=rf"max_batch must be an int >= 0.*got {bad!r}"):
            evaluate(_tiny_campaign(tmp_path), tmp_path / "x", max_batch=bad, progress=False)
    assert not (tmp_path / "x").exists()
