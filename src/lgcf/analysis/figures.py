"""Figures of a run in the layout of the paper's Fig. 9-12: per axis the position against the rover's,
the tracking error dP and the axis speed; for a 2-D path also the XY track and the combined dP. A run labelled
with a controller's name is drawn in that controller's colour (:mod:`.colours`)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fileio import atomic_write  # noqa: E402
from .colours import controller_colour  # noqa: E402

AXIS_LABEL = {"crane": ("X", "x"), "trolley": ("Y", "y")}


def moving_axes(signals: dict, tol_m: float = 1e-6) -> list[str]:
    """Axes along which the rover moves (the others are left out of the figure, like Fig. 9-10)."""
    out = []
    for name, (_, c) in AXIS_LABEL.items():
        r = signals[f"rover_{c}_m"]
        if np.ptp(r) > tol_m:
            out.append(name)
    return out or ["crane"]


def plot_skew(signals: dict, bridge: dict, out_png, title: str = "") -> None:
    """The planar bridge's skew x_left - x_right (true and as the scales measure it, mm) and the trolley's
    place across the span over a run; ``bridge`` the run's bridge metrics (peak, flange contacts)."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    t = signals["t_s"]
    ax[0].plot(t, 1e3 * signals["skew_m"], lw=1, label="true")
    ax[0].plot(t, 1e3 * signals["skew_measured_m"], lw=0.8, alpha=0.7, label="measured (scales)")
    ax[0].set_ylabel("skew (mm)")
    ax[0].set_title(f"{title}: max |skew| {bridge['max_skew_m'] * 1e3:.2f} mm, "
                    f"flange contacts {bridge['flange_contacts']}", fontsize=9)
    ax[0].legend(fontsize=7)
    ax[1].plot(t, signals["trolley_position_m"], lw=1, label="trolley Y")
    ax[1].plot(t, signals["crane_position_m"], lw=1, label="crane X")
    ax[1].set_ylabel("position (m)")
    ax[1].set_xlabel("t (s)")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    atomic_write(out_png, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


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
            colour = controller_colour(label)
            ax[0, j].plot(s["t_s"], s[f"{name}_position_m"], lw=1, label=label, color=colour)
            ax[1, j].plot(s["t_s"], s[f"{name}_error_m"], lw=1, label=label, color=colour)
            ax[2, j].plot(s["t_s"], s[f"{name}_speed_mps"], lw=1, label=label, color=colour)
        ax[0, j].set_ylabel(f"{upper} (m)")
        ax[1, j].set_ylabel(f"dP_{c} (m)")
        ax[2, j].set_ylabel(f"v_u{c} (m/s)")
        ax[2, j].set_xlabel("t (s)")
        ax[0, j].set_title(f"{name} ({upper})")
        ax[0, j].legend(fontsize=7)
    if planar:
        ax[3, 0].plot(first["rover_x_m"], first["rover_y_m"], "k--", lw=1.2, label="Reference (rover)")
        for label, s in runs.items():
            colour = controller_colour(label)
            ax[3, 0].plot(s["crane_position_m"], s["trolley_position_m"], lw=1, label=label, color=colour)
            ax[3, 1].plot(s["t_s"], s["error_m"], lw=1, label=label, color=colour)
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
