"""``aerohandling drive --script``: a script file's inputs replayed through the real session
path (same loop, same store writes) without a person. Headless (SDL's dummy video driver);
the CLI runs unpaced on the real clock, so nothing here asserts a duration."""

from __future__ import annotations

import json
import os
import re
import textwrap

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import math  # noqa: E402

import numpy as np  # noqa: E402
import pygame  # noqa: E402
import pytest  # noqa: E402

from aerohandling.cli import main  # noqa: E402
from aerohandling.core.config import ConfigError  # noqa: E402
from aerohandling.drivers.rollout import CHANNELS  # noqa: E402
from aerohandling.evaluation.hil.app import DriveOptions, run_session, trace_digest  # noqa: E402
from aerohandling.evaluation.hil.script import ScriptedDriver, load_script  # noqa: E402
from aerohandling.evaluation.hil.session import load_session  # noqa: E402
from aerohandling.evaluation.metrics import METRICS  # noqa: E402
from aerohandling.evaluation.store import ResultStore  # noqa: E402

FOUR = ["straight_line_stability", "steering_effort", "yaw_response", "linearity"]
ANY_METRICS = [n for n, m in METRICS.items() if m.scenario == "any"]
MEASURED = ("timing", "latency")  # extra fields that measure the machine, not the run

SESSION = """\
name: t_script
seed: 3
configurations: [baseline, combi_lamp_vg]
repetitions: 2
duration: 1.2
env: {lateral_aero: false}
"""
SCRIPT = """\
session: session.yaml
input: keyboard
runs:
  - steer:
      - {t: 0.10, press: left}
      - {t: 0.20, release: left}
      - {t: 0.50, press: right}
      - {t: 0.60, release: right}
    ratings: {straight_line_stability: 7, steering_effort: 10, yaw_response: 3, linearity: 5}
  - steer:
      - {t: 0.30, press: shift}
      - {t: 0.30, press: right}
      - {t: 0.35, release: right}
      - {t: 0.40, release: shift}
    ratings: [2, 4, 6, 8]
    enter: mouse
"""


class FakeClock:
    def __init__(self, t: float = 50.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += max(dt, 0.0)


def write(folder, name: str, text: str):
    p = folder / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture
def files(tmp_path):
    write(tmp_path, "session.yaml", SESSION)
    return tmp_path, write(tmp_path, "demo_run.yaml", SCRIPT)


def stored(out) -> dict:
    """Everything the store holds of a session but the machine's figures (loop timing,
    latency, wall time, finish time), and the trace files' arrays."""
    with ResultStore(out / "results.sqlite") as store:
        runs = []
        for r in store.runs():
            extra = json.loads(r["extra"])
            for k in MEASURED:
                extra.pop(k)
            runs.append({k: v for k, v in r.items() if k not in ("wall_s", "finished_at", "extra")}
                        | {"extra": extra})  # fmt: skip
        metrics = store.metric_rows()
        ratings = sorted(store.rating_rows(), key=lambda r: (r["run_id"], r["attribute"]))
    traces = {}
    for r in runs:
        with np.load(out / r["extra"]["trace"]["file"]) as npz:
            traces[r["run_id"]] = {c: npz[c] for c in npz.files}
    return {"runs": runs, "metrics": metrics, "ratings": ratings, "traces": traces}


def test_scripted_session_end_to_end_and_reproducible(files, capsys):
    folder, script = files
    out1, out2 = folder / "a", folder / "b"
    assert main(["drive", "--script", str(script), "--out", str(out1)]) == 0
    printed = capsys.readouterr().out
    assert "no window, as fast as it runs" in printed and "rater demo_run" in printed
    assert "4 of 4 runs in the store (4 driven now, 0 from before, 4 rated now)" in printed
    a = stored(out1)
    assert len(a["runs"]) == 4 and len(a["ratings"]) == 16
    assert len(a["metrics"]) == 4 * len(ANY_METRICS)
    assert any(m["metric"] == "steering_torque_rms" and m["value"] > 0 for m in a["metrics"])
    spec = load_session(folder / "session.yaml")
    for run in a["runs"]:
        extra = run["extra"]
        assert run["driver"] == "script:demo_run" and extra["driver_type"] == "script"
        assert extra["paced"] is False and extra["input"] == "keyboard"
        assert extra["script"]["file"] == str(script.resolve())
        # the trace file holds every channel of the run, and the digest stored is its digest
        tr = a["traces"][run["run_id"]]
        assert set(tr) == set(CHANNELS) and len(tr["t"]) == run["steps"] + 1 == 121
        assert trace_digest(tr) == extra["trace"]["sha256"]
    # run i replays runs[i mod 2]: the ratings stored are the script's, entered by keys (even
    # trials) and by mouse (odd trials)
    by_trial = {r["extra"]["trial"]: r["run_id"] for r in a["runs"]}
    want = {0: [7, 10, 3, 5], 1: [2, 4, 6, 8], 2: [7, 10, 3, 5], 3: [2, 4, 6, 8]}
    for trial, values in want.items():
        got = {r["attribute"]: r["rating"] for r in a["ratings"] if r["run_id"] == by_trial[trial]}
        assert got == dict(zip(spec.attributes, map(float, values), strict=True))
    # the same script again, into another store: the same numbers, bit for bit
    assert main(["drive", "--script", str(script), "--out", str(out2)]) == 0
    b = stored(out2)
    assert a["runs"] == b["runs"] and a["metrics"] == b["metrics"] and a["ratings"] == b["ratings"]
    for rid, tr in a["traces"].items():
        for c in CHANNELS:
            assert np.array_equal(tr[c], b["traces"][rid][c], equal_nan=True), c
    # resume: nothing left, and the report reads the script's ratings
    assert main(["drive", "--script", str(script), "--out", str(out1)]) == 0
    assert "0 driven now, 4 from before" in capsys.readouterr().out
    assert main(["evaluate", "--ratings", "--out", str(out1)]) == 0
    doc = json.loads((out1 / "ratings.json").read_text())
    assert doc["sessions"][0]["drivers"] == ["script:demo_run"]


@pytest.mark.slow  # real-time pacing; the unpaced session is test_scripted_session_end_to_end...
def test_paced_and_unpaced_runs_store_identical_records(files):
    """Inputs are tied to control steps, not to the clock: real-time pacing (simulated clock,
    and the real one) records exactly what the unpaced run records."""
    folder, path = files
    script = load_script(path)
    spec = load_session(folder / "session.yaml").model_copy(update={"repetitions": 1})
    digests = {}
    for name, realtime, fake in (("fast", False, False), ("fake", True, True),
                                 ("real", True, False)):  # fmt: skip
        clk = FakeClock()
        kw = {"clock": clk, "sleep": clk.sleep} if fake else {}
        opts = DriveOptions(headless=True, realtime=realtime, devices=False, spin_s=0.0)
        res = run_session(spec, folder / name, "x", options=opts, injector=ScriptedDriver(script),
                          driver="script", **kw)  # fmt: skip
        assert not res.interrupted and len(res.run_ids) == 2
        episodes = [res.episodes[i] for i in sorted(res.episodes)]
        digests[name] = [trace_digest(ep.rollout.signals) for ep in episodes]
        with ResultStore(folder / name / "results.sqlite") as store:
            assert {json.loads(r["extra"])["paced"] for r in store.runs()} == {realtime}
    assert digests["fast"] == digests["fake"] == digests["real"]
    assert len(set(digests["fast"])) == 2  # the two runs differ


def test_an_input_at_t_reaches_the_step_that_starts_at_t(tmp_path):
    write(tmp_path, "session.yaml", SESSION.replace("repetitions: 2", "repetitions: 1")
          + "rate: false\n")  # fmt: skip
    keys = write(tmp_path, "keys.yaml", """\
        session: session.yaml
        runs:
          - steer: [{t: 0.10, press: left}, {t: 0.20, release: left}]
        """)  # fmt: skip
    stick = write(tmp_path, "stick.yaml", """\
        session: session.yaml
        input: joystick
        runs:
          - steer: [{t: 0.05, axis: -0.002}, {t: 0.3, axis: 0.001}]
        """)  # fmt: skip
    spec = load_session(tmp_path / "session.yaml")
    rate = math.radians(20.0)
    for path in (keys, stick):
        s = load_script(path)
        opts = DriveOptions(headless=True, realtime=False, devices=False, input=s.input)
        res = run_session(spec, tmp_path / path.stem, "x", options=opts,
                          injector=ScriptedDriver(s), driver="script")  # fmt: skip
        sw = res.episodes[0].rollout["delta_sw"]
        if s.input == "keyboard":
            # step k starts at (k - 1) dt: held from step 11 (t = 0.10) to step 20
            assert sw[10] == 0.0 and sw[11] == pytest.approx(rate * 0.01, rel=1e-6)
            assert sw[20] == pytest.approx(10 * rate * 0.01, rel=1e-6) and sw[25] == sw[20]
        else:  # the axis angle is reached by the end of the step that read it
            assert sw[5] == 0.0
            assert sw[6] == pytest.approx(0.002 * math.radians(450), rel=1e-5)
            assert sw[31] == pytest.approx(-0.001 * math.radians(450), rel=1e-5)


@pytest.mark.slow
def test_a_script_session_ignores_real_devices(files):
    """A script's session reads only scripted events (a key pressed in its window does not
    steer), so the record is the script's."""
    folder, path = files
    script = load_script(path)
    spec = load_session(folder / "session.yaml").model_copy(update={"repetitions": 1})
    pure = ScriptedDriver(script)

    def with_a_stray_key(screen, ctx):
        evs = pure(screen, ctx)
        if screen == "drive" and ctx["step"] == 5:
            evs.append(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RIGHT))  # unscripted
        return evs

    opts = DriveOptions(headless=True, realtime=False, devices=False)
    ref = run_session(spec, folder / "ref", "x", options=opts, injector=ScriptedDriver(script),
                      driver="script")  # fmt: skip
    got = run_session(spec, folder / "got", "x", options=opts, injector=with_a_stray_key,
                      driver="script")  # fmt: skip
    for i in ref.episodes:
        assert trace_digest(got.episodes[i].rollout.signals) == trace_digest(
            ref.episodes[i].rollout.signals
        )


@pytest.mark.parametrize(
    ("run", "printed", "stored_runs", "rated"),
    [
        ("{start: escape}", r"on the ready screen of run 1 of 4 \(Car \d+\): it was not started",
         0, 0),
        ("{steer: [{t: 0.5, press: escape}]}",
         r"while driving run 1 of 4 \(Car \d+\) 0.5 s into it: that run was discarded", 0, 0),
        ("{ratings: escape}", r"on the rating form of run 1 of 4 \(Car \d+\): the run is stored, "
         r"its ratings are not \(it stays unrated\); rerun the same command to drive the 3 "
         r"runs left", 1, 0),
    ],
)  # fmt: skip
def test_escape_from_a_script(files, capsys, run, printed, stored_runs, rated):
    folder, _ = files
    path = write(folder, "esc.yaml", f"session: session.yaml\nruns: [{run}]\n")
    assert main(["drive", "--script", str(path), "--out", str(folder / "o")]) == 0
    out = capsys.readouterr().out
    assert re.search(f"interrupted: ended {printed}", out), out
    with ResultStore(folder / "o" / "results.sqlite") as store:
        assert len(store.runs()) == stored_runs and len(store.rating_rows()) == rated


def test_the_shipped_demo_script_fits_its_session():
    script = load_script("demo")
    spec = load_session(script.session)
    assert spec.name == "demo" and spec.rate
    script.check(spec, "demo")
    assert {r.enter for r in script.runs} == {"keys", "mouse"}


# -- bad script files -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("body", "needles"),
    [
        ("runs: [{steer: [{t: 1, presss: left}]}]", ["runs.0.steer.0.presss", "unknown field"]),
        ("runs: [{steer: [{t: 1, press: up}]}]", ["runs.0.steer.0.press", "'up'"]),
        ("runs: [{steer: [{t: 1, press: left, axis: 0.1}]}]",
         ["runs.0.steer.0", "exactly one of press, release or axis", "['press', 'axis']"]),
        ("runs: [{steer: [{t: -1, press: left}]}]", ["runs.0.steer.0.t", "(got -1)"]),
        ("runs: [{steer: [{t: 2, press: left}, {t: 1, release: left}]}]",
         ["runs.0.steer", "input 1 at t = 1 s comes after input 0 at t = 2 s"]),
        ("runs: [{ratings: [7, 11, 3, 5]}]", ["runs.0.ratings", "1-10 (SAE J1441), got 11"]),
        ("runs: [{ratings: {linearity: 7.5}}]", ["runs.0.ratings", "got 7.5"]),
        ("runs: [{ratings: later}]", ["runs.0.ratings", "'later'"]),
        ("runs: [{steer: [{t: 1, axis: 0.1}]}]", ["runs.0.steer.0", "axis input in a keyboard"]),
        ("input: joystick\nruns: [{steer: [{t: 1, press: left}]}]",
         ["runs.0.steer.0", "key input ('left') in a joystick script"]),
        ("input: joystick\nruns: [{steer: [{t: 1, axis: 1.5}]}]", ["runs.0.steer.0.axis", "1.5"]),
        ("input: wheel\nruns: [{}]", ["field 'input'", "'wheel'"]),
        ("runs: []", ["field 'runs'"]),
        ("- a list", ["expected a mapping"]),
        ("runs: [{steer: [t: 1}]", ["not valid YAML"]),
    ],
)  # fmt: skip
def test_bad_script_files_name_file_field_and_value(tmp_path, body, needles):
    path = write(tmp_path, "bad.yaml", body + "\n")
    with pytest.raises(ConfigError) as err:
        load_script(path)
    msg = str(err.value)
    assert str(path) in msg
    for needle in needles:
        assert needle in msg


@pytest.mark.parametrize(
    ("runs", "needles"),
    [
        ("[{steer: [{t: 1.2, press: left}]}]",
         ["runs.0.steer.0.t", "end of the session's 1.2 s runs", "(got 1.2)"]),
        ("[{}]", ["runs.0.ratings", "missing", "rates ['straight_line_stability'"]),
        ("[{ratings: {straight_line_stability: 7, comfort: 3}}]",
         ["runs.0.ratings", "missing ['steering_effort', 'yaw_response', 'linearity']",
          "not rated in it: ['comfort']"]),
        ("[{ratings: [7, 7, 7, 7]}, {ratings: [7, 7]}]",
         ["runs.1.ratings", "2 ratings for the session's 4 attributes"]),
    ],
)  # fmt: skip
def test_a_script_that_does_not_fit_the_session_is_refused(files, capsys, runs, needles):
    folder, _ = files
    path = write(folder, "misfit.yaml", f"session: session.yaml\nruns: {runs}\n")
    assert main(["drive", "--script", str(path), "--out", str(folder / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: does not fit the session 't_script'" in err
    for needle in needles:
        assert needle in err
    assert not (folder / "o" / "results.sqlite").exists()  # refused before anything ran


def test_ratings_for_a_session_that_does_not_rate_are_refused(files, capsys):
    folder, _ = files
    write(folder, "norate.yaml", SESSION + "rate: false\n")
    path = write(folder, "s.yaml", "runs: [{ratings: [1, 2, 3, 4]}]\n")
    argv = ["drive", "--session", str(folder / "norate.yaml"), "--script", str(path)]
    assert main(argv + ["--out", str(folder / "o")]) == 2
    err = capsys.readouterr().err
    assert "runs.0.ratings" in err and "does not rate (rate: false)" in err


def test_script_options_errors(files, capsys):
    folder, script = files
    assert main(["drive", "--realtime", "--out", str(folder / "o")]) == 2
    assert "--realtime and --window go with --script" in capsys.readouterr().err
    argv = ["drive", "--script", str(script), "--input", "joystick", "--out", str(folder / "o")]
    assert main(argv) == 2
    assert "steers by keyboard" in capsys.readouterr().err
    assert main(["drive", "--script", str(folder / "nope.yaml")]) == 2
    assert "nope.yaml: file not found" in capsys.readouterr().err
