"""The version of modboat-verify, written only here (pyproject.toml reads it: setuptools dynamic version)."""

__version__ = "0.1.0"
