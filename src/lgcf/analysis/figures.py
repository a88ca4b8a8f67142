"""Figures of a run in the layout of the paper's Fig. 9-12: per axis the position against the rover's,
the tracking error dP and the axis speed; for a 2-D path also the XY track and the combined dP."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fileio import atomic_write  # noqa: E402

AXIS_LABEL = {"crane": ("X", "x"), "trolley": ("Y", "y")}


def moving_axes(signals: dict, tol_m: float = 1e-6) -> list[str]:
    """Axes along which the rover moves (the others are left out of the figure, like Fig. 9-10)."""
    out = []
    for name, (_, c) in AXIS_LABEL.items():
        r = signals[f"rover_{c}_m"]
        if np.ptp(r) > tol_m:
            out.append(name)
    return out or ["crane"]


def plot_runs(runs: dict, out_png, title: str = "") -> None:
    """``runs``: {label: signals}; writes a PNG comparing them (position, error, speed per moving axis)."""
    first = next(iter(runs.values()))
    axes_names = moving_axes(first)
    planar = len(axes_names) == 2
    rows = 3 if not planar else 4
    fig, ax = plt.subplots(rows, len(axes_names), figsize=(6 * len(axes_names), 2.6 * rows), squeeze=False)
    for j, name in enumerate(axes_names):
        upper, c = AXIS_LABEL[name]
        t = first["t_s"]
        ax[0, j].plot(t, first[f"rover_{c}_m"], "k--", lw=1.2, label="Reference (rover)")
        for label, s in runs.items():
            ax[0, j].plot(s["t_s"], s[f"{name}_position_m"], lw=1, label=label)
            ax[1, j].plot(s["t_s"], s[f"{name}_error_m"], lw=1, label=label)
            ax[2, j].plot(s["t_s"], s[f"{name}_speed_mps"], lw=1, label=label)
        ax[0, j].set_ylabel(f"{upper} (m)")
        ax[1, j].set_ylabel(f"dP_{c} (m)")
        ax[2, j].set_ylabel(f"v_u{c} (m/s)")
        ax[2, j].set_xlabel("t (s)")
        ax[0, j].set_title(f"{name} ({upper})")
        ax[0, j].legend(fontsize=7)
    if planar:
        ax[3, 0].plot(first["rover_x_m"], first["rover_y_m"], "k--", lw=1.2, label="Reference (rover)")
        for label, s in runs.items():
            ax[3, 0].plot(s["crane_position_m"], s["trolley_position_m"], lw=1, label=label)
            ax[3, 1].plot(s["t_s"], s["error_m"], lw=1, label=label)
        ax[3, 0].set_xlabel("X (m)")
        ax[3, 0].set_ylabel("Y (m)")
        ax[3, 0].set_aspect("equal", adjustable="datalim")
        ax[3, 1].set_xlabel("t (s)")
        ax[3, 1].set_ylabel("dP (m)")
        ax[3, 0].legend(fontsize=7)
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    atomic_write(out_png, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
