"""Closing the loop with measured data: fit a model to a measurement bundle, trace the
residual to the effect the model lacks, add it, report the error before and after.

Public API (docs/identification.md)::

    from aerohandling.identification import identify, run_identify, MODELS, EFFECTS
    ident = identify("data/examples/ahmed_forced_oscillation.csv.gz", "qum")
    print(ident.summary()); ident.report  # the identification.json document
    run_identify(path, "qum", "out/")     # also writes out/identification.json, report.html
"""

from .api import FORMAT, MODELS, Identification, identify, run_identify, write_outputs
from .effects import EFFECTS

__all__ = [
    "EFFECTS",
    "FORMAT",
    "MODELS",
    "Identification",
    "identify",
    "run_identify",
    "write_outputs",
]
