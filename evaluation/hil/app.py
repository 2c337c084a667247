"""The ``aerohandling drive`` window and sessions: ready screen, real-time run, rating form.

:func:`run_session` drives a :class:`~aerohandling.evaluation.hil.session.SessionSpec` run by run::

    for each run of the schedule not yet in the store (resume):
        reset the run's env (its configuration, the block's seed)
        ready screen     "Car 417 - run 2 of 4", press Space / a wheel button / click
        drive            aerohandling.evaluation.hil.loop.drive_episode, in real time
        trace            the run's record, OUT/traces/drive/... .npz (every channel, float64)
        store            the run and its objective metrics (aerohandling.evaluation.metrics),
                         one transaction
        rating form      the session's attributes, SAE J1441 1-10 (if the session rates)
        store            the ratings (ResultStore.write_ratings, rater = --rater)

Store key: campaign = the session's name, driver = ``human:<rater>`` (``script:<rater>`` for a
scripted session), scenario = the session's scenario, seed = the run's env seed, so a session
run again with the same seed and rater resumes where it stopped. The run's ``extra`` JSON
holds the blinding (label, block, position, session seed), the input device, the loop timing,
the input latency and the trace file with the SHA-256 of its channels. The window, the HUD
and the console show the label only, never the configuration (unless ``blind: false``).

An interruption (Escape, the window closed, Ctrl-C) ends the session; what it cost depends on
where it came (:meth:`SessionResult.interruption` says it): on a ready screen nothing; while
driving, that run (it is not stored); on the rating form, only that run's ratings (the run
was stored before the form opened and stays stored, unrated). Every other completed run is
already committed. ``injector(screen, context) -> [pygame events]`` scripts a session (tests,
benchmarks, ``drive --script``): its events are posted to pygame's queue before each poll, so
they take the same path as a real device's.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal
from urllib.parse import quote

import numpy as np

from aerohandling.core.files import atomic_write
from aerohandling.drivers.rollout import CHANNELS
from aerohandling.evaluation.campaign import code_version
from aerohandling.evaluation.metrics import METRICS, compute_metrics
from aerohandling.evaluation.store import ResultStore, RunKey, RunResult, out_dir_lock

from .loop import Aborted, Episode, drive_episode
from .session import SessionSpec, Trial, is_balanced, make_schedule

CAPTION = "aerohandling drive"
READY_MESSAGE = "Press Space, a wheel button or click to start\nEsc ends the session"
DEFAULT_OUT = Path("results") / "default"
Injector = Callable[[str, dict[str, Any]], list[Any]]


@dataclass(frozen=True)
class DriveOptions:
    """Window and input device options (``aerohandling drive --help``)."""

    size: tuple[int, int] = (1024, 640)
    fullscreen: bool = False
    headless: bool = False  # SDL_VIDEODRIVER=dummy: no window (tests, benchmarks)
    input: Literal["auto", "keyboard", "joystick"] = "auto"
    joystick: int = 0  # device index
    axis: int = 0
    axis_range_deg: float = 450.0  # full axis deflection = this steering-wheel angle
    invert_axis: bool = False
    deadzone: float = 0.0
    key_rate_deg_s: float = 20.0
    axis_torque: float = 6.0  # N m at full deflection (torque mode)
    key_torque: float = 2.5  # N m (torque mode)
    draw_hz: float = 50.0  # display refresh (the plant runs at its own rate)
    draw: bool = True  # draw the driving view (False: a headless script, nobody watches)
    top_view: bool = True
    fov_deg: float = 55.0
    menu_hz: float = 30.0
    spin_s: float = 5e-4  # busy-wait before each release (0 with a simulated clock)
    realtime: bool = True  # pace the loop at the env's rate; False: as fast as it runs (scripts)
    devices: bool = True  # read real devices; False: only scripted events, and Esc / closing

    def __post_init__(self) -> None:
        from aerohandling.envs.viewer import check_size

        check_size(self.size)
        if not 0.0 <= self.deadzone < 1.0:
            raise ValueError(f"--deadzone must be within [0, 1) of the axis, got {self.deadzone}")


@dataclass
class SessionResult:
    """What a session did: trials in order, run ids by trial index, and the figures."""

    spec: SessionSpec
    seed: int
    trials: list[Trial]
    run_ids: dict[int, int] = field(default_factory=dict)
    resumed: list[int] = field(default_factory=list)
    rated: list[int] = field(default_factory=list)
    interrupted: bool = False
    # where the interruption came: "ready", "drive", "stored" (between the store write and
    # the form), "rating" or "message" (the closing screen), the trial it came in and, while
    # driving, how far into the run (s)
    interrupted_on: str | None = None
    interrupted_trial: int | None = None
    interrupted_at: float | None = None
    episodes: dict[int, Episode] = field(default_factory=dict)
    store_path: Path | None = None
    balanced: bool = True

    @property
    def completed(self) -> int:
        return len(self.run_ids) + len(self.resumed)

    @property
    def unrated(self) -> list[int]:
        """Trials driven and stored now whose rating form was not submitted."""
        if not self.spec.rate:
            return []
        return [i for i in self.run_ids if i not in self.rated]

    def interruption(self) -> str | None:
        """What an interruption cost, in words (None when the session ran to its end)."""
        if not self.interrupted:
            return None
        left = len(self.trials) - self.completed
        resume = (
            f"rerun the same command to drive the {left} run{'s' * (left != 1)} left"
            if left
            else "nothing is left to drive"
        )
        where = self.interrupted_on
        if where == "message" or self.interrupted_trial is None:
            return f"ended on the closing screen: every run is stored; {resume}"
        t = self.trials[self.interrupted_trial]
        run = f"run {t.index + 1} of {len(self.trials)} ({_shown(self.spec, t)})"
        if where == "ready":
            return f"ended on the ready screen of {run}: it was not started; {resume}"
        if where == "stored":
            return f"ended just after {run} was stored; {resume}"
        if where == "rating":
            return (
                f"ended on the rating form of {run}: the run is stored, its ratings are not "
                f"(it stays unrated); {resume}"
            )
        at = "" if self.interrupted_at is None else f" {self.interrupted_at:.1f} s into it"
        return f"ended while driving {run}{at}: that run was discarded (not stored); {resume}"


def _shown(spec: SessionSpec, t: Trial) -> str:
    """What the driver sees of a trial: its label (the configuration only when not blind)."""
    return f"Car {t.label}" if spec.blind else t.label


def run_metrics(signals: dict[str, np.ndarray], fs: float) -> tuple[dict, dict[str, str]]:
    """Every 'any'-scenario metric of one run, as the campaign runner computes them: a metric
    the record cannot support (e.g. no steering in its band) is NaN with its error noted."""
    metrics: dict[str, tuple[float, str]] = {}
    failed: dict[str, str] = {}
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        for name, spec in METRICS.items():
            if spec.scenario != "any":
                continue
            try:
                value = compute_metrics(signals, fs, [name])[name]
            except ValueError as err:
                value, failed[name] = float("nan"), str(err)
            metrics[name] = (value, spec.unit)
    return metrics, failed


class DriveApp:
    """The pygame window, its input queue and its screens."""

    def __init__(
        self,
        options: DriveOptions = DriveOptions(),
        injector: Injector | None = None,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if options.headless:
            os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        from aerohandling.envs.viewer import DriverView, TextPainter

        self.pg = pygame
        self.o = options
        self.injector = injector
        self.clock = clock
        self.sleep = sleep
        pygame.display.init()
        pygame.font.init()
        pygame.joystick.init()
        flags = pygame.FULLSCREEN if options.fullscreen else 0
        self.screen = pygame.display.set_mode(options.size, flags)
        self.size = self.screen.get_size()
        pygame.display.set_caption(CAPTION)
        pygame.event.set_blocked(pygame.MOUSEMOTION)
        self.painter = TextPainter()
        self.view = DriverView(
            self.size, fov_deg=options.fov_deg, top_view=options.top_view, painter=self.painter
        )
        self.joystick = None
        self.input = options.input
        wanted = self.input in ("auto", "joystick") and options.devices
        if wanted and pygame.joystick.get_count() > options.joystick:
            self.joystick = pygame.joystick.Joystick(options.joystick)
            self.joystick.init()
            self.input = "joystick"
        elif self.input == "joystick" and injector is None:
            raise ValueError(
                f"no joystick {options.joystick} found ({pygame.joystick.get_count()} connected); "
                "use --input keyboard"
            )
        elif self.input == "auto":
            self.input = "keyboard"
        self._buffer: list[tuple[Any, float]] = []

    # -- input --------------------------------------------------------------------------------
    def pump(self, now: float | None = None) -> None:
        """Move pygame's queue into the buffer, stamping each event when first seen."""
        events = self.pg.event.get()
        if events:
            stamp = self.clock()
            self._buffer.extend((e, float(getattr(e, "stamp", stamp))) for e in events)

    def collect(self, screen: str, context: dict[str, Any]) -> list[tuple[Any, float]]:
        """Post the injector's events (if any), pump, and hand over the buffered events."""
        if self.injector is not None:
            for ev in self.injector(screen, context):
                if not hasattr(ev, "stamp"):
                    ev = self.pg.event.Event(ev.type, {**ev.dict, "stamp": self.clock()})
                self.pg.event.post(ev)
        self.pump()
        out, self._buffer = self._buffer, []
        if not self.o.devices:  # a script's session: a person can only end it
            from .controls import is_abort

            out = [(e, s) for e, s in out if getattr(e, "scripted", False) or is_abort(e)]
        return out

    def axis_value(self) -> float | None:
        if self.joystick is None:
            return None
        return float(self.joystick.get_axis(self.o.axis))

    def caption(self) -> str:
        return self.pg.display.get_caption()[0]

    def close(self) -> None:
        self.pg.joystick.quit()
        self.pg.display.quit()

    # -- screens ------------------------------------------------------------------------------
    def _menu_wait(self) -> None:
        if self.o.realtime:
            self.sleep(1.0 / self.o.menu_hz)

    def ready(self, env, info: dict[str, Any], hud, controls, context: dict[str, Any]) -> None:
        """Show the start of the run until the driver starts it; Aborted on Escape."""
        from .controls import is_abort, is_start

        pg = self.pg
        hud.message = READY_MESSAGE
        while True:
            self.view.draw(self.screen, env.core, hud)
            pg.display.flip()
            for ev, stamp in self.collect("ready", context):
                if is_abort(ev):
                    raise Aborted("aborted by the driver")
                if is_start(ev):
                    hud.message = ""
                    controls.clear_stamps()
                    return
                controls.handle(ev, stamp)
            if controls.o.input == "joystick":
                hud.target_angle = controls.target_angle()
            self._menu_wait()

    def rate(self, attributes: list[str], title: str, context: dict[str, Any]) -> dict:
        """The rating form until submitted; Aborted on Escape."""
        from .controls import is_abort
        from .ratings import RatingForm

        form = RatingForm(attributes, self.size, title, self.painter)
        context = {**context, "form": form}
        while True:
            form.draw(self.screen)
            self.pg.display.flip()
            for ev, _ in self.collect("rating", context):
                if is_abort(ev):
                    raise Aborted("aborted by the driver")
                if form.handle(ev):
                    return form.result()
            self._menu_wait()

    def message(self, lines: list[str], context: dict[str, Any], timeout: float = 3.0) -> None:
        """A closing message until a key, a click or ``timeout`` seconds."""
        from aerohandling.envs.viewer import ui_scale

        from .controls import is_abort, is_start

        p, (w, h) = self.painter, self.size
        u = ui_scale(self.size)
        placed, y = [], 0
        for i, line in enumerate(lines):
            size = round((32 if i == 0 else 24) * u)
            for part in p.wrap(line, size, int(w - 80 * u)):
                placed.append(p.place(part, (w / 2, y), size, anchor="midtop"))
                y = placed[-1].rect.bottom + round(8 * u)
        shift = round(h / 2 - y / 2)
        for label in placed:
            label.rect.move_ip(0, shift)
        t_end = self.clock() + timeout
        while self.clock() < t_end:
            self.screen.fill((32, 36, 44))
            for label in placed:
                p.draw(self.screen, label)
            self.pg.display.flip()
            if any(is_start(e) or is_abort(e) for e, _ in self.collect("message", context)):
                return
            self._menu_wait()


def _controls(app: DriveApp, env) -> Any:
    from .controls import ControlOptions, SteeringControls

    o = app.o
    cfg = env.config
    instance = app.joystick.get_instance_id() if app.joystick is not None else None
    return SteeringControls(
        ControlOptions(
            input=app.input,
            action_mode=cfg.action_mode,
            action_scale=cfg.scale,
            dt=cfg.dt,
            key_rate=math.radians(o.key_rate_deg_s),
            key_rate_fast=3 * math.radians(o.key_rate_deg_s),
            key_torque=o.key_torque,
            axis=o.axis,
            instance_id=instance,
            axis_range=math.radians(o.axis_range_deg),
            axis_torque=o.axis_torque,
            invert_axis=o.invert_axis,
            deadzone=o.deadzone,
        )
    )


_ENVS: dict[str, Any] = {}
_ENV_CACHE_SIZE = 8


def _env(options: dict[str, Any]):
    """A LaneKeepEnv for ``options``, reused within the process (building one compiles and
    draws the aero model's tables, ~1-2 s; each run resets it with its seed, which fixes its
    whole state)."""
    from aerohandling.envs.lane_keep import LaneKeepEnv

    key = json.dumps(options, sort_keys=True, default=str)
    env = _ENVS.pop(key, None)
    if env is None:
        env = LaneKeepEnv(**options)
    _ENVS[key] = env
    while len(_ENVS) > _ENV_CACHE_SIZE:
        _ENVS.pop(next(iter(_ENVS)))
    return env


def trace_digest(signals: dict[str, np.ndarray]) -> str:
    """SHA-256 of a run's record: every channel of ``CHANNELS`` in order, as float64 bytes
    (equal digests: bit-identical records)."""
    h = hashlib.sha256()
    for name in CHANNELS:
        h.update(name.encode())
        h.update(np.ascontiguousarray(signals[name], dtype=np.float64).tobytes())
    return h.hexdigest()


def write_trace(
    out_dir: Path, session: str, driver: str, seed: int, trial: int, signals: dict[str, np.ndarray]
) -> dict[str, str]:
    """Write a run's record (every channel, float64) atomically to
    ``OUT/traces/drive/<session>/<kind>-<rater>_seed<S>_run<NNN>_<digest>.npz`` (the digest in the
    name: a rerun under another code version never overwrites a stored run's trace); returns
    ``extra.trace``: the file, relative to OUT, and :func:`trace_digest`."""
    arrays = {c: np.asarray(signals[c], dtype=np.float64) for c in CHANNELS}
    digest = trace_digest(arrays)
    who = "-".join(quote(part, safe="") for part in driver.split(":", 1))  # human-alice
    stem = f"{who}_seed{seed}_run{trial + 1:03d}_{digest[:12]}"
    name = f"traces/drive/{quote(session, safe='')}/{stem}.npz"
    atomic_write(out_dir / name, lambda fh: np.savez_compressed(fh, **arrays), binary=True)
    return {"file": name, "sha256": digest}


def session_env_options(spec: SessionSpec, configuration: str) -> dict[str, Any]:
    """The env options of a session run; a human's servo needs more rate than the models'
    1.5 rad/s, so angle_rate runs default to 2 pi rad/s per unit action."""
    opts = spec.env_options(configuration)
    if opts.get("action_mode", "angle_rate") == "angle_rate":
        opts.setdefault("action_scale", 2 * math.pi)
    return opts


def check_rater(rater: str) -> None:
    """ValueError naming ``--rater`` unless it is a non-empty name without spaces."""
    if not rater or any(c.isspace() for c in rater):
        raise ValueError(f"--rater must be a non-empty name without spaces, got {rater!r}")


def run_session(
    spec: SessionSpec,
    out: str | Path = DEFAULT_OUT,
    rater: str = "anonymous",
    seed: int | None = None,
    options: DriveOptions = DriveOptions(),
    injector: Injector | None = None,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
    log: Callable[[str], None] | None = None,
    driver: str = "human",
    extra: dict[str, Any] | None = None,
) -> SessionResult:
    """Drive ``spec`` (see the module docstring) into ``out/results.sqlite``; ``driver``: the
    kind in the store's driver (``human``; ``script`` for a scripted session, so a person's
    runs and a script's never resume each other) and ``extra.driver_type``; ``extra``: added
    to every run's ``extra``."""
    from aerohandling.envs.viewer import Hud
    from aerohandling.vehicle import plant as pl

    from .timing import Pacer

    check_rater(rater)
    kind = driver
    seed = spec.seed if seed is None else int(seed)
    trials = make_schedule(spec, seed)
    version = code_version()
    driver = f"{kind}:{rater}"
    out_dir = Path(out)
    result = SessionResult(spec, seed, trials, store_path=out_dir / "results.sqlite")
    result.balanced = is_balanced(trials)
    say = log or (lambda _msg: None)

    def key(t: Trial) -> RunKey:
        return RunKey(spec.name, t.configuration, driver, spec.scenario, t.seed, version)

    lock = contextlib.ExitStack()  # one writer per --out, as for `aerohandling evaluate`
    lock.enter_context(out_dir_lock(out_dir))
    try:
        store = ResultStore(out_dir / "results.sqlite")
    except BaseException:
        lock.close()
        raise
    app: DriveApp | None = None
    stage: tuple[str, int | None] = ("ready", None)
    try:
        done = store.done_keys(spec.name)
        todo = [t for t in trials if key(t).as_tuple() not in done]
        result.resumed = [t.index for t in trials if key(t).as_tuple() in done]
        if result.resumed:
            say(f"resuming: {len(result.resumed)} of {len(trials)} runs already in the store")
        if not todo:
            return result
        app = DriveApp(options, injector, clock, sleep)
        for t in todo:
            env = _env(session_env_options(spec, t.configuration))
            dt = env.config.dt
            draw_every = max(1, int(round(1.0 / (options.draw_hz * dt))))
            obs, info = env.reset(seed=t.seed)
            controls = _controls(app, env)
            controls.reset(app.axis_value())
            shown = _shown(spec, t)
            progress = f"run {t.index + 1} of {len(trials)}"
            hud = Hud(label=shown, progress=progress, duration=spec.duration,
                      speed_kmh=env.config.speed_kmh)  # fmt: skip
            ctx = {"trial": t.index, "label": t.label, "progress": progress, "app": app}
            stage = ("ready", t.index)
            app.ready(env, info, hud, controls, ctx)
            stage = ("drive", t.index)
            joystick = controls.o.input == "joystick"
            tol = env.config.lateral_tolerance

            def draw(k: int, info: dict[str, Any], env=env, hud=hud, controls=controls,
                     joystick=joystick, tol=tol) -> None:  # fmt: skip
                x, y = info["state"], info["outputs"]
                hud.time = float(info["time"])
                hud.torque = float(y[pl.O_TSW])
                hud.wheel_angle = float(x[pl.TSW])
                hud.target_angle = controls.target_angle() if joystick else None
                hud.lane_departure = abs(float(x[pl.Y])) > tol
                app.view.draw(app.screen, env.core, hud)
                app.pg.display.flip()

            def collect(k: int, info: dict[str, Any], ctx=ctx, dt=dt) -> list:
                # the script (tests, benchmarks) may read the state; the display never does
                return app.collect(
                    "drive",
                    {**ctx, "step": k, "dt": dt, "t": info["time"], "state": info["state"]},
                )

            pacer = Pacer(dt, clock=clock, sleep=sleep, poll=app.pump, spin=options.spin_s,
                          paced=options.realtime)  # fmt: skip
            t0 = time.perf_counter()
            ep = drive_episode(env, t.seed, spec.duration, controls, pacer, collect,
                               draw if options.draw else None, draw_every, spec.on_departure,
                               start=(obs, info))  # fmt: skip
            metrics, failed = run_metrics(ep.rollout.signals, ep.rollout.fs)
            trace = write_trace(out_dir, spec.name, driver, seed, t.index, ep.rollout.signals)
            run_extra: dict[str, Any] = {
                "session": spec.name,
                "session_seed": seed,
                "trial": t.index,
                "block": t.block,
                "position": t.position,
                "label": t.label,
                "blind": spec.blind,
                "reference": spec.reference,
                "rater": rater,
                "input": controls.o.input,
                "action_mode": env.config.action_mode,
                "driver_type": kind,
                "scenario_type": spec.scenario,
                "duration": spec.duration,
                "ended": ep.ended,
                "lane_departures": ep.departures,
                "time_out_of_lane_s": ep.time_out_of_lane,
                "timing": ep.timing.as_dict(),
                "latency": ep.latency,
                "candidates": {a: spec.candidate_metrics(a) for a in spec.attributes},
                "paced": options.realtime,
                "trace": trace,
                **spec.file_sources(t.configuration),  # files: path, name, sha256
                **(extra or {}),
            }
            if failed:
                run_extra["metric_errors"] = failed
            run_id = store.write_run(
                RunResult(
                    key(t),
                    metrics,
                    ep.terminated,
                    ep.rollout.steps,
                    time.perf_counter() - t0,
                    run_extra,
                )  # fmt: skip
            )
            stage = ("stored", t.index)
            result.run_ids[t.index] = run_id
            result.episodes[t.index] = ep
            tm = ep.timing
            if options.realtime:
                pace = f"{tm.missed_deadlines} missed deadlines"
            else:  # the deadlines mean nothing unpaced: say how fast it ran instead
                speed = dt / tm.period_mean if tm.period_mean > 0 else float("inf")
                pace = f"unpaced, {speed:.1f}x real time"
            say(
                f"{progress} ({shown}) stored: {ep.ended}, {tm.frames} steps, {pace}, "
                f"frame p99 {1e3 * tm.work_p99:.2f} ms"
            )
            if spec.rate:
                stage = ("rating", t.index)
                title = f"Rate {shown}  ({progress})"
                ratings = app.rate(spec.attributes, title, ctx)
                store.write_ratings(run_id, ratings, rater)
                result.rated.append(t.index)
        stage = ("message", None)
        done_line = "Your ratings are stored." if spec.rate else "The runs are stored."
        app.message(["Session complete - thank you.", done_line], {"app": app})
    except (Aborted, KeyboardInterrupt) as err:
        result.interrupted = True
        result.interrupted_on, result.interrupted_trial = stage
        result.interrupted_at = getattr(err, "at", None) if stage[0] == "drive" else None
    finally:
        if app is not None:
            app.close()
        store.close()
        lock.close()
    return result
