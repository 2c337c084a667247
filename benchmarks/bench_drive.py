"""Real-time loop of ``aerohandling drive``: frame timing and input-to-plant latency.

Runs the real session path (``aerohandling.evaluation.hil.app.run_session``: pygame window with
SDL's dummy video driver, the real clock and sleep, drawing at ``--draw-hz``, metrics and the
SQLite store in a temporary folder) for ``--duration`` seconds at the env's control rate
(100 Hz by default), once per input device. A background thread posts steering events into
pygame's queue at random instants (key presses / releases, or joystick axis moves), each
stamped with ``time.perf_counter()`` when posted; the latency is from that stamp to the start
(and end) of the plant step that used the event.

Printed per run: frames, missed deadlines (a frame's work ran past the next release), slips
(re-anchored schedule), work per frame mean / p99 / max (poll, plant step, record, drawing),
frame period mean / p99 / max, release lateness p99, latency mean / p99 / max and how many
events waited longer than one control step.

Targets (issue "Human in the loop"): no missed deadlines at 100 Hz with the default models;
latency from device to plant <= one control step.

With ``--scripted``: a scripted session (``drive --script``, keyboard taps every 0.5 s) unpaced,
as fast as it runs, drawing at ``--draw-hz`` and not drawing (the default of a headless
script); printed: the medians over
``--repeats`` of its speed (simulated / loop wall time, the paced run being 1 by construction)
and of the session's wall time per simulated second (loop, metrics, trace and store writes).

Run: python benchmarks/bench_drive.py [--duration 30] [--draw-hz 50] [--inputs keyboard,joystick]
     python benchmarks/bench_drive.py --scripted [--duration 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import threading
import time

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np  # noqa: E402
import pygame  # noqa: E402

from aerohandling.evaluation.hil.app import DriveOptions, run_session  # noqa: E402
from aerohandling.evaluation.hil.session import SessionSpec  # noqa: E402
from aerohandling.vehicle import plant as pl  # noqa: E402

AXIS_RANGE = math.radians(450.0)


class Poster:
    """A scripted driver in a thread: posts stamped steering events at random instants (15-60
    ms apart), steering back to the lane centre from the latest plant state the loop shows
    the script (a simple aim-point law), so the 30 s runs stay on the road."""

    def __init__(self, kind: str, seed: int = 0) -> None:
        self.kind = kind
        self.rng = np.random.default_rng(seed)
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None
        self.posted = 0
        self.state: np.ndarray | None = None

    def _target(self) -> tuple[float, float]:
        """(steering-wheel angle wanted, angle now), rad."""
        x = self.state
        if x is None:
            return 0.0, 0.0
        want = -(0.03 * x[pl.Y] + 0.6 * x[pl.PSI]) + float(self.rng.normal(0.0, 0.002))
        return want, float(x[pl.TSW])

    def _event(self, down_key: int | None) -> pygame.event.Event:
        now = time.perf_counter()
        if self.kind == "joystick":
            want, _ = self._target()
            value = float(np.clip(-want / AXIS_RANGE, -1.0, 1.0))
            return pygame.event.Event(
                pygame.JOYAXISMOTION, instance_id=0, axis=0, value=value, stamp=now
            )
        if down_key is not None:
            return pygame.event.Event(pygame.KEYUP, key=down_key, stamp=now)
        want, have = self._target()
        key = pygame.K_LEFT if want > have else pygame.K_RIGHT
        return pygame.event.Event(pygame.KEYDOWN, key=key, stamp=now)

    def _loop(self) -> None:
        held: int | None = None
        while not self.stop.is_set():
            time.sleep(float(self.rng.uniform(0.015, 0.06)))
            ev = self._event(held)
            if self.kind == "keyboard":
                held = ev.key if ev.type == pygame.KEYDOWN else None
            try:
                pygame.event.post(ev)
                self.posted += 1
            except pygame.error:  # the window closed under us
                return

    def __call__(self, screen: str, ctx: dict) -> list:
        if screen == "drive":
            self.state = ctx["state"]
            if self.thread is None:
                self.thread = threading.Thread(target=self._loop, daemon=True)
                self.thread.start()
        if screen in ("ready", "message"):
            if screen == "message":
                self.stop.set()
            return [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE)]
        return []


def run(kind: str, duration: float, draw_hz: float, size: tuple[int, int], env: dict) -> dict:
    spec = SessionSpec(
        name="bench_drive",
        configurations=["combi_lamp_vg"],
        reference="combi_lamp_vg",
        repetitions=1,
        duration=duration,
        env=env,
        blind=False,
        rate=False,
        seeds=[1],
    )
    poster = Poster(kind)
    with tempfile.TemporaryDirectory() as tmp:
        res = run_session(
            spec,
            tmp,
            "bench",
            options=DriveOptions(headless=True, input=kind, draw_hz=draw_hz, size=size),
            injector=poster,
        )
    poster.stop.set()
    (ep,) = res.episodes.values()
    return {"timing": ep.timing, "latency": ep.latency, "posted": poster.posted, "ended": ep.ended}


def scripted(duration: float, repeats: int, draw_hz: float, size: tuple[int, int],
             env: dict) -> None:  # fmt: skip
    """The unpaced scripted session, drawing on and off (see the module docstring)."""
    from aerohandling.evaluation.hil.script import DriveScript, ScriptedDriver

    spec = SessionSpec(name="bench_script", configurations=["combi_lamp_vg"],
                       reference="combi_lamp_vg", repetitions=1, duration=duration, env=env,
                       blind=False, rate=False, seeds=[1])  # fmt: skip
    taps = []
    for i, t in enumerate(np.arange(0.5, duration - 0.1, 0.5)):
        key = "left" if i % 2 == 0 else "right"
        taps += [{"t": float(t), "press": key}, {"t": float(t) + 0.03, "release": key}]
    script = DriveScript.model_validate({"runs": [{"steer": taps}]})
    print(f"\n[scripted, unpaced] {duration:g} s runs, {len(taps)} key events, {repeats} repeats")
    for draw, what in ((True, f"drawing {draw_hz:g} Hz"), (False, "drawing off (default)")):
        speed, wall = [], []
        for _ in range(repeats):
            opts = DriveOptions(headless=True, realtime=False, devices=False, draw_hz=draw_hz,
                                size=size, draw=draw)  # fmt: skip
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = run_session(spec, tmp, "bench", options=opts,
                                  injector=ScriptedDriver(script), driver="script")  # fmt: skip
                wall.append((time.perf_counter() - t0) / duration)
            (ep,) = res.episodes.values()
            speed.append(ep.timing.period_nominal / ep.timing.period_mean)
        print(
            f"  {what:>21}: loop {np.median(speed):.1f}x real time (paced: 1x); session "
            f"{np.median(wall):.3f} s wall per simulated s (median of {repeats})"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per run (default 30)")
    ap.add_argument("--draw-hz", type=float, default=50.0, help="display rate (default 50)")
    ap.add_argument("--size", default="1024x640")
    ap.add_argument("--inputs", default="keyboard,joystick")
    ap.add_argument("--scripted", action="store_true", help="the unpaced scripted session")
    ap.add_argument("--repeats", type=int, default=3, help="--scripted: repeats (default 3)")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    env = {"road_class": "A", "turbulence_intensity": 0.03}
    if args.scripted:
        print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
        scripted(args.duration, args.repeats, args.draw_hz, size, env)
        return
    print(
        f"aerohandling drive loop, headless (SDL dummy), {args.duration:g} s per run, 100 Hz "
        f"control, drawing {args.draw_hz:g} Hz at {size[0]}x{size[1]}, combi_lamp_vg, "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}"
    )
    for kind in args.inputs.split(","):
        r = run(kind, args.duration, args.draw_hz, size, env)
        t, lat = r["timing"], r["latency"]
        ms = 1e3
        print(
            f"\n[{kind}] frames {t.frames} ({r['ended']}), missed deadlines "
            f"{t.missed_deadlines} (work over a period: {t.overruns}), slips {t.slips}"
        )
        print(
            f"  work/frame  mean {ms * t.work_mean:.3f} ms  p99 {ms * t.work_p99:.3f} ms  "
            f"max {ms * t.work_max:.3f} ms"
        )
        print(
            f"  period      mean {ms * t.period_mean:.3f} ms  p99 {ms * t.period_p99:.3f} ms  "
            f"max {ms * t.period_max:.3f} ms  (release lateness p99 {ms * t.lateness_p99:.3f} ms)"
        )
        print(
            f"  latency     {lat['events']} of {r['posted']} posted events used; event -> step "
            f"start mean {ms * lat['to_step_start_mean']:.2f} ms  p99 "
            f"{ms * lat['to_step_start_p99']:.2f} ms  max {ms * lat['to_step_start_max']:.2f} ms; "
            f"-> step end max {ms * lat['to_step_end_max']:.2f} ms; over one step "
            f"({ms * lat['period']:.0f} ms): {lat['over_one_step']}"
        )
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
