"""lgcf: track-following servo toolkit for a Lunar Gravity Compensation Facility."""

__version__ = "0.1.0"  # the only place the version is written (pyproject.toml reads it)
