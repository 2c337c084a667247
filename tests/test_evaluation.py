"""Campaigns, store, statistics, verdicts, report and the evaluate command."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
import yaml

from aerohandling.cli import main
from aerohandling.core.config import ConfigError
from aerohandling.evaluation.campaign import CampaignSpec, load_campaign
from aerohandling.evaluation.evaluate import evaluate
from aerohandling.evaluation.stats import decide, mean_ci, paired_relative_change
from aerohandling.evaluation.store import ResultStore, RunKey, RunResult, StoreError
from aerohandling.evaluation.traces import TRACE_CHANNELS, load_traces, trace_path

SMALL = {
    "name": "small",
    "reference": "baseline",
    "configurations": ["baseline", "combi_lamp_vg"],
    "drivers": {"hands_on": {"type": "open_loop"}},
    "seeds": 3,
    "min_pairs": 3,
    "env": {"lateral_aero": False},
    "scenarios": {
        "straight": {"scenario": "straight", "duration": 6.0},
        "weave": {"scenario": "weave", "duration": 12.0},
    },
    "verdicts": {
        "straight_line_stability": {"metric": "yaw_rate_rms", "scenario": "straight"},
        "steering_effort": {"metric": "steering_torque_rms", "scenario": "straight"},
    },
}


def _spec(**over) -> CampaignSpec:
    return CampaignSpec.model_validate({**SMALL, **over})


def test_default_campaign_file_is_valid():
    spec = load_campaign()
    assert spec.configurations == ["baseline", "combi_lamp_vg"]
    assert set(spec.verdicts) == {
        "straight_line_stability",
        "steering_effort",
        "yaw_response",
        "linearity",
    }
    assert len(spec.seed_list) >= 10 and spec.scenarios["straight"].duration == 45.0
    # yaw response and linearity from the open-loop tests that measure the car itself
    assert spec.scenarios[spec.verdicts["yaw_response"].scenario].scenario == "step_steer"
    assert spec.scenarios[spec.verdicts["linearity"].scenario].scenario == "weave"
    assert spec.correction == "holm" and spec.replication_blocks == 2 and spec.min_pairs == 5
    assert {c.metric for c in spec.checks.values()} >= {"weave_yaw_gain", "weave_yaw_lag"}


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        ({"configurations": ["baseline", "big_wing"]}, "unknown configuration.*big_wing.*allowed"),
        ({"drivers": {"x": {"type": "robot"}}}, "unknown driver type 'robot'.*allowed"),
        ({"metrics": ["sdlp", "wobble"]}, "unknown metric.*wobble.*allowed"),
        ({"scenarios": {"s": {"scenario": "moon"}}}, "unknown scenario 'moon'.*allowed"),
        (
            {"verdicts": {"comfort": {"metric": "sdlp", "scenario": "straight"}}},
            "unknown attribute.*comfort",
        ),
        ({"env": {"colour": 1}}, "unknown env option.*colour"),
    ],
)
def test_bad_campaign_files_are_refused(tmp_path, patch, message):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({**SMALL, **patch}))
    with pytest.raises(ConfigError, match=message) as err:
        load_campaign(path)
    assert str(path) in str(err.value)


def test_statistics_closed_form():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    m, lo, hi = mean_ci(x, 2000, 0.95)
    assert m == 3.0 and lo < 3.0 < hi and hi - lo < 3.2
    # identical configurations: exactly zero change, CI [0, 0] -> unchanged
    ch, lo, hi = paired_relative_change(x, x.copy(), 2000, 0.95)
    assert (ch, lo, hi) == (0.0, 0.0, 0.0)
    assert decide("yaw_rate_rms", lo, hi) == "unchanged"
    # a consistent 20 % reduction of a lower-is-better metric is an improvement
    rng = np.random.default_rng(0)
    ref = 1 + rng.random(10)
    ch, lo, hi = paired_relative_change(ref, 0.8 * ref, 2000, 0.95)
    assert ch == pytest.approx(-0.2) and hi < 0
    assert decide("yaw_rate_rms", lo, hi) == "improved"
    assert decide("yaw_linearity_index", lo, hi) == "worse"  # higher is better there
    # a reference mean of zero: no relative interval, so no verdict either way
    ch, lo, hi = paired_relative_change(np.array([-1.0, 1.0, -2.0, 2.0]), ref[:4], 2000, 0.95)
    assert np.isnan([ch, lo, hi]).all()
    assert decide("yaw_rate_rms", lo, hi) == "inconclusive"


def test_campaign_verdicts_store_and_resume(tmp_path):
    out = tmp_path / "run"
    s1 = evaluate(_spec(), out, backend="inline", progress=False)
    assert s1["run_counts"] == {
        "total": 12,
        "skipped": 0,
        "ran": 12,
        "terminated": 0,
        "regenerated": 0,
    }
    doc = json.loads((out / "summary.json").read_text())
    assert doc["format"] == "aerohandling-evaluation/1" and doc["seeds"] == 3
    verdicts = {v["attribute"]: v for v in doc["verdicts"]}
    # lower wake fluctuations: hands-on car wanders and is loaded measurably less with the VG
    assert verdicts["straight_line_stability"]["verdict"] == "improved"
    assert verdicts["steering_effort"]["verdict"] == "improved"
    assert verdicts["straight_line_stability"]["relative_change"] < -0.2
    m = {(r["configuration"], r["metric"]): r for r in doc["metrics"]}
    assert np.isfinite(m[("baseline", "on_centre_torque_gradient_0g")]["mean"])
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 4 and "claims" in html.lower()
    # every run's time series (the default --export-series all), one file per run
    files = sorted((out / "traces").glob("*.npz"))
    assert len(files) == 12
    with sqlite3.connect(out / "results.sqlite") as conn:
        rows = conn.execute("SELECT scenario, configuration, driver, seed, steps FROM runs")
        for scenario, cfg, drv, seed, steps in rows.fetchall():
            key = RunKey("small", cfg, drv, scenario, seed, "")
            with np.load(trace_path(out, key)) as z:
                assert set(z.files) == set(TRACE_CHANNELS)
                assert z["t"].dtype == np.float32 and len(z["t"]) == steps + 1
    first = load_traces(out, seed=0)[("straight", "baseline", "hands_on")]["y"]
    other = load_traces(out, seed=2)[("straight", "baseline", "hands_on")]["y"]
    assert first.shape == other.shape and not np.array_equal(first, other)
    # resume: nothing is redone, nothing lost
    s2 = evaluate(_spec(), out, backend="inline", progress=False)
    assert s2["run_counts"]["ran"] == 0 and s2["run_counts"]["skipped"] == 12
    assert s2["verdicts"] == s1["verdicts"]
    with sqlite3.connect(out / "results.sqlite") as conn:
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 12
    assert (out / "metrics.csv").read_text().startswith("run_id,campaign")
    import pyarrow.parquet as pq

    assert pq.read_table(out / "metrics.parquet").num_rows > 12 * 5


def test_export_series_first_and_none(tmp_path):
    spec = _spec(seeds=[4, 1], scenarios={"straight": SMALL["scenarios"]["straight"]})
    evaluate(spec, tmp_path / "first", backend="inline", progress=False, series="first")
    names = sorted(p.name for p in (tmp_path / "first" / "traces").glob("*.npz"))
    assert names == [
        "straight__baseline__hands_on__seed4.npz",
        "straight__combi_lamp_vg__hands_on__seed4.npz",
    ]  # the campaign's first seed, as listed
    evaluate(spec, tmp_path / "none", backend="inline", progress=False, series="none")
    assert not (tmp_path / "none" / "traces").exists()
    assert (tmp_path / "none" / "report.html").is_file()
    with pytest.raises(ValueError, match=r"--export-series 'some'.*\['all', 'first', 'none'\]"):
        evaluate(spec, tmp_path / "x", backend="inline", progress=False, series="some")
    with pytest.raises(ValueError, match=r"unknown export format 'xlsx'"):
        evaluate(spec, tmp_path / "x", backend="inline", progress=False, exports=("xlsx",))
    assert not (tmp_path / "x").exists()  # refused before any run


def test_interrupted_campaign_resumes_without_redoing(tmp_path, monkeypatch):
    import aerohandling.evaluation.runner as runner

    calls = {"n": 0}
    real = runner.execute_batch

    def flaky(data, jobs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # the user presses Ctrl-C during the second batch
        return real(data, jobs)

    # 12 runs inline: 4 batches of 3 (runner.plan_batches)
    monkeypatch.setattr(runner, "execute_batch", flaky)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        evaluate(_spec(), out, backend="inline", progress=False)
    with ResultStore(out / "results.sqlite") as st:
        assert len(st.runs("small")) == 3  # the first batch's three runs survived intact
    monkeypatch.setattr(runner, "execute_batch", real)
    s = evaluate(_spec(), out, backend="inline", progress=False)
    assert s["run_counts"]["skipped"] == 3 and s["run_counts"]["ran"] == 9


def test_a_failing_run_costs_its_batch_mates_nothing(tmp_path, monkeypatch):
    import pickle

    import aerohandling.evaluation.runner as runner

    real_batch, real_run = runner._execute_batch, runner._execute_run

    def bad(key):
        return key.seed == 1 and key.configuration == "combi_lamp_vg"

    def batch(data, jobs):
        if any(bad(k) for k, _ in jobs):
            raise ValueError("driver fault in one car")
        return real_batch(data, jobs)

    def run(data, key, keep):
        if bad(key):
            raise ValueError(f"driver fault: seed {key.seed}")
        return real_run(data, key, keep)

    monkeypatch.setattr(runner, "_execute_batch", batch)
    monkeypatch.setattr(runner, "_execute_run", run)
    out = tmp_path / "run"
    with pytest.raises(ValueError, match="driver fault: seed 1"):  # the failing run's own error
        evaluate(_spec(), out, backend="inline", progress=False)
    with ResultStore(out / "results.sqlite") as st:
        stored = {(r["configuration"], r["seed"]) for r in st.runs("small")}
    # every run of the failing batch but the bad one was stored (the batches before it too)
    assert ("combi_lamp_vg", 1) not in stored and len(stored) >= 2
    mates = [k for b in runner.plan_batches(_spec(), [(k, False) for k in _spec().runs("v")], 1)
             if any(bad(k) for k, _ in b) for k, _ in b if not bad(k)]  # fmt: skip
    assert mates and all((k.configuration, k.seed) in stored for k in mates)
    # the error crosses a process boundary whole (pool workers)
    err = pickle.loads(pickle.dumps(runner.BatchRunError(ValueError("x"), [])))
    assert isinstance(err.original, ValueError) and err.outputs == []


def test_identical_configurations_are_unchanged(tmp_path):
    spec = _spec(configurations=["baseline", "combi_lamp_vg"], seeds=3)
    # the same configuration under two names: a store with duplicated baseline rows
    out = tmp_path / "same"
    evaluate(spec, out, backend="inline", progress=False)
    with ResultStore(out / "results.sqlite") as st:
        rows = [r for r in st.metric_rows("small") if r["configuration"] == "baseline"]
    twin = [{**r, "configuration": "combi_lamp_vg"} for r in rows]
    from aerohandling.evaluation.stats import summarise

    summary = summarise(spec, rows + twin)
    assert summary["verdicts"] and all(v.verdict == "unchanged" for v in summary["verdicts"])
    assert all(v.relative_change == 0.0 for v in summary["verdicts"])


def test_pool_backend_equals_inline(tmp_path):
    spec = _spec(seeds=2, scenarios={"straight": {"scenario": "straight", "duration": 4.0}})
    a = evaluate(spec, tmp_path / "a", backend="inline", progress=False, exports=())
    b = evaluate(spec, tmp_path / "b", backend="pool", workers=2, progress=False, exports=())
    assert a["metrics"] == b["metrics"] and a["verdicts"] == b["verdicts"]


@pytest.mark.slow  # Ray start-up; the pool backend's equality test is the reduced variant
def test_ray_backend_on_a_local_instance(tmp_path):
    pytest.importorskip("ray")
    spec = _spec(seeds=2, scenarios={"straight": {"scenario": "straight", "duration": 4.0}})
    a = evaluate(spec, tmp_path / "a", backend="inline", progress=False, exports=())
    r = evaluate(spec, tmp_path / "r", backend="ray", workers=2, progress=False, exports=())
    assert r["run_counts"]["ran"] == 4
    assert a["metrics"] == r["metrics"]


def test_corrupted_store_is_detected_and_left_untouched(tmp_path):
    path = tmp_path / "results.sqlite"
    path.write_bytes(b"this is not a database" * 100)
    before = path.read_bytes()
    with pytest.raises(StoreError, match="results.sqlite"):
        ResultStore(path)
    assert path.read_bytes() == before
    out = tmp_path
    assert (
        main(["evaluate", "--campaign", _write(tmp_path), "--out", str(out), "--no-progress"]) == 2
    )
    assert path.read_bytes() == before


def test_foreign_sqlite_file_is_refused(tmp_path):
    path = tmp_path / "results.sqlite"
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE other (x)")
    with pytest.raises(StoreError, match="not an aerohandling results store"):
        ResultStore(path)


def test_store_write_is_atomic_per_run(tmp_path):
    key = RunKey("c", "baseline", "d", "s", 0, "v")
    with ResultStore(tmp_path / "r.sqlite") as st:
        st.write_run(RunResult(key, {"a": (1.0, "m")}, False, 10, 0.1, {}))
        with pytest.raises(sqlite3.IntegrityError):  # the same key twice: refused, no half rows
            st.write_run(RunResult(key, {"a": (2.0, "m"), "b": (3.0, "m")}, False, 10, 0.1, {}))
        rows = st.metric_rows()
    assert [(r["metric"], r["value"]) for r in rows] == [("a", 1.0)]


def _write(tmp_path) -> str:
    p = tmp_path / "small.yaml"
    p.write_text(yaml.safe_dump(SMALL))
    return str(p)


def test_cli_evaluate_errors_name_the_problem(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**SMALL, "configurations": ["baseline", "flying"]}))
    assert main(["evaluate", "--campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "flying" in err and "allowed" in err
    with pytest.raises(SystemExit):
        main(["evaluate", "--backend", "cloud"])
