"""Figure of a desired path like Fig. 4-7: XY trajectory, position and speed of each axis vs time."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..fileio import atomic_write
from ..params import FacilityParams
from .core import DesiredPath


def plot_path(path: DesiredPath, out_png, params: FacilityParams | None = None) -> Path:
    """Write the figure of ``path`` to ``out_png`` (Agg, no display needed) and return its path.

    Top: the XY trajectory in the field (+/- crane travel by +/- trolley travel, dashed). Below: X_r, Y_r
    and v_rx, v_ry against time.
    """
    params = params or FacilityParams()
    hx, hy = params.crane.travel_m, params.trolley.travel_m
    out = Path(out_png)
    fig = Figure(figsize=(11, 8), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 2, height_ratios=(1.2, 1, 1))
    xy = fig.add_subplot(grid[0, :])
    xy.plot([-hx, hx, hx, -hx, -hx], [-hy, -hy, hy, hy, -hy], "k--", lw=0.8, label="field")
    xy.plot(path.x_m, path.y_m, label="path")
    xy.plot(path.x_m[0], path.y_m[0], "o", label="start")
    xy.set(xlabel="X_r (m)", ylabel="Y_r (m)", title=f"{path.name}: trajectory", aspect="equal",
           xlim=(-1.05 * hx, 1.05 * hx), ylim=(-1.2 * hy, 1.2 * hy))
    xy.legend(loc="upper left", fontsize="small")
    panels = (
        (grid[1, 0], path.x_m, "X_r (m)"), (grid[2, 0], path.vx_mps, "v_rx (m/s)"),
        (grid[1, 1], path.y_m, "Y_r (m)"), (grid[2, 1], path.vy_mps, "v_ry (m/s)"),
    )
    for cell, values, label in panels:
        ax = fig.add_subplot(cell)
        ax.plot(path.t_s, values)
        ax.set(xlabel="t (s)", ylabel=label)
        ax.grid(True)
    return atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
