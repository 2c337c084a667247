"""Human in the loop (``aerohandling drive``): pacing, input mapping, blind counterbalanced
sessions, the store, the ratings report. Headless (SDL's dummy video driver) with scripted
pygame events and a simulated clock, so nothing here depends on this machine's load; real
timing is measured in benchmarks/bench_drive.py."""

from __future__ import annotations

import json
import math
import os
import sqlite3
from itertools import pairwise

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np  # noqa: E402
import pygame  # noqa: E402
import pytest  # noqa: E402

from aerohandling.cli import main  # noqa: E402
from aerohandling.core.config import ConfigError  # noqa: E402
from aerohandling.drivers.registry import OpenLoopDriver  # noqa: E402
from aerohandling.drivers.rollout import CHANNELS, rollout  # noqa: E402
from aerohandling.envs.config import CONFIGURATIONS  # noqa: E402
from aerohandling.envs.lane_keep import LaneKeepEnv  # noqa: E402
from aerohandling.evaluation.hil.analysis import ratings_summary, ratings_text  # noqa: E402
from aerohandling.evaluation.hil.app import DriveOptions, run_session  # noqa: E402
from aerohandling.evaluation.hil.controls import ControlOptions, SteeringControls  # noqa: E402
from aerohandling.evaluation.hil.loop import drive_episode  # noqa: E402
from aerohandling.evaluation.hil.ratings import RatingForm  # noqa: E402
from aerohandling.evaluation.hil.session import (  # noqa: E402
    SessionSpec,
    balance,
    is_balanced,
    load_session,
    make_schedule,
    williams_square,
)
from aerohandling.evaluation.hil.timing import LatencyMeter, Pacer  # noqa: E402
from aerohandling.evaluation.metrics import METRICS  # noqa: E402
from aerohandling.evaluation.store import ResultStore, RunKey, RunResult  # noqa: E402

KD, KU = pygame.KEYDOWN, pygame.KEYUP
ANY_METRICS = [n for n, m in METRICS.items() if m.scenario == "any"]
FOUR = ["straight_line_stability", "steering_effort", "yaw_response", "linearity"]


class FakeClock:
    """Simulated time: only ``sleep`` and ``work`` advance it."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.sleeps.append(dt)
        self.t += max(dt, 0.0)

    def work(self, dt: float) -> None:
        self.t += dt


def key(k: int, down: bool = True) -> pygame.event.Event:
    return pygame.event.Event(KD if down else KU, key=k)


def axis(value: float, ax: int = 0) -> pygame.event.Event:
    return pygame.event.Event(pygame.JOYAXISMOTION, instance_id=0, axis=ax, value=value)


# -- pacing and latency -----------------------------------------------------------------------
def test_pacer_holds_the_rate_and_counts_missed_deadlines_and_slips():
    clk = FakeClock()
    polls: list[float] = []
    p = Pacer(0.01, clock=clk, sleep=clk.sleep, poll=polls.append, spin=0.0, max_lag=0.05)
    work = {3: 0.015, 7: 0.008, 10: 0.2}  # frame -> seconds of work
    starts = []
    for k in range(15):
        starts.append(p.wait())
        clk.work(work.get(k, 0.002))
        p.done()
    s = p.stats()
    assert s.frames == 15
    # frame 3 ran 15 ms > 10 ms: missed; frame 4 started late (catch-up), frame 5 on time again
    assert starts[3] == pytest.approx(100.03)
    assert starts[4] == pytest.approx(100.045) and starts[5] == pytest.approx(100.05)
    # frame 10 stalled 200 ms > max_lag: missed, then the schedule re-anchors (a slip)
    assert s.missed_deadlines == 2 and s.slips == 1 and s.overruns == 2
    assert starts[11] == pytest.approx(starts[10] + 0.2)
    assert np.allclose(np.diff(starts[12:]), 0.01)
    assert s.work_max == pytest.approx(0.2) and s.period_nominal == 0.01
    # the input queue is pumped while waiting, at most every poll_interval
    assert polls and all(d <= 1e-3 + 1e-12 for d in clk.sleeps)


def test_pacer_on_time_has_exact_period_and_no_misses():
    clk = FakeClock()
    p = Pacer(0.01, clock=clk, sleep=clk.sleep, spin=0.0)
    for _ in range(200):
        p.wait()
        clk.work(0.004)
        assert p.done()
    s = p.stats()
    assert s.missed_deadlines == 0 and s.slips == 0
    assert s.period_mean == pytest.approx(0.01) and s.period_p99 == pytest.approx(0.01)
    assert s.work_p99 == pytest.approx(0.004) and s.lateness_max == pytest.approx(0.0)


def test_unpaced_pacer_never_waits_and_counts_frames_over_a_period():
    clk = FakeClock()
    polls: list[float] = []
    p = Pacer(0.01, clock=clk, sleep=clk.sleep, poll=polls.append, spin=0.0, paced=False)
    starts = []
    for k in range(6):
        starts.append(p.wait())
        clk.work(0.015 if k == 2 else 0.002)
        p.done()
    s = p.stats()
    assert clk.sleeps == [] and len(polls) == 6  # one pump per frame, no waiting
    assert np.allclose(np.diff(starts), [0.002, 0.002, 0.015, 0.002, 0.002])
    assert s.missed_deadlines == 1 and s.overruns == 1 and s.slips == 0
    assert s.lateness_max == 0.0


def test_pacer_rejects_bad_options():
    with pytest.raises(ValueError, match="period"):
        Pacer(0.0)
    with pytest.raises(ValueError, match="max_lag"):
        Pacer(0.01, max_lag=0.001)


def test_latency_meter():
    m = LatencyMeter(0.01)
    m.record([1.000, 1.004], 1.010, 1.0104)
    m.record([1.0095], 1.0205, 1.021)
    s = m.summary()
    assert s["events"] == 3 and s["over_one_step"] == 1
    assert s["to_step_start_max"] == pytest.approx(0.011)
    assert s["to_step_end_mean"] == pytest.approx(np.mean([0.0104, 0.0064, 0.0115]))


# -- input mapping ----------------------------------------------------------------------------
def test_keyboard_rate_mapping_and_stamps():
    c = SteeringControls(ControlOptions(input="keyboard", action_scale=2.0, key_rate=0.5))
    assert c.action(0.0)[0][0] == 0.0
    assert c.handle(key(pygame.K_LEFT), 1.0)
    a, stamps = c.action(0.3)
    assert a.dtype == np.float32 and a.shape == (1,)
    assert a[0] == pytest.approx(0.25) and stamps == [1.0]
    assert c.action(0.3)[1] == []  # a stamp is handed back once
    c.handle(key(pygame.K_RIGHT), 2.0)
    assert c.action(0.0)[0][0] == 0.0  # both held
    c.handle(key(pygame.K_LEFT, False), 3.0)
    c.handle(key(pygame.K_LSHIFT), 3.5)
    assert c.action(0.0)[0][0] == pytest.approx(-math.radians(60) / 2.0)
    c.handle(key(pygame.K_RIGHT, False), 4.0)
    assert c.action(0.0)[0][0] == 0.0
    # joystick events do not steer a keyboard session
    assert not c.handle(axis(0.7), 5.0)


def test_joystick_servo_and_torque_mapping():
    o = ControlOptions(input="joystick", action_scale=2 * math.pi, axis_range=math.radians(450))
    c = SteeringControls(o)
    c.handle(axis(0.001), 1.0)  # right
    target = -0.001 * math.radians(450)
    assert c.target_angle() == pytest.approx(target)
    theta = 0.002
    a, stamps = c.action(theta)
    assert a[0] == pytest.approx((target - theta) / 0.01 / (2 * math.pi), rel=1e-6)
    assert stamps == [1.0]
    c.handle(axis(0.1), 1.5)  # 45 deg in one step is beyond the 360 deg/s rate: saturates
    assert c.action(theta)[0][0] == -1.0
    assert not c.handle(axis(0.9, ax=1), 2.0)  # another axis
    # dead zone and inversion
    c2 = SteeringControls(ControlOptions(input="joystick", deadzone=0.1, invert_axis=True))
    c2.handle(axis(0.05), 0.0)
    assert c2.target_angle() == 0.0
    c2.handle(axis(0.55), 0.0)
    assert c2.target_angle() == pytest.approx(0.5 * math.radians(450))
    # torque mode
    c3 = SteeringControls(
        ControlOptions(input="joystick", action_mode="torque", action_scale=8.0, axis_torque=6.0)
    )
    c3.handle(axis(-0.5), 0.0)
    assert c3.action(0.0)[0][0] == pytest.approx(3.0 / 8.0)
    c4 = SteeringControls(ControlOptions(action_mode="torque", action_scale=8.0, key_torque=2.0))
    c4.handle(key(pygame.K_RIGHT), 0.0)
    assert c4.action(0.0)[0][0] == pytest.approx(-0.25)
    with pytest.raises(ValueError, match="servo_gain"):
        ControlOptions(servo_gain=0.0)


@pytest.fixture(scope="module")
def pg():
    pygame.display.init()
    pygame.font.init()
    pygame.display.set_mode((640, 400))
    yield pygame
    pygame.display.quit()


def _env(**over):
    return LaneKeepEnv(privileged_info=True, action_scale=2 * math.pi, **over)


def test_joystick_reaches_the_plant_within_one_control_step(pg):
    """An axis event polled before step k sets the steering-wheel angle at the end of step k."""
    env = _env()
    clk = FakeClock()
    controls = SteeringControls(ControlOptions(input="joystick", action_scale=2 * math.pi))
    script = {10: 0.004, 40: -0.003, 41: -0.001}  # within the rate limit

    def collect(k, info):
        if k in script:
            return [(axis(script[k]), clk())]
        return []

    pacer = Pacer(0.01, clock=clk, sleep=clk.sleep, spin=0.0)
    ep = drive_episode(env, 3, 0.6, controls, pacer, collect)
    sw = ep.rollout["delta_sw"]
    for k, v in script.items():
        assert sw[k] == pytest.approx(-v * math.radians(450), abs=1e-6)
    assert sw[9] == pytest.approx(0.0, abs=1e-9)
    assert ep.latency["events"] == 3 and ep.latency["to_step_start_max"] == 0.0
    assert ep.timing.missed_deadlines == 0 and ep.ended == "completed"


def test_recorder_matches_the_campaign_rollout(pg):
    """With no input the real-time loop records exactly what aerohandling.drivers.rollout
    records."""
    env = _env(configuration="combi_lamp_vg", road_class="A")
    clk = FakeClock()
    controls = SteeringControls(ControlOptions())
    pacer = Pacer(0.01, clock=clk, sleep=clk.sleep, spin=0.0)
    ep = drive_episode(env, 11, 1.5, controls, pacer, lambda k, t: [])
    ref = rollout(OpenLoopDriver(), 11, 1.5, configuration="combi_lamp_vg", road_class="A")
    assert set(ep.rollout.signals) == set(CHANNELS)
    for ch in CHANNELS:
        np.testing.assert_array_equal(ep.rollout[ch], ref[ch], err_msg=ch)


# -- sessions and schedules ---------------------------------------------------------------------
def _spec(**over) -> SessionSpec:
    base = {
        "name": "t_ab",
        "seed": 7,
        "configurations": ["baseline", "combi_lamp_vg"],
        "repetitions": 2,
        "duration": 1.2,
        "env": {"lateral_aero": False},
    }
    return SessionSpec.model_validate({**base, **over})


def test_shipped_session_file_is_valid_and_balanced():
    spec = load_session("ab_vg")
    assert spec.configurations == ["baseline", "combi_lamp_vg"] and spec.blind
    assert spec.attributes == FOUR
    assert is_balanced(make_schedule(spec))


def test_williams_square_is_balanced_for_position_and_carry_over():
    for n in (2, 3, 4, 5):
        rows = williams_square(n)
        assert len(rows) == (n if n % 2 == 0 else 2 * n)
        for r in rows:
            assert sorted(r) == list(range(n))
        per_pos = [[sum(r[p] == t for r in rows) for t in range(n)] for p in range(n)]
        assert len({c for row in per_pos for c in row}) == 1
        follows = {}
        for r in rows:
            for a, b in pairwise(r):
                follows[(a, b)] = follows.get((a, b), 0) + 1
        assert len(follows) == n * (n - 1) and len(set(follows.values())) == 1


def test_schedule_is_counterbalanced_paired_and_reproducible():
    spec = _spec(repetitions=4)
    t1, t2 = make_schedule(spec), make_schedule(spec)
    assert t1 == t2
    assert make_schedule(spec, seed=8) != t1
    assert is_balanced(t1) and balance(t1) == {"baseline": [2, 2], "combi_lamp_vg": [2, 2]}
    for b in range(4):
        block = [t for t in t1 if t.block == b]
        assert sorted(t.configuration for t in block) == ["baseline", "combi_lamp_vg"]
        assert len({t.seed for t in block}) == 1  # common random numbers within a block
    assert len({t.seed for t in t1}) == 4
    assert len({t.label for t in t1}) == 8  # a fresh code per run
    orders = ["".join(t.configuration[0] for t in t1 if t.block == b) for b in range(4)]
    assert sorted(orders) == ["bc", "bc", "cb", "cb"]
    three = _spec(configurations=["baseline", "combi_lamp_vg", "roof_side_spoiler"],
                  repetitions=6)  # fmt: skip
    assert is_balanced(make_schedule(three))
    assert not is_balanced(make_schedule(_spec(repetitions=1)))
    seeds = make_schedule(_spec(seeds=[5, 9]))
    assert [t.seed for t in seeds] == [5, 5, 9, 9]
    unpaired = make_schedule(_spec(paired_seeds=False))
    assert len({t.seed for t in unpaired}) == 4


def test_labels_never_reveal_the_configuration():
    names = set(CONFIGURATIONS) | {"vg", "spoiler", "base", "lamp", "ref"}
    first_label: dict[str, set[str]] = {"baseline": set(), "combi_lamp_vg": set()}
    first_cfg = set()
    for seed in range(60):
        for labels in ("per_run", "per_configuration"):
            trials = make_schedule(_spec(seed=seed, labels=labels))
            for t in trials:
                assert not any(n in t.label.lower() for n in names)
                assert t.label.isdigit() if labels == "per_run" else t.label in ("A", "B")
            if labels == "per_configuration":
                first_label[trials[0].configuration].add(trials[0].label)
                by = {}
                for t in trials:
                    by.setdefault(t.configuration, set()).add(t.label)
                assert all(len(v) == 1 for v in by.values())  # one letter per configuration
                assert by["baseline"] != by["combi_lamp_vg"]
            first_cfg.add(trials[0].configuration)
    # the letter of a configuration and the order are independent of which one it is
    assert first_label["baseline"] == {"A", "B"} and first_label["combi_lamp_vg"] == {"A", "B"}
    assert first_cfg == {"baseline", "combi_lamp_vg"}


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"configurations": ["baseline", "wing"]}, "unknown configuration"),
        ({"reference": "combined_spoiler"}, "reference"),
        ({"env": {"configuration": "baseline"}}, "set by the session"),
        ({"env": {"wobble": 1}}, "unknown env option"),
        ({"env": {"speed_kmh": 5.0}}, "speed_kmh"),
        ({"seeds": [1, 2, 3]}, "one per repetition"),
        ({"attributes": ["comfort"]}, "unknown attribute"),
        ({"scenario": "weave"}, "driven one"),
        ({"candidates": {"linearity": ["wobble"]}}, "unknown metric"),
    ],
)
def test_session_spec_errors_name_the_problem(over, message):
    with pytest.raises(ValueError, match=message):
        _spec(**over)


def test_bad_session_file_names_the_field(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("name: x\nconfigurations: [baseline]\nrepetitions: 0\n")
    with pytest.raises(ConfigError, match="repetitions"):
        load_session(p)


# -- the rating form ----------------------------------------------------------------------------
def test_rating_form_keys_and_mouse():
    form = RatingForm(FOUR, (1024, 640))
    assert not form.handle(key(pygame.K_RETURN))  # nothing rated yet
    for k in (pygame.K_7, pygame.K_0, pygame.K_3):
        form.handle(key(k))
    assert form.values == dict(zip(FOUR, [7, 10, 3, None], strict=True))
    assert form.selected == 3
    form.handle(key(pygame.K_RIGHT))  # an unrated attribute starts at 5
    assert form.values["linearity"] == 5
    form.handle(key(pygame.K_RIGHT))
    assert form.values["linearity"] == 6
    form.handle(key(pygame.K_UP))
    form.handle(key(pygame.K_BACKSPACE))
    assert form.values["yaw_response"] is None and not form.complete
    click = form.box_rect(2, 9).center
    form.handle(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=click))
    assert form.values["yaw_response"] == 9 and form.complete
    submit = pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=form.submit_rect().center)
    assert form.handle(submit)
    assert form.result() == {"straight_line_stability": 7.0, "steering_effort": 10.0,
                             "yaw_response": 9.0, "linearity": 6.0}  # fmt: skip


# -- scripted sessions end to end ---------------------------------------------------------------
class Script:
    """A scripted driver: starts each run, steers by keys or the joystick, rates by keys or the
    mouse, and records everything the window showed."""

    def __init__(self, abort_at=None, abort_rating=None, joystick=False):
        self.abort_at = abort_at  # (trial, step)
        self.abort_rating = abort_rating  # trial
        self.joystick = joystick
        self.texts: set[str] = set()
        self.captions: set[str] = set()
        self.rated: dict[int, dict[str, int]] = {}
        self.labels: dict[int, str] = {}

    def ratings_for(self, trial: int) -> list[int]:
        return [(trial * 3 + i) % 10 + 1 for i in range(4)]

    def __call__(self, screen, ctx):
        app = ctx.get("app")
        if app is not None:
            self.texts |= app.painter.log
            self.captions.add(app.caption())
        if screen == "ready":
            self.labels[ctx["trial"]] = ctx["label"]
            return ([axis(0.0005)] if self.joystick else []) + [key(pygame.K_SPACE)]
        if screen == "drive":
            tr, k = ctx["trial"], ctx["step"]
            if self.abort_at == (tr, k):
                return [key(pygame.K_ESCAPE)]
            if self.joystick:
                return [axis(0.01 * math.sin(0.2 * k + tr))] if k % 5 == 0 else []
            seq = {10: key(pygame.K_LEFT), 30: key(pygame.K_LEFT, False),
                   50: key(pygame.K_RIGHT), 90: key(pygame.K_RIGHT, False)}  # fmt: skip
            return [seq[k]] if k in seq else []
        if screen == "rating":
            tr = ctx["trial"]
            if self.abort_rating == tr:
                return [pygame.event.Event(pygame.QUIT)]
            form = ctx["form"]
            vals = self.ratings_for(tr)
            self.rated[tr] = dict(zip(form.attributes, vals, strict=True))
            if tr % 2:  # by mouse
                evs = [pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1,
                                          pos=form.box_rect(i, v).center)
                       for i, v in enumerate(vals)]  # fmt: skip
                return evs + [pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1,
                                                 pos=form.submit_rect().center)]  # fmt: skip
            digits = [pygame.K_0 if v == 10 else getattr(pygame, f"K_{v}") for v in vals]
            return [key(d) for d in digits] + [key(pygame.K_RETURN)]
        return [key(pygame.K_SPACE)]


def _run(spec, out, script, rater="tester", **kw):
    clk = FakeClock()
    lines: list[str] = []
    opts = DriveOptions(headless=True, spin_s=0.0, size=(800, 500), **kw)
    res = run_session(spec, out, rater, options=opts, injector=script, clock=clk,
                      sleep=clk.sleep, log=lines.append)  # fmt: skip
    return res, lines


def test_scripted_session_stores_runs_ratings_and_metrics(tmp_path):
    spec = _spec()
    script = Script()
    res, lines = _run(spec, tmp_path, script)
    assert not res.interrupted and res.balanced
    assert len(res.run_ids) == 4 and res.rated == [0, 1, 2, 3]
    with ResultStore(tmp_path / "results.sqlite") as store:
        runs = {r["run_id"]: r for r in store.runs("t_ab")}
        assert len(runs) == 4
        ratings = store.rating_rows()
        metric_rows = store.metric_rows("t_ab")
    assert len(ratings) == 16 and {r["rater"] for r in ratings} == {"tester"}
    assert len(metric_rows) == 4 * len(ANY_METRICS)
    by_run = {}
    for r in ratings:
        by_run.setdefault(r["run_id"], {})[r["attribute"]] = r["rating"]
    for t in res.trials:
        rid = res.run_ids[t.index]
        run = runs[rid]
        extra = json.loads(run["extra"])
        assert run["configuration"] == t.configuration and run["seed"] == t.seed
        assert run["driver"] == "human:tester" and run["status"] == "done"
        assert extra["label"] == t.label == script.labels[t.index]
        assert extra["block"] == t.block and extra["input"] == "keyboard"
        assert extra["timing"]["frames"] == 120 and extra["timing"]["missed_deadlines"] == 0
        assert extra["latency"]["events"] == 4
        assert by_run[rid] == {a: float(v) for a, v in script.rated[t.index].items()}
    torque = [m["value"] for m in metric_rows if m["metric"] == "steering_torque_rms"]
    assert all(v is not None and v > 0 for v in torque)
    # blind: nothing shown or printed names a configuration; the labels were shown
    shown = " ".join(script.texts | script.captions | set(lines)).lower()
    for name in CONFIGURATIONS:
        assert name not in shown
    assert all(f"Car {t.label}" in script.texts for t in res.trials)
    # the same command again resumes: nothing left to drive
    again, _ = _run(spec, tmp_path, Script())
    assert again.resumed == [0, 1, 2, 3] and not again.run_ids
    # the report: ratings beside the metrics, paired statistics, correlations
    assert main(["evaluate", "--ratings", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "ratings.json").read_text())
    (s,) = doc["sessions"]
    assert s["session"] == "t_ab" and s["reference"] == "baseline" and s["rated_runs"] == 4
    assert {p["attribute"] for p in s["paired_ratings"]} == set(FOUR)
    assert all(p["n_pairs"] == 2 for p in s["paired_ratings"])
    assert {c["metric"] for c in s["correlations"] if c["attribute"] == "steering_effort"} >= {
        "steering_torque_rms", "steering_work"}  # fmt: skip
    assert (tmp_path / "ratings.html").read_text().startswith("<!doctype html>")


def test_interrupted_session_keeps_every_completed_run_and_resumes(tmp_path):
    spec = _spec()
    res, _ = _run(spec, tmp_path, Script(abort_at=(2, 50), joystick=True), input="joystick")
    assert res.interrupted and sorted(res.run_ids) == [0, 1] and res.rated == [0, 1]
    with ResultStore(tmp_path / "results.sqlite") as store:
        assert len(store.runs("t_ab")) == 2 and len(store.rating_rows()) == 8
        for r in store.runs("t_ab"):
            extra = json.loads(r["extra"])
            assert extra["input"] == "joystick"
            # the 24 axis moves of the run, each used by the next plant step (the ready
            # screen's axis event is not counted)
            assert extra["latency"]["events"] == 24
            assert extra["latency"]["to_step_start_max"] == 0.0
    # resume: only the last two runs are driven; then abort in the last rating form
    res2, _ = _run(spec, tmp_path, Script(abort_rating=3, joystick=True), input="joystick")
    assert res2.resumed == [0, 1] and sorted(res2.run_ids) == [2, 3] and res2.rated == [2]
    assert res2.interrupted
    with ResultStore(tmp_path / "results.sqlite") as store:
        assert len(store.runs("t_ab")) == 4  # the unrated run is kept
        assert len(store.rating_rows()) == 12
    summary = ratings_summary(ResultStore(tmp_path / "results.sqlite"))
    assert summary["unrated_human_runs"] == 1 and summary["sessions"][0]["rated_runs"] == 3


class EscapeScript(Script):
    """Escape (the key, not the window closing) on trial ``rating``'s form or ``drive`` =
    (trial, step) while driving."""

    def __init__(self, rating=None, drive=None):
        super().__init__(abort_at=drive)
        self.escape_rating = rating

    def __call__(self, screen, ctx):
        if screen == "rating" and ctx["trial"] == self.escape_rating:
            return [key(pygame.K_ESCAPE)]
        return super().__call__(screen, ctx)


def test_escape_on_the_rating_form_keeps_the_run_and_says_so(tmp_path, capsys):
    spec = _spec()
    res, _ = _run(spec, tmp_path, EscapeScript(rating=1))
    assert res.interrupted and res.interrupted_on == "rating" and res.interrupted_trial == 1
    assert sorted(res.run_ids) == [0, 1] and res.rated == [0] and res.unrated == [1]
    msg = res.interruption()
    t = res.trials[1]
    assert f"rating form of run 2 of 4 (Car {t.label})" in msg
    assert "the run is stored, its ratings are not" in msg and "discarded" not in msg
    assert "the 2 runs left" in msg
    # the store says the same: the run is there, without a rating row
    with ResultStore(tmp_path / "results.sqlite") as store:
        runs = {r["run_id"]: r for r in store.runs("t_ab")}
        rated = {r["run_id"] for r in store.rating_rows()}
    assert res.run_ids[1] in runs and res.run_ids[1] not in rated
    assert runs[res.run_ids[1]]["seed"] == t.seed and res.run_ids[0] in rated
    # Escape while driving: that run is not stored, and the message says so
    res2, _ = _run(spec, tmp_path, EscapeScript(drive=(3, 40)))
    assert res2.resumed == [0, 1] and sorted(res2.run_ids) == [2]
    assert res2.interrupted_on == "drive" and res2.interrupted_at == pytest.approx(0.39)
    msg2 = res2.interruption()
    assert "0.4 s into it: that run was discarded (not stored)" in msg2
    assert "run 4 of 4" in msg2 and "the 1 run left" in msg2
    with ResultStore(tmp_path / "results.sqlite") as store:
        assert len(store.runs("t_ab")) == 3


def test_store_stays_readable_after_an_interruption(tmp_path):
    _run(_spec(repetitions=1), tmp_path, Script(abort_at=(1, 5)))
    con = sqlite3.connect(tmp_path / "results.sqlite")
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1


# -- the ratings report on a known store --------------------------------------------------------
def test_ratings_report_pairs_and_correlates(tmp_path):
    """Synthetic runs where the VG lowers yaw-rate rms and the driver rates stability higher:
    the paired rating difference is positive and the correlation has the expected sign."""
    rng = np.random.default_rng(1)
    with ResultStore(tmp_path / "results.sqlite") as store:
        for block in range(8):
            level = rng.uniform(0.01, 0.02)  # this block's disturbance
            for cfg, scale, bonus in (("baseline", 1.0, 0), ("combi_lamp_vg", 0.8, 2)):
                yaw = level * scale
                key_ = RunKey("syn", cfg, "human:a", "straight", 100 + block, "v")
                metrics = {"yaw_rate_rms": (yaw, "rad/s"), "sdlp": (0.1, "m")}
                extra = {"block": block, "reference": "baseline", "driver_type": "human"}
                rid = store.write_run(RunResult(key_, metrics, False, 100, 1.0, extra))
                rating = float(np.clip(round(14 - 500 * yaw) + bonus // 2, 1, 10))
                store.write_ratings(rid, {"straight_line_stability": rating}, "a")
        summary = ratings_summary(store, n_resamples=500)
    (s,) = summary["sessions"]
    (p,) = s["paired_ratings"]
    assert p["configuration"] == "combi_lamp_vg" and p["n_pairs"] == 8
    assert p["mean_difference"] > 0 and p["verdict"] == "improved"
    (ag,) = s["agreement"]
    assert ag["primary_metric"] == "yaw_rate_rms" and ag["metric_verdict"] == "improved"
    assert ag["agree"] is True
    c = next(c for c in s["correlations"] if c["metric"] == "yaw_rate_rms")
    assert c["expected_sign"] == -1 and c["rho"] < -0.7 and c["agreement"] == "agrees"
    m = next(m for m in s["metrics"] if m["metric"] == "yaw_rate_rms" and "verdict" in m)
    assert m["relative_change"] == pytest.approx(-0.2) and m["verdict"] == "improved"
    text = ratings_text(summary)
    assert "straight_line_stability" in text and "yaw_rate_rms" in text


def test_cli_errors(tmp_path, capsys):
    assert main(["evaluate", "--ratings", "--out", str(tmp_path / "none")]) == 2
    assert "no results store" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nconfigurations: [big_wing]\n")
    assert main(["drive", "--session", str(bad)]) == 2
    assert "big_wing" in capsys.readouterr().err


def test_free_drive_from_the_cli(tmp_path, capsys):
    """The CLI's free drive, driven by a script (the real path, unpaced, no window)."""
    script = tmp_path / "tap.yaml"
    script.write_text(
        "runs:\n  - steer: [{t: 0.2, press: left}, {t: 0.3, release: left}]\n"
        "    ratings: [6, 7, 8, 9]\n"
    )
    argv = ["drive", "--out", str(tmp_path), "--configuration", "combi_lamp_vg", "--duration",
            "1", "--seed", "5", "--rate", "--env-option", "lateral_aero=false", "--script",
            str(script)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "free drive: combi_lamp_vg" in out and "1 of 1 runs in the store" in out
    with ResultStore(tmp_path / "results.sqlite") as store:
        (run,) = store.runs("free_drive")
        assert run["configuration"] == "combi_lamp_vg" and run["seed"] == 5
        assert run["driver"] == "script:tap"
        assert json.loads(run["extra"])["label"] == "combi_lamp_vg"  # not blind
        assert sorted(r["rating"] for r in store.rating_rows()) == [6.0, 7.0, 8.0, 9.0]


def test_viewer_draws_every_driven_scenario(pg):
    from aerohandling.envs.viewer import DriverView, Hud

    surf = pygame.Surface((800, 500))
    view = DriverView((800, 500))
    for scenario in ("straight", "oval", "lane_change", "crosswind_gust"):
        env = LaneKeepEnv(privileged_info=True, scenario=scenario, lateral_aero=False)
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.array([0.1], np.float32))
        hud = Hud(label="Car 123", progress="run 1 of 2", duration=60, speed_kmh=120,
                  torque=12.0, lane_departure=True, target_angle=0.1)  # fmt: skip
        view.draw(surf, env.core, hud)
    assert "Car 123" in view.painter.log and any("N m" in t for t in view.painter.log)
    # the scene changed the pixels: sky above, road below
    assert surf.get_at((400, 10))[:3] != surf.get_at((400, 420))[:3]
