"""aerohandling: driver-in-the-loop handling evaluation with unsteady aerodynamic loads."""

# the one place of the version: pyproject.toml reads it ([tool.setuptools.dynamic]), so that
# `aerohandling --version` needs no importlib.metadata (~70 modules) at run time
__version__ = "0.1.0"

__all__ = ["__version__"]
