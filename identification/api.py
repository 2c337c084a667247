"""Public entry points: :func:`identify` (bundle -> result, nothing written) and
:func:`run_identify` (identify, then write ``identification.json`` and ``report.html``).

Models (``--model``) and the bundle kinds they apply to are in :data:`MODELS`.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aerohandling.core.files import OutputDirError, atomic_write_text, check_writable_dir
from aerohandling.core.progress import progress_bar
from aerohandling.measurements.bundle import Bundle, BundleError, check_identifiable, load_bundle

from . import priors as _priors
from . import vehicle_priors as _vehicle_priors  # noqa: F401  (registers its priors)
from ._blas import single_threaded_blas
from .core import DBIC_MAX, LoopResult
from .models import MODELS
from .protocols import Session
from .report import build_json, render_html, summary_text

FORMAT = "aerohandling-identification/1"


@dataclass
class Identification:
    """Everything one identification produced (nothing is written by :func:`identify`)."""

    data_name: str
    model: str
    session: Session
    result: LoopResult
    report: dict
    seconds: float  # wall time of identify() (bundle to report document; no files, figures)
    log: list[str] = field(default_factory=list)

    @property
    def json_text(self) -> str:
        return json.dumps(self.report, indent=1, allow_nan=False) + "\n"

    def summary(self) -> str:
        return summary_text(self.report)


#: the stages of the progress bar of :func:`run_identify` (``identify``: all but the last)
STAGES = ("read the bundle", "fit and loop", "report", "figures")


def identify(
    data: str | Path | Bundle,
    model: str,
    *,
    max_steps: int = 8,
    verbose: Callable[[str], None] | None = None,
    progress: bool = False,
    priors: Mapping[str, tuple | None] | None = None,
) -> Identification:
    """Fit ``model`` to the bundle ``data`` (a path or a loaded :class:`Bundle`), trace its
    residual to missing effects, return the result (see docs/identification.md).

    ``progress``: a bar on stderr (:func:`aerohandling.core.progress.progress_bar`) over the
    stages, the loop's current round and candidate beside it.

    Raises :class:`BundleError` on a bad bundle (degenerate data too: a signal the model
    needs that is constant over all runs, see
    :func:`~aerohandling.measurements.bundle.check_identifiable`) and ``ValueError`` on an
    unknown model, a negative ``max_steps`` or a model that does not fit the bundle's kind,
    all before any fit.

    ``priors``: overrides of the stated size priors, ``{"effect.param": (lo, hi[, scale])}``
    or ``None`` to drop one (:mod:`.priors` lists the defaults); a bad key or value is a
    ValueError."""
    with progress_bar(len(STAGES) - 1, "identify", "stage", progress) as bar:
        return _identify(data, model, max_steps, verbose, bar, priors)


def _identify(
    data: str | Path | Bundle,
    model: str,
    max_steps: int,
    verbose: Callable[[str], None] | None,
    bar: Any,
    prior_overrides: Mapping[str, tuple | None] | None = None,
) -> Identification:
    _check_max_steps(max_steps)
    _priors.resolve(prior_overrides)  # a bad prior is refused before anything is read
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}: allowed {', '.join(MODELS)}")
    spec = MODELS[model]
    t0 = time.perf_counter()
    bar.set_postfix_str(STAGES[0])
    bundle = data if isinstance(data, Bundle) else load_bundle(data)
    if bundle.kind != spec.kind:
        fits = [m for m, s in MODELS.items() if s.kind == bundle.kind]
        raise ValueError(
            f"{bundle.path.name}: model '{model}' applies to {spec.kind} bundles, this one is "
            f"{bundle.kind}; use --model {' or '.join(fits)}"
        )
    check_identifiable(bundle)  # a constant input or a dead sensor: refused before any fit
    bar.update()
    bar.set_postfix_str(STAGES[1])
    log: list[str] = []

    def _log(msg: str) -> None:  # one line per candidate: "round k TERM: dBIC ... -> why"
        log.append(msg)
        bar.set_postfix_str(msg.strip().split(": ", 1)[0], refresh=True)  # "round k TERM"
        if verbose:
            verbose(msg)

    with single_threaded_blas(), _priors.using(prior_overrides):
        session = spec.build(bundle, model)
        result = session.run_loop(max_steps, _log)
        bar.update()
        bar.set_postfix_str(STAGES[2])
        report = build_json(session, result, bundle.path.name, model)
    bar.update()
    return Identification(
        bundle.path.name, model, session, result, report, time.perf_counter() - t0, log
    )


def _check_max_steps(max_steps: object) -> None:
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"--max-steps must be a whole number >= 0, got {max_steps!r}")


def write_outputs(ident: Identification, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``identification.json`` and ``report.html`` (and for vehicle tests
    ``identified_vehicle.yaml``) into ``out_dir`` (created if needed), each atomically
    (:func:`aerohandling.core.files.atomic_write_text`)."""
    return _write_outputs(ident, out_dir, None)


def _write_outputs(ident: Identification, out_dir: str | Path, bar: Any) -> tuple[Path, Path]:
    if bar is not None:
        bar.set_postfix_str(STAGES[3], refresh=True)
    with single_threaded_blas():
        html = render_html(ident.session, ident.result, ident.report)
    out = Path(out_dir)
    created = not out.exists()
    pj, ph = out / "identification.json", out / "report.html"
    files = [(pj, ident.json_text), (ph, html)]
    export = getattr(ident.session, "export_yaml", None)
    yaml_text = export(ident.result) if export is not None else None
    if yaml_text is not None:  # vehicle tests: the identified vehicle as a vehicle file
        files.append((out / "identified_vehicle.yaml", yaml_text))
    # both are staged (each atomically) and only then renamed over the old pair: a full disk
    # while writing the second must not leave a new JSON beside an old (or no) report
    staged: list[tuple[Path, Path]] = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        for final, text in files:
            tmp = out / f".{final.name}.new"
            staged.append((tmp, final))
            atomic_write_text(tmp, text)
    except OSError as err:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                tmp.unlink()
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if still empty
        raise OutputDirError(
            f"--out {out}: cannot write {staged[-1][1].name if staged else out} "
            f"({err.strerror or err}); nothing in it was changed: free space or choose "
            "another folder, then rerun"
        ) from None
    for tmp, final in staged:
        os.replace(tmp, final)
    if export is not None and yaml_text is None:  # not a valid vehicle: no stale file beside
        with contextlib.suppress(OSError):
            (out / "identified_vehicle.yaml").unlink()
    return pj, ph


def run_identify(
    data: str | Path,
    model: str,
    out_dir: str | Path,
    *,
    max_steps: int = 8,
    verbose: Callable[[str], None] | None = None,
    progress: bool = False,
    priors: Mapping[str, tuple | None] | None = None,
) -> Identification:
    """:func:`identify` then :func:`write_outputs`, with one progress bar over all
    :data:`STAGES` (``progress``); a refused input writes nothing (the bundle is validated and
    identified before ``out_dir`` is created).

    Raises :class:`~aerohandling.core.files.OutputDirError` (a ValueError) before anything is
    read or fitted if ``out_dir`` cannot be written (a file, a read-only file system)."""
    _check_max_steps(max_steps)
    out = check_writable_dir(out_dir, "--out")
    with progress_bar(len(STAGES), "identify", "stage", progress) as bar:
        ident = _identify(data, model, max_steps, verbose, bar, priors)
        _write_outputs(ident, out, bar)
        bar.update()
    return ident


__all__ = [
    "BundleError",
    "DBIC_MAX",
    "FORMAT",
    "Identification",
    "MODELS",
    "STAGES",
    "identify",
    "run_identify",
    "write_outputs",
]
