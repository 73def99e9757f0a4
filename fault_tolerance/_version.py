"""The package version, in one place (pyproject.toml reads it; JSON outputs report it)."""

__version__ = "0.1.0"
