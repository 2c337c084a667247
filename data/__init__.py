"""Shipped measurement bundles (package data; formats and sources in ``README.md`` here)."""

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent


def data_path(*parts: str) -> Path:
    """Path of a shipped data file, e.g. ``data_path("examples", "x.csv.gz")``."""
    return DATA_DIR.joinpath(*parts)
