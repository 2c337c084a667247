"""aerohandling: driver-in-the-loop handling evaluation with unsteady aerodynamic loads."""

from __future__ import annotations

import functools


@functools.cache
def _version() -> str:
    # importlib.metadata costs ~70 modules: only read it when the version is asked for
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aerohandling")
    except PackageNotFoundError:  # running from a source tree without installation
        return "0.0.0+source"


def __getattr__(name: str) -> str:
    if name == "__version__":
        return _version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["__version__"]
