"""Figure of a desired path like Fig. 4-7: XY trajectory, position and speed of each axis vs time."""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .core import DesiredPath


def plot_path(path: DesiredPath, out_png) -> Path:
    """Write the figure of ``path`` to ``out_png`` (Agg, no display needed) and return its path."""
    out = Path(out_png)
    fig = Figure(figsize=(11, 7), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 3)
    xy = fig.add_subplot(grid[:, 0])
    xy.plot(path.x_m, path.y_m)
    xy.plot(path.x_m[0], path.y_m[0], "o", label="start")
    xy.set(xlabel="X_r (m)", ylabel="Y_r (m)", title=f"{path.name}: trajectory", aspect="equal")
    xy.legend()
    panels = (
        (grid[0, 1], path.x_m, "X_r (m)"), (grid[1, 1], path.vx_mps, "v_rx (m/s)"),
        (grid[0, 2], path.y_m, "Y_r (m)"), (grid[1, 2], path.vy_mps, "v_ry (m/s)"),
    )
    for cell, values, label in panels:
        ax = fig.add_subplot(cell)
        ax.plot(path.t_s, values)
        ax.set(xlabel="t (s)", ylabel=label)
        ax.grid(True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    os.replace(tmp, out)
    return out
