"""Time series of campaign runs: one compressed ``.npz`` per run in ``OUT/traces/``.

File name ``<scenario>__<configuration>__<driver>__seed<seed>.npz``; a configuration given as
a path is percent-encoded (``studies%2Fvg_large.yaml``), plain names are unchanged. Each file
holds the :data:`TRACE_CHANNELS` of the run's record (``aerohandling.drivers.rollout``) as
float32 arrays of one length, SI units, ``t`` in s from the start of the run.

Which runs keep theirs (``aerohandling evaluate --export-series``, :data:`SERIES`): ``all``
(default), ``first`` (the campaign's first seed only: what the report plots) or ``none``.
A resumed run's file stays as its first invocation wrote it; a finished run whose file is
missing (a kill in an older version, a deleted file) is run again to write it.

Every output path of a campaign is built by :func:`out_path`, which refuses a name that is not
one plain file name or a path that would resolve outside ``--out``.
"""

from __future__ import annotations

import re
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import quote, unquote

if TYPE_CHECKING:  # the CLI's parser reads SERIES: no numpy, no store at import
    import numpy as np

    from .store import RunKey

#: the channels kept per run (names of the rollout record)
TRACE_CHANNELS = ("t", "y", "r", "a_y", "delta_sw", "T_sw", "M_z_aero", "M_x_aero", "F_y_aero")
#: ``--export-series`` values
SERIES = ("all", "first", "none")
_SEED = re.compile(r"seed(\d+)")
#: the longest file name most file systems take (bytes)
NAME_MAX = 255


class OutputPathError(ValueError):
    """An output file name that is not a plain name, or a path outside ``--out``."""


def out_path(out_dir: str | Path, *parts: str) -> Path:
    """``out_dir/parts...``, each part one plain file name (no separator, not ``.``/``..``,
    no NUL, at most :data:`NAME_MAX` bytes), and the whole resolving inside ``out_dir``
    (symbolic links followed); else :class:`OutputPathError` naming the part."""
    base = Path(out_dir)
    for part in parts:
        if (
            not part
            or part in (".", "..")
            or any(c in part for c in "/\\\0")
            or len(part.encode("utf-8", "surrogateescape")) > NAME_MAX
        ):
            raise OutputPathError(
                f"output file name {part!r} (in {base}) is not a plain file name of at most "
                f"{NAME_MAX} bytes without '/', '\\' or NUL"
            )
    path = base.joinpath(*parts)
    if not path.resolve().is_relative_to(base.resolve()):
        raise OutputPathError(f"output file {path} resolves to {path.resolve()}, outside {base}")
    return path


def run_file_name(key: RunKey, seed_prefix: str = "seed", suffix: str = ".npz") -> str:
    """``<scenario>__<configuration>__<driver>__<seed_prefix><seed><suffix>``; the
    configuration percent-encoded (a path holds '/')."""
    cfg = quote(key.configuration, safe="")
    return f"{key.scenario}__{cfg}__{key.driver}__{seed_prefix}{key.seed}{suffix}"


def trace_path(out_dir: str | Path, key: RunKey) -> Path:
    """Where the run ``key`` keeps its time series."""
    return out_path(out_dir, "traces", run_file_name(key))


def keeps_series(series: str, key: RunKey, first_seed: int) -> bool:
    """Whether the run ``key`` writes its time series under ``--export-series series``."""
    if series not in SERIES:
        raise ValueError(f"unknown --export-series {series!r}: allowed {list(SERIES)}")
    return series == "all" or (series == "first" and key.seed == first_seed)


def save_trace(out_dir: str | Path, key: RunKey, trace: dict[str, np.ndarray]) -> None:
    """Write one run's time series atomically (:func:`aerohandling.core.files.atomic_write`)."""
    import numpy as np

    from aerohandling.core.files import atomic_write

    atomic_write(trace_path(out_dir, key), lambda fh: np.savez_compressed(fh, **trace), binary=True)


def load_traces(
    out_dir: str | Path, seed: int | None = None
) -> dict[tuple[str, str, str], dict[str, np.ndarray]]:
    """The time series in ``out_dir/traces`` of one seed per (scenario, configuration,
    driver): ``seed``, or the lowest seed present when None. Files of other names are
    ignored."""

    chosen: dict[tuple[str, str, str], tuple[int, Path]] = {}
    for p in sorted((Path(out_dir) / "traces").glob("*.npz")):
        parts = p.stem.split("__")
        m = _SEED.fullmatch(parts[-1])
        if len(parts) != 4 or m is None:
            continue
        group = (parts[0], unquote(parts[1]), parts[2])
        s = int(m[1])
        if (seed is None or s == seed) and (group not in chosen or s < chosen[group][0]):
            chosen[group] = (s, p)
    out = {}
    for group, (_, p) in sorted(chosen.items()):
        out[group] = load_npz(p)
    return out


def load_npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a run's .npz (trace or aero spectra); OutputPathError naming the file
    and the fix if it cannot be read (truncated, overwritten, a flipped byte)."""
    import numpy as np

    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise OutputPathError(
            f"{path}: unreadable run file ({type(err).__name__}: {err}); delete it and rerun "
            "the same command: the run is repeated and its file written again"
        ) from None


__all__ = [
    "NAME_MAX",
    "SERIES",
    "OutputPathError",
    "TRACE_CHANNELS",
    "keeps_series",
    "load_npz",
    "load_traces",
    "out_path",
    "run_file_name",
    "save_trace",
    "trace_path",
]
