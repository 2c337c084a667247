"""What a model family's *session* must provide to :func:`~.api.identify` and the report.

A session (:class:`~.forced.ForcedSession`, :class:`~.vehicle.VehicleSession`,
:class:`~.loads.LoadSession`) holds one bundle prepared for one base model, its channel
problems (:class:`~.core.ChannelProblem`), and says how the loop runs and how its results
are reported. :class:`Session` is the written interface; :data:`~.models.MODELS` builds one
per ``--model``.

Optional report sections are not probed for: every session has the method and says "absent"
with ``None`` (or ``{}`` for extra top-level sections), so a new family must decide.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol, runtime_checkable

from aerohandling.core.report import Figure as ReportFigure
from aerohandling.measurements.bundle import Bundle

from .core import ChannelFit, ChannelProblem, LoopResult, Step

#: reported values of one term: parameter (or derived quantity) name -> value, in the
#: parameter's own unit (FORMAT.md §2; e.g. ``tau_s`` s, ``fn_hz`` Hz, coefficients 1)
ParamValues = dict[str, float]
#: 95 % intervals of the reported values that have one: name -> [lower, upper]
ParamIntervals = dict[str, list[float]]
#: one report figure: (section title, the figure block: inline PNG, alt text saying what the
#: axes show with their units, caption; ``aerohandling.core.report.figure`` builds it)
Figure = tuple[str, ReportFigure]
#: progress sink of the loop (one line per candidate tried), or None
Log = Callable[[str], None] | None


@runtime_checkable
class Session(Protocol):
    """One bundle under one base model: runs the loop and reports it.

    Attributes are read-only to the loop and the report (declared as properties, so a
    class attribute or a plain instance attribute satisfies them).
    """

    @property
    def kind(self) -> str:
        """Bundle kind the family applies to (``forced_oscillation``, ``vehicle_test``,
        ``load_time_series``; docs/data_formats.md §1)."""
        ...

    @property
    def model(self) -> str:
        """The ``--model`` name (a key of :data:`~.models.MODELS`)."""
        ...

    @property
    def bundle(self) -> Bundle:
        """The validated measurement bundle the session was built from."""
        ...

    @property
    def problems(self) -> Sequence[ChannelProblem]:
        """One problem per identified channel, in report order. Complete once
        :meth:`run_loop` has returned (a vehicle session adds ``ay`` after the yaw rate)."""
        ...

    def run_loop(self, max_steps: int, log: Log = None) -> LoopResult:
        """Fit the base model, diagnose, add at most ``max_steps`` effects (the acceptance
        rule of :func:`~.core.judge_candidate`); ``log`` gets one line per candidate."""
        ...

    def nrmse(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        """NRMSE per channel (dimensionless, ||y - yhat|| / ||y - mean y||, or the family's
        documented variant) of the fits ``fits`` (channel -> fit)."""
        ...

    def nrmse_groups(self, fits: Mapping[str, ChannelFit]) -> dict[str, float]:
        """NRMSE per ``"channel/group"`` (e.g. ``CZ/heave``); ``{}`` if the family has no
        groups."""
        ...

    def report_term(self, fit: ChannelFit, ti: int) -> tuple[ParamValues, ParamIntervals]:
        """Reported values and 95 % intervals of term ``ti`` of ``fit`` (fitted parameters,
        or quantities derived from them, e.g. a steering ratio from its inverse)."""
        ...

    def evidence(self, step: Step) -> str:
        """One-line text: which residual findings called for ``step``'s effect."""
        ...

    def notes(self, result: LoopResult) -> list[str]:
        """Free-text notes of the report (defaults used, interval make-up, ...)."""
        ...

    def figures(self, result: LoopResult) -> list[Figure]:
        """Figures of ``report.html`` (``aerohandling.core.report.new_figure``: matplotlib on
        the Agg canvas, every axis labelled with its unit)."""
        ...

    def static_parameters(self) -> dict | None:
        """``baseline.static`` of the report: measured parameters the model is built on
        (with units in their names or intervals); None: the family has none."""
        ...

    def free_fit_reference(self) -> dict | None:
        """``baseline.free_fit_reference``: a freely refitted (non-predictive) reference
        model; None: the family has none."""
        ...

    def extra_sections(self, result: LoopResult) -> dict:
        """Extra top-level sections of the report (e.g. ``profiles``); ``{}`` for none."""
        ...


__all__ = ["Figure", "Log", "ParamIntervals", "ParamValues", "Session"]
