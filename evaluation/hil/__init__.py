"""Human in the loop: drive the car yourself, blind A/B sessions, subjective ratings.

Modules (pygame is imported only by those that draw or read devices):

- ``session``: the session YAML (:class:`SessionSpec`) and the randomised, counterbalanced,
  blind schedule (:func:`make_schedule`);
- ``timing``: real-time pacing with deadline accounting (:class:`Pacer`, injectable clock)
  and input-to-plant latency (:class:`LatencyMeter`);
- ``controls`` (pygame): keyboard / joystick events to the env action;
- ``loop`` (pygame): one real-time run (:func:`drive_episode`), recording the channels of
  ``aerohandling.drivers.rollout``;
- ``ratings`` (pygame): the SAE J1441 rating form;
- ``app`` (pygame): the window, its screens and :func:`run_session` (store writes);
- ``script``: script files of ``drive --script`` (:class:`DriveScript`, :func:`load_script`)
  and :class:`ScriptedDriver`, which replays one through a real session;
- ``analysis``: ratings beside metrics, paired statistics, correlations (the report of
  ``aerohandling evaluate --ratings``).

Drawing of the scene itself lives in ``aerohandling.envs.viewer``. See docs/drive.md.
"""

import importlib
from typing import Any

_LAZY = {
    "SessionSpec": "session",
    "Trial": "session",
    "balance": "session",
    "is_balanced": "session",
    "load_session": "session",
    "make_schedule": "session",
    "LatencyMeter": "timing",
    "Pacer": "timing",
    "TimingStats": "timing",
    "run_session": "app",
    "DriveOptions": "app",
    "DriveScript": "script",
    "ScriptedDriver": "script",
    "load_script": "script",
    "ratings_summary": "analysis",
}


def __getattr__(name: str) -> Any:  # lazy: the CLI imports this package on every call
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_LAZY)
