"""Importing this module runs :func:`aerohandling.core.threads.configure` (once per process):
the first import of every package with numba kernels, so the threading layer, wait policy
and cache dir are set before any kernel is decorated, compiled or run."""

from aerohandling.core.threads import configure

configure()
