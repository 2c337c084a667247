"""Run a block with single-threaded OpenBLAS (what ``threadpoolctl`` does, without it).

The identification does many small dense products on tall matrices (n ~ 1e4-1e5, a few
columns). Threaded OpenBLAS gains nothing there and, on a loaded machine, loses 10-50x to
thread start-up and spinning. :func:`single_threaded_blas` sets every loaded OpenBLAS to one
thread and restores the previous count afterwards; where no OpenBLAS is found it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import sys
from collections.abc import Iterator

_NAMES = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


def _handles() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    if not sys.platform.startswith("linux"):
        return []
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln and ".so" in ln})
    except OSError:
        return []
    out = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for get, set_ in _NAMES:
            g, s = getattr(lib, get, None), getattr(lib, set_, None)
            if g is not None and s is not None:
                out.append((g, s))
                break
    return out


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    handles = _handles()
    saved = []
    for g, s in handles:
        try:
            saved.append((s, int(g())))
            s(1)
        except Exception:  # noqa: BLE001 - never let a tuning hook break the computation
            continue
    try:
        yield
    finally:
        for s, n in saved:
            with contextlib.suppress(Exception):
                s(n)
