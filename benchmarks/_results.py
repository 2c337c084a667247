"""The one results file of the performance benchmarks: ``benchmarks/results/performance.json``.

Every benchmark script calls :func:`record` with its section; the README and docs tables are
generated from this file (``benchmarks/render_tables.py``), so no figure is typed by hand and
none appears twice with two values. Each section carries the machine context it was measured
in (load average before and after, cores, versions, commit, date).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

from aerohandling.core.files import atomic_write_text

RESULTS = Path(__file__).resolve().parent / "results" / "performance.json"
#: the identification benchmark's figures (detection per data kind, CLI wall times):
#: ``record(section, figures, path=IDENTIFICATION)``; rendered like the performance tables
IDENTIFICATION = RESULTS.parent / "identification.json"


def _commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
            cwd=Path(__file__).resolve().parent,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def context(load_start: tuple[float, float, float] | None = None) -> dict[str, Any]:
    """Machine context of a measurement; ``load_start``: ``os.getloadavg()`` taken before it."""
    import numba
    import numpy as np

    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "load_average_start": list(load_start) if load_start is not None else None,
        "load_average_end": list(os.getloadavg()),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "commit": _commit(),
    }


def load(path: Path = RESULTS) -> dict[str, Any]:
    """All recorded sections ({} when the file does not exist yet)."""
    if not path.exists():
        return {}
    return json.loads(path.read_text())


def record(
    section: str,
    figures: dict[str, Any],
    load_start: tuple[float, float, float] | None = None,
    path: Path = RESULTS,
) -> Path:
    """Replace ``section`` of the results file with ``figures`` plus the machine context,
    keeping every other section; written atomically (a crash leaves the old file)."""
    data = load(path)
    data[section] = {**figures, "context": context(load_start)}
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(dict(sorted(data.items())), indent=2, default=float) + "\n")
    return path
