"""The foundation every other layer may use: validated parameter files and argument types.

Imports nothing else of aerohandling (the bottom of the layer contract in ``pyproject.toml``).
"""
