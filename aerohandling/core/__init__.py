"""The foundation every other layer may use: validated parameter files, argument types,
atomic file writes (``files``) and signal measures shared across layers (``signals``).

Imports nothing else of aerohandling (the bottom of the layer contract in ``pyproject.toml``).
"""
