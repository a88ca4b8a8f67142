"""lgcf: track-following servo toolkit for a Lunar Gravity Compensation Facility."""

__version__ = "0.1.0"
