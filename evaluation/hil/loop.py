"""One real-time run: input -> plant -> record -> draw, at the environment's control rate.

Per control step k (period ``dt``, 100 Hz by default)::

    pacer.wait()            sleep to the release t0 + k dt, pumping the input queue
    collect()               the input events since the last step, each with its stamp
    controls.action()       the action for this step (joystick servo / keys / torque)
    env.step(action)        the plant step that uses it (latency: stamp -> here)
    record                  the channels of aerohandling.drivers.rollout.CHANNELS, as a Rollout
    draw (every n-th step)  the driver's view, top view and HUD, then display flip
    pacer.done()            deadline accounting (missed if the work ran past the next release)

Input is read as late as possible, just before the step, so an event waits at most one
period for the step that uses it. Lane departures do not end a human run
(``on_departure='continue'``, counted instead); instability (|r| > 1.5 rad/s,
|beta| > 0.3 rad, a non-finite state) or leaving the road (|y| > 5 m) does.
Escape or closing the window raises :class:`Aborted`; the partial run is discarded.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerohandling.drivers.rollout import CHANNELS, Rollout, log_step
from aerohandling.envs.lane_keep import LaneKeepEnv
from aerohandling.vehicle import plant as pl

from .controls import SteeringControls, is_abort
from .timing import LatencyMeter, Pacer, TimingStats

OFF_ROAD = 5.0  # m, |y| beyond which the run ends (the observation's bound)
ENDINGS = ("completed", "instability", "departure", "off_road")


class Aborted(Exception):
    """The driver aborted the session (Escape or the window closed); ``at``: the run's time
    (s) when it came during a run, else None."""

    def __init__(self, message: str, at: float | None = None) -> None:
        super().__init__(message)
        self.at = at


@dataclass
class Episode:
    """A finished run: the record, how it ended, and its real-time figures."""

    rollout: Rollout
    ended: str  # one of ENDINGS
    timing: TimingStats
    latency: dict[str, Any]
    departures: int  # times a wheel crossed the lane marking
    time_out_of_lane: float  # s

    @property
    def terminated(self) -> bool:
        return self.ended != "completed"


def drive_episode(
    env: LaneKeepEnv,
    seed: int,
    duration: float,
    controls: SteeringControls,
    pacer: Pacer,
    collect: Callable[[int, dict[str, Any]], list[tuple[Any, float]]],
    draw: Callable[[int, dict[str, Any]], None] | None = None,
    draw_every: int = 2,
    on_departure: str = "continue",
    start: tuple[np.ndarray, dict[str, Any]] | None = None,
) -> Episode:
    """Drive one run of ``duration`` s in real time (see the module docstring).

    ``collect(k, info)`` returns the input events (event, stamp) since its last call (``info``:
    the env's latest, privileged); ``draw(k, info)`` paints frame k; ``start`` is the (obs,
    info) of an env already reset with ``seed`` (else it is reset here). The pacer's clock
    stamps the plant steps.
    """
    if not env.config.privileged_info:
        raise ValueError("drive_episode needs an env built with privileged_info=True")
    if on_departure not in ("continue", "end"):
        raise ValueError(f"on_departure must be 'continue' or 'end', got {on_departure!r}")
    if draw_every < 1:
        raise ValueError(f"draw_every must be >= 1, got {draw_every}")
    obs, info = start if start is not None else env.reset(seed=int(seed))
    dt = env.config.dt
    n = int(round(duration / dt))
    rec = {key: np.empty(n + 1) for key in CHANNELS}
    log_step(rec, 0, info, 0.0, 0.0)
    latency = LatencyMeter(dt)
    # numba kernels load from their cache on first call (10-20 ms): step a throwaway env of
    # the same options first, so the timed run's first step is as fast as the others
    warm = LaneKeepEnv(**env.config.model_dump())
    warm.reset(seed=int(seed))
    warm.step(np.zeros(1, dtype=np.float32))
    # a full garbage collection takes 40-200 ms with numba, scipy and torch loaded: collect now
    # and keep the collector off for the run (the loop makes no reference cycles)
    gc_was_on = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        ended, k, departures, out_steps = _run(
            env, n, controls, pacer, collect, draw, draw_every, on_departure, rec, latency, info
        )
    finally:
        if gc_was_on:
            gc.enable()
    signals = {key: v[: k + 1].copy() for key, v in rec.items()}
    cfg = env.config
    ro = Rollout(
        signals,
        1.0 / dt,
        int(seed),
        ended != "completed",
        k,
        {"configuration": cfg.configuration, "scenario": cfg.scenario, "driver": "human"},
    )
    return Episode(ro, ended, pacer.stats(), latency.summary(), departures, out_steps * dt)


def _run(env, n, controls, pacer, collect, draw, draw_every, on_departure, rec, latency, info):
    tol = env.config.lateral_tolerance
    clock = pacer.clock
    departures, out_steps, outside = 0, 0, False
    ended = "completed"
    k = 0
    if draw is not None:
        draw(0, info)  # before the clock starts: the first draw warms fonts and surfaces up
    pacer.start()
    for k in range(1, n + 1):
        pacer.wait()
        for event, stamp in collect(k, info):
            if is_abort(event):
                raise Aborted("aborted by the driver", at=float(info["time"]))
            controls.handle(event, stamp)
        a, stamps = controls.action(float(info["state"][pl.TSW]))
        t_start = clock()
        obs, reward, terminated, _, info = env.step(a)
        latency.record(stamps, t_start, clock())
        log_step(rec, k, info, float(a[0]), reward)
        x = info["state"]
        now_out = abs(x[pl.Y]) > tol
        departures += int(now_out and not outside)
        out_steps += int(now_out)
        outside = now_out
        if draw is not None and (k % draw_every == 0 or k == n):
            draw(k, info)
        pacer.done()
        if terminated:
            unstable = (
                abs(x[pl.R]) > 1.5
                or abs(info["outputs"][pl.O_BETA]) > 0.3
                or not np.isfinite(x).all()
            )
            if unstable:
                ended = "instability"
                break
            if on_departure == "end":
                ended = "departure"
                break
        if abs(x[pl.Y]) > OFF_ROAD:
            ended = "off_road"
            break
    return ended, k, departures, out_steps
