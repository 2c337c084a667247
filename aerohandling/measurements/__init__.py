"""Measured data: bundles (``aerohandling-measurement/1``, ``data/FORMAT.md``) read and written
with validation. Layer: above ``aerohandling.core`` only."""

from .bundle import (
    Bundle,
    BundleError,
    Run,
    bundle_paths,
    check_identifiable,
    load_bundle,
    write_bundle,
)

__all__ = [
    "Bundle",
    "BundleError",
    "Run",
    "bundle_paths",
    "check_identifiable",
    "load_bundle",
    "write_bundle",
]
