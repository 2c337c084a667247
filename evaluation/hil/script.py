"""Scripted drivers: declared inputs replayed through a real ``aerohandling drive`` session.

``aerohandling drive --script FILE`` drives a session without a person: a script file says
what the person would do (start each run, steer at given times, enter ratings or press
Escape), and :class:`ScriptedDriver` turns it into pygame events that go through the same
queue, the same loop and the same store writes as a keyboard's or a wheel's. It is a demo
(``--script demo``), a smoke test of a session file, and the way the tests drive sessions.

Script file (YAML, JSON being YAML too; ``configs/drive_scripts/*.yaml``, a bare name is
looked up there)::

    session: demo            # optional: the session it drives when --session is not given
    input: keyboard          # keyboard | joystick: the device the events stand for
    runs:                    # run i of the session replays runs[i mod len(runs)]
      - start: space         # the ready screen: space (start the run) | escape (end here)
        steer:               # inputs, t = s from the run's start, in time order
          - {t: 0.5, press: left}      # keyboard: press / release left, right, shift
          - {t: 0.8, release: left}
          - {t: 2.0, axis: -0.01}      # joystick: axis position -1..1 (+1 = right)
          - {t: 9.0, press: escape}    # ends the session while driving (run discarded)
        ratings: {straight_line_stability: 7, steering_effort: 6, yaw_response: 7, linearity: 8}
        enter: keys          # keys (digits, then Enter) | mouse (click the boxes, then Submit)

``ratings`` may also be a list in the session's attribute order, or ``escape`` (Escape on the
form: the run stays stored, without ratings); a session that rates needs it for every run
that reaches the form, one that does not must not have it.

Timing is in control steps, not in wall-clock time: an input at ``t`` is used by the first
plant step that starts at or after ``t`` (step ``k`` starts at ``(k - 1) dt``), whether the
loop is paced in real time or runs as fast as it can, so a script gives bit-identical records
either way.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from aerohandling.core.config import (
    ConfigError,
    config_path,
    is_yaml_path,
    read_yaml,
    resolve_path,
    validate_mapping,
)

from .session import SessionSpec

KEY_NAMES = {"left": "K_LEFT", "right": "K_RIGHT", "shift": "K_LSHIFT", "escape": "K_ESCAPE"}
_KEYS = (
    KEY_NAMES
    | {"space": "K_SPACE", "enter": "K_RETURN"}
    | {str(v): f"K_{v % 10}" for v in range(1, 11)}
)  # a rating of 10 is typed as 0
_STEER_KEYS = ("left", "right", "shift")


class Input(BaseModel):
    """One time-stamped input of a run: exactly one of ``press``, ``release``, ``axis``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    t: float = Field(ge=0.0, allow_inf_nan=False)  # s from the run's start
    press: Literal["left", "right", "shift", "escape"] | None = None
    release: Literal["left", "right", "shift"] | None = None
    axis: float | None = Field(None, ge=-1.0, le=1.0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _one(self) -> Input:
        given = [n for n in ("press", "release", "axis") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(
                f"an input is exactly one of press, release or axis, got {given or 'none'}"
            )
        return self

    @property
    def key(self) -> str | None:
        return self.press or self.release


class RunScript(BaseModel):
    """What the person does in one run: leave the ready screen, steer, rate."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start: Literal["space", "escape"] = "space"
    steer: list[Input] = Field(default_factory=list)
    ratings: dict[str, int] | list[int] | Literal["escape"] | None = None
    enter: Literal["keys", "mouse"] = "keys"

    @property
    def ends(self) -> bool:
        """True when the person ends the session in this run (Escape before the form)."""
        return self.start == "escape" or any(ev.press == "escape" for ev in self.steer)

    @field_validator("steer")
    @classmethod
    def _in_order(cls, v: list[Input]) -> list[Input]:
        for j in range(1, len(v)):
            if v[j].t < v[j - 1].t:
                raise ValueError(
                    f"inputs must be in time order: input {j} at t = {v[j].t:g} s comes after "
                    f"input {j - 1} at t = {v[j - 1].t:g} s"
                )
        return v

    @field_validator("ratings", mode="before")
    @classmethod
    def _ratings(cls, v: Any) -> Any:
        if v is None or v == "escape":
            return v
        if isinstance(v, dict):
            values = list(v.values())
        elif isinstance(v, list):
            values = v
        else:
            raise ValueError(
                "ratings are a mapping attribute: rating, a list of ratings in the session's "
                f"attribute order, or 'escape'; got {v!r}"
            )
        for x in values:
            if isinstance(x, bool) or not isinstance(x, int) or not 1 <= x <= 10:
                raise ValueError(f"a rating is a whole number 1-10 (SAE J1441), got {x!r}")
        return v


class DriveScript(BaseModel):
    """A validated script file (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str = ""
    session: str | None = None
    input: Literal["keyboard", "joystick"] = "keyboard"
    runs: list[RunScript] = Field(min_length=1)

    @model_validator(mode="after")
    def _device(self) -> DriveScript:
        for i, run in enumerate(self.runs):
            for j, ev in enumerate(run.steer):
                if self.input == "joystick" and ev.key in _STEER_KEYS:
                    raise ValueError(
                        f"runs.{i}.steer.{j}: a key input ({ev.key!r}) in a joystick script; "
                        "steer with axis, or set input: keyboard"
                    )
                if self.input == "keyboard" and ev.axis is not None:
                    raise ValueError(
                        f"runs.{i}.steer.{j}: an axis input in a keyboard script; steer with "
                        "press / release, or set input: joystick"
                    )
        return self

    def run(self, trial: int) -> RunScript:
        """The entry run ``trial`` (0-based) replays."""
        return self.runs[trial % len(self.runs)]

    def check(self, spec: SessionSpec, source: str = "script") -> None:
        """ConfigError (naming ``source``, each field and value) if the script does not fit
        ``spec``: inputs past the end of a run, ratings for a session that does not rate,
        missing or unknown attributes."""
        problems = []
        attrs = list(spec.attributes)
        for i, run in enumerate(self.runs):
            for j, ev in enumerate(run.steer):
                if ev.t >= spec.duration:
                    problems.append(
                        f"field 'runs.{i}.steer.{j}.t': at or after the end of the session's "
                        f"{spec.duration:g} s runs, so never used (got {ev.t!r})"
                    )
            where = f"field 'runs.{i}.ratings'"
            r = run.ratings
            if run.ends:  # the session ends in this run before its form
                continue
            if not spec.rate:
                if r is not None:
                    problems.append(
                        f"{where}: the session {spec.name!r} does not rate (rate: false); "
                        f"remove the ratings (got {r!r})"
                    )
            elif r is None:
                problems.append(
                    f"{where}: missing; the session {spec.name!r} rates {attrs}: give a rating "
                    "1-10 for each, or 'escape'"
                )
            elif isinstance(r, dict):
                missing = [a for a in attrs if a not in r]
                unknown = [a for a in r if a not in attrs]
                if missing or unknown:
                    problems.append(
                        f"{where}: the session {spec.name!r} rates {attrs}"
                        + (f"; missing {missing}" if missing else "")
                        + (f"; not rated in it: {unknown}" if unknown else "")
                    )
            elif isinstance(r, list) and len(r) != len(attrs):
                problems.append(
                    f"{where}: {len(r)} ratings for the session's {len(attrs)} attributes "
                    f"{attrs} (got {r!r})"
                )
        if problems:
            lines = [f"{source}: does not fit the session {spec.name!r}"]
            raise ConfigError("\n".join(lines + [f"  {p}" for p in problems]))


def script_path(path: str | Path) -> Path:
    """The file of ``path``; a bare name is looked up in ``configs/drive_scripts/``."""
    p = Path(path)
    if not p.exists() and p.suffix == "" and not p.parent.parts:
        p = config_path("drive_scripts", f"{p.name}.yaml")
    return p


def load_script(path: str | Path) -> DriveScript:
    """Load and validate a script file (ConfigError naming the file, field and value); a
    ``session`` given as a file is taken relative to the script's folder."""
    p = script_path(path)
    data = read_yaml(p)
    script = validate_mapping(data, DriveScript, str(p))
    if is_yaml_path(script.session):
        session = str(resolve_path(script.session, p.resolve().parent))
        script = script.model_copy(update={"session": session})
    return script


class ScriptedDriver:
    """The injector of :func:`aerohandling.evaluation.hil.app.run_session` for a script: per
    screen, the pygame events of the person the script stands for (each marked ``scripted``,
    so a session that reads only scripted input ignores real devices)."""

    def __init__(self, script: DriveScript) -> None:
        import pygame

        self.pg = pygame
        self.script = script
        self._next: dict[int, int] = {}  # trial -> index of its next steering input

    def _key(self, name: str, down: bool = True) -> Any:
        pg = self.pg
        kind = pg.KEYDOWN if down else pg.KEYUP
        return pg.event.Event(kind, key=getattr(pg, _KEYS[name]), scripted=True)

    def _input(self, ev: Input, axis: int) -> Any:
        if ev.axis is not None:
            return self.pg.event.Event(
                self.pg.JOYAXISMOTION, instance_id=0, axis=axis, value=ev.axis, scripted=True
            )
        return self._key(ev.key, down=ev.press is not None)

    def _click(self, pos: tuple[int, int]) -> Any:
        pg = self.pg
        return pg.event.Event(pg.MOUSEBUTTONDOWN, button=1, pos=pos, scripted=True)

    def __call__(self, screen: str, ctx: dict[str, Any]) -> list[Any]:
        if screen == "message":
            return [self._key("space")]
        trial = ctx.get("trial")
        if trial is None:
            return []
        run = self.script.run(trial)
        if screen == "ready":
            self._next[trial] = 0
            return [self._key(run.start)]
        if screen == "drive":
            k, dt = ctx["step"], ctx["dt"]
            axis = ctx["app"].o.axis if "app" in ctx else 0
            i, out = self._next.get(trial, 0), []
            # the input at t goes to step k = ceil(t / dt) + 1, the first starting at or after t
            while i < len(run.steer) and math.ceil(run.steer[i].t / dt - 1e-6) + 1 <= k:
                out.append(self._input(run.steer[i], axis))
                i += 1
            self._next[trial] = i
            return out
        if screen == "rating":
            r = run.ratings
            if r == "escape" or r is None:
                return [self._key("escape")]
            form = ctx["form"]
            values = [r[a] for a in form.attributes] if isinstance(r, dict) else list(r)
            if run.enter == "mouse":
                clicks = [self._click(form.box_rect(row, v).center) for row, v in enumerate(values)]
                return clicks + [self._click(form.submit_rect().center)]
            # the form moves to the next attribute after each digit
            return [self._key(str(v)) for v in values] + [self._key("enter")]
        return []
