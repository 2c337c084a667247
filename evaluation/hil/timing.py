"""Real-time pacing with deadline accounting, and input-to-plant latency statistics.

:class:`Pacer` releases frame k at ``t0 + k * period``; the frame's deadline is the next
release. Between frames it sleeps (``sleep``), pumping the input queue every
``poll_interval`` so events are time-stamped within about a millisecond of arrival, and spins
the last ``spin`` seconds for a precise release. A frame whose work ends after its deadline
is a *missed deadline*; the next frame then starts at once (catch-up, the schedule is kept).
When the loop falls more than ``max_lag`` behind (a stalled window, a debugger), the
schedule is re-anchored at the present instead of racing to catch up (a *slip*, counted).

Unpaced (``paced=False``, a scripted session run as fast as it goes): no waiting, each frame
starts when the previous one ends; a missed deadline is then a frame whose own work took
longer than a period (it would have missed in real time too).

The clock and sleep are injectable, so the accounting is tested deterministically with a
fake clock; real timing is only measured in ``benchmarks/bench_drive.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class TimingStats:
    """Loop timing of one run (seconds unless the name says otherwise).

    ``work``: start to end of the frame's work (poll, plant step, record, drawing);
    ``period``: start of one frame to the start of the next; ``lateness``: actual start minus
    scheduled release (sleep jitter).
    """

    frames: int
    period_nominal: float
    missed_deadlines: int
    overruns: int  # frames whose own work took longer than a period (late starts aside)
    slips: int
    work_mean: float
    work_p99: float
    work_max: float
    period_mean: float
    period_p99: float
    period_max: float
    lateness_mean: float
    lateness_p99: float
    lateness_max: float

    def as_dict(self) -> dict[str, float]:
        return {k: (float(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def _p99(x: np.ndarray) -> float:
    return float(np.percentile(x, 99)) if x.size else float("nan")


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    return float(x.max()) if x.size else float("nan")


class Pacer:
    """Fixed-rate schedule: ``start()``, then per frame ``wait()`` ... work ... ``done()``."""

    def __init__(
        self,
        period: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
        poll: Callable[[float], None] | None = None,
        poll_interval: float = 1e-3,
        spin: float = 5e-4,
        max_lag: float = 0.1,
        paced: bool = True,
    ) -> None:
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        if not poll_interval > 0:
            raise ValueError(f"poll_interval must be > 0, got {poll_interval}")
        if spin < 0:
            raise ValueError(f"spin must be >= 0, got {spin}")
        if not max_lag >= period:
            raise ValueError(f"max_lag must be >= period ({period}), got {max_lag}")
        self.period = float(period)
        self.clock = clock
        self.sleep = sleep
        self.poll = poll
        self.poll_interval = float(poll_interval)
        self.spin = float(spin)
        self.max_lag = float(max_lag)
        self.paced = bool(paced)
        self.start()

    def start(self) -> None:
        """Anchor the schedule now: frame 0 is released at once."""
        self.t0 = self.clock()
        self.k = 0
        self.missed = 0
        self.slips = 0
        self._release = self.t0
        self._frame_start = self.t0
        self._starts: list[float] = []
        self._work: list[float] = []
        self._late: list[float] = []

    @property
    def release_time(self) -> float:
        """Scheduled release of the current frame."""
        return self.t0 + self.k * self.period

    def wait(self) -> float:
        """Block until the current frame's release (pumping input meanwhile); returns now.
        Unpaced: pump once and return at once."""
        if not self.paced:
            now = self.clock()
            if self.poll is not None:
                self.poll(now)
            self._release = self._frame_start = now
            self._starts.append(now)
            self._late.append(0.0)
            return now
        release = self.release_time
        while True:
            now = self.clock()
            remaining = release - now
            if remaining <= 0.0:
                break
            if self.poll is not None:
                self.poll(now)
            if remaining > self.spin:
                self.sleep(min(remaining - self.spin, self.poll_interval))
        late = now - release
        if late > self.max_lag:  # stalled: re-anchor instead of racing to catch up
            self.t0 += late
            self.slips += 1
            release = now
            late = 0.0
        self._release = release
        self._frame_start = now
        self._starts.append(now)
        self._late.append(late)
        return now

    def done(self) -> bool:
        """End the current frame's work; True when it met its deadline (the next release)."""
        now = self.clock()
        self._work.append(now - self._frame_start)
        ok = now <= self._release + self.period
        if not ok:
            self.missed += 1
        self.k += 1
        return ok

    def stats(self) -> TimingStats:
        work = np.asarray(self._work)
        starts = np.asarray(self._starts)
        period = np.diff(starts) if starts.size > 1 else np.zeros(0)
        late = np.asarray(self._late)
        return TimingStats(
            frames=int(work.size),
            period_nominal=self.period,
            missed_deadlines=int(self.missed),
            overruns=int(np.count_nonzero(work > self.period)),
            slips=int(self.slips),
            work_mean=_mean(work),
            work_p99=_p99(work),
            work_max=_max(work),
            period_mean=_mean(period),
            period_p99=_p99(period),
            period_max=_max(period),
            lateness_mean=_mean(late),
            lateness_p99=_p99(late),
            lateness_max=_max(late),
        )


class LatencyMeter:
    """Input-to-plant latency: from an input event's time stamp to the start (and the end)
    of the plant step that first used it."""

    def __init__(self, period: float) -> None:
        self.period = float(period)
        self._start: list[float] = []
        self._end: list[float] = []

    def record(self, stamps: list[float], step_start: float, step_end: float) -> None:
        for s in stamps:
            self._start.append(step_start - s)
            self._end.append(step_end - s)

    def __len__(self) -> int:
        return len(self._start)

    def summary(self) -> dict[str, float | int]:
        a = np.asarray(self._start)
        b = np.asarray(self._end)
        return {
            "events": int(a.size),
            "to_step_start_mean": _mean(a),
            "to_step_start_p99": _p99(a),
            "to_step_start_max": _max(a),
            "to_step_end_mean": _mean(b),
            "to_step_end_p99": _p99(b),
            "to_step_end_max": _max(b),
            "over_one_step": int(np.count_nonzero(a > self.period * (1 + 1e-9))),
            "period": self.period,
        }
