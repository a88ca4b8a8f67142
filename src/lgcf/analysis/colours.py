"""One colour per position controller, the same in every figure (matplotlib) and interactive plot (plotly)."""

from __future__ import annotations

from ..position.registry import CONTROLLERS

# matplotlib's tab10, which plotly's default sequence also is: a controller takes the colour of its place in
# the registry (a controller registered later takes the next one)
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")


def controller_colour(name: str) -> str | None:
    """The colour of controller ``name`` (hex), None for a name that is not a controller (the plotting
    library's own sequence then chooses)."""
    names = list(CONTROLLERS)
    return PALETTE[names.index(name) % len(PALETTE)] if name in names else None
