"""Closing the loop with measured data: fit a model to a measurement bundle, trace the
residual to the effect the model lacks, add it, report the error before and after.

Public API (docs/identification.md)::

    from aerohandling.identification import identify, run_identify, MODELS, EFFECTS
    ident = identify("data/examples/ahmed_forced_oscillation.csv.gz", "qum")
    print(ident.summary()); ident.report  # the identification.json document
    run_identify(path, "qum", "out/")     # also writes out/identification.json, report.html
"""

import importlib
from typing import Any

from .models import MODELS  # light: the CLI lists the models without importing numpy

_LAZY = {
    "FORMAT": "api",
    "Identification": "api",
    "identify": "api",
    "run_identify": "api",
    "write_outputs": "api",
    "EFFECTS": "effects",
}


def __getattr__(name: str) -> Any:  # lazy: importing .models must not import the fit
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EFFECTS",
    "FORMAT",
    "MODELS",
    "Identification",
    "identify",
    "run_identify",
    "write_outputs",
]
