"""One run as a drives engineer reads it: per axis (crane X, trolley Y) the position against the rover's, dP,
the speed and its command, the acceleration against its limits (Eq. 17-18 and what the drives give), at drive
fidelity each motor's current |i| against the Eq. 7 limit and its torque against the torque at that limit, the combined
dP and the planar bridge's skew; events as vertical lines, fault windows shaded. The same panels are drawn as a
PNG (:func:`plot_run`) and as an interactive plotly figure (:func:`run_figure`, for :func:`run_page`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import FacilityParams
from ..params.derived import drive_accel_limit_mps2

AXIS_COORD = {"crane": ("X", "x"), "trolley": ("Y", "y")}


@dataclass(frozen=True)
class Trace:
    """One line of a panel: its label and values over ``t`` (s)."""

    label: str
    t: np.ndarray
    y: np.ndarray
    dashed: bool = False


@dataclass(frozen=True)
class Panel:
    """A panel: its title, y label (with the unit), lines and limit lines (value, label; drawn at +/- value
    when ``symmetric``)."""

    title: str
    ylabel: str
    traces: list
    limits: list = field(default_factory=list)
    symmetric: bool = True


@dataclass(frozen=True)
class Window:
    """A fault's window: its label and [start_s, end_s] (s; a fault without an end lasts to the run's end)."""

    label: str
    start_s: float
    end_s: float


def motor_columns(signals: dict, axis: str) -> list[str]:
    """The names of ``axis``'s motor current signals (drive fidelity; none at kinematic fidelity)."""
    return sorted(k for k in signals if k.startswith("motor") and k.endswith(f"_{axis}_current_a"))


def acceleration(t_s: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    """The axis acceleration (m/s^2), the speed's finite difference on the run's time base."""
    return np.gradient(speed_mps, t_s) if len(t_s) > 1 else np.zeros_like(speed_mps)


def _axis_panels(signals: dict, params: FacilityParams, axis: str, drive: bool) -> list[Panel]:
    upper, c = AXIS_COORD[axis]
    t, ax = signals["t_s"], params.axis(axis)
    rows = [
        Panel(f"{axis} ({upper}): position", f"{upper} (m)",
              [Trace(axis, t, signals[f"{axis}_position_m"]), Trace("rover", t, signals[f"rover_{c}_m"], True)]),
        Panel(f"{axis} ({upper}): tracking error", f"dP_{c} (m)", [Trace(f"dP_{c}", t, signals[f"{axis}_error_m"])]),
        Panel(f"{axis} ({upper}): speed", f"v_u{c} (m/s)",
              [Trace("speed", t, signals[f"{axis}_speed_mps"]),
               Trace("command", t, signals[f"{axis}_speed_cmd_mps"], True)],
              [(ax.speed_limit_mps, "speed limit")]),
    ]
    limits = [(ax.accel_limit_mps2, "position-loop limit")]
    if drive:
        limits.append((drive_accel_limit_mps2(ax, params.drive, params.gravity_mps2), "drive limit"))
    rows.append(Panel(f"{axis} ({upper}): acceleration", f"a_u{c} (m/s^2)",
                      [Trace("acceleration", t, acceleration(t, signals[f"{axis}_speed_mps"]))], limits))
    motors = motor_columns(signals, axis)
    if motors:
        m = ax.motor
        names = [k.split("_")[0] for k in motors]
        rows.append(Panel(f"{axis} ({upper}): motor currents", "|i| (A)",
                          [Trace(n, t, signals[k]) for n, k in zip(names, motors, strict=True)],
                          [(m.current_limit_a, "current limit sqrt(2) I_N"), (m.rated_current_a, "rated I_N")],
                          symmetric=False))
        limit = m.torque_constant_nm_per_a * m.current_limit_a
        rows.append(Panel(f"{axis} ({upper}): motor torques", "torque (N m)",
                          [Trace(n, t, signals[k.replace("_current_a", "_torque_nm")])
                           for n, k in zip(names, motors, strict=True)],
                          [(limit, "torque at the current limit")]))
    return rows


def run_panels(signals: dict, params: FacilityParams) -> list[tuple[Panel | None, Panel | None]]:
    """The run's panels as rows of (crane, trolley); the last row holds the combined dP and the skew (None
    for the rigid bridge, which has none)."""
    drive = any(k.endswith("_current_a") for k in signals)
    crane, trolley = (_axis_panels(signals, params, a, drive) for a in ("crane", "trolley"))
    t = signals["t_s"]
    combined = Panel("combined tracking error", "dP (m)", [Trace("dP", t, signals["error_m"])])
    skew = None
    if "skew_m" in signals:
        skew = Panel("bridge skew x_left - x_right", "skew (mm)",
                     [Trace("true", t, 1e3 * signals["skew_m"]),
                      Trace("measured (scales)", t, 1e3 * signals["skew_measured_m"], True)],
                     [(1e3 * params.supervisor.skew_warning_m, "skew warning")])
    return [*zip(crane, trolley, strict=True), (combined, skew)]


PAGE_POINTS = 1500  # points of a page's trace at most: every bucket's min and max (the peaks stay)


def envelope(t: np.ndarray, y: np.ndarray, n_max: int = PAGE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` cut to at most ``n_max`` points keeping each bucket's minimum and maximum in time order, so a
    plot of it shows every peak (the page stays light enough to open at once)."""
    if len(y) <= n_max:
        return t, y
    k = -(-2 * len(y) // n_max)
    cut = len(y) // k * k
    blocks = y[:cut].reshape(-1, k)
    lo, hi = np.argmin(blocks, axis=1), np.argmax(blocks, axis=1)
    first, second = np.minimum(lo, hi), np.maximum(lo, hi)
    idx = (np.arange(len(blocks)) * k)[:, None] + np.stack([first, second], axis=1)
    idx = np.concatenate([idx.ravel(), np.arange(cut, len(y))])
    return t[idx], y[idx]


def _limit_lines(p: Panel):
    for value, label in p.limits:
        for sign in ((1, -1) if p.symmetric else (1,)):
            yield sign * value, label if sign > 0 else None


def plot_run(signals: dict, params: FacilityParams, events: list, windows: list, out_png, title: str) -> None:
    """The run's panels (:func:`run_panels`) as a PNG; ``events`` the run's event dicts (vertical lines),
    ``windows`` its faults' :class:`Window` (shaded)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..fileio import atomic_write

    rows = run_panels(signals, params)
    fig, axs = plt.subplots(len(rows), 2, figsize=(13, 2.3 * len(rows)), sharex=True, squeeze=False)
    for i, row in enumerate(rows):
        for j, p in enumerate(row):
            a = axs[i, j]
            if p is None:
                a.set_axis_off()
                continue
            for tr in p.traces:
                a.plot(tr.t, tr.y, "--" if tr.dashed else "-", lw=1, label=tr.label)
            for value, label in _limit_lines(p):
                a.axhline(value, color="r", lw=0.7, ls=":", label=label)
            for w in windows:
                a.axvspan(w.start_s, w.end_s, color="orange", alpha=0.15)
            for e in events:
                a.axvline(e["t_s"], color="purple", lw=0.7, alpha=0.7)
            a.set_title(p.title, fontsize=9)
            a.set_ylabel(p.ylabel)
            a.grid(True, alpha=0.3)
            a.legend(fontsize=6, loc="best")
    for a in axs[-1]:
        a.set_xlabel("t (s)")
    marks = [f"{e['t_s']:.2f} s {e['event']}" for e in events[:6]] + [f"{w.label} (shaded)" for w in windows[:3]]
    fig.suptitle(title + ("\nevents: " + "; ".join(marks) if marks else ""), fontsize=10)
    fig.tight_layout()
    atomic_write(out_png, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)


def run_figure(signals: dict, params: FacilityParams, events: list, windows: list, title: str):
    """The run's panels (:func:`run_panels`) as one interactive plotly figure (a shared time axis, hover values
    with units, each trace's :func:`envelope`); events as vertical lines named on hover, fault windows shaded."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows = run_panels(signals, params)
    titles = [p.title if p else "" for row in rows for p in row]
    fig = make_subplots(rows=len(rows), cols=2, shared_xaxes=True, subplot_titles=titles, vertical_spacing=0.03)
    for i, row in enumerate(rows, 1):
        for j, p in enumerate(row, 1):
            if p is None:
                continue
            for tr in p.traces:
                t, y = envelope(tr.t, tr.y)
                fig.add_trace(go.Scatter(x=t, y=y, name=f"{p.title}: {tr.label}", mode="lines",
                                           line={"dash": "dash" if tr.dashed else "solid", "width": 1},
                                           hovertemplate=f"{tr.label}: %{{y:.4g}} {_unit(p.ylabel)}"
                                                         "<br>t = %{x:.3f} s<extra></extra>"),
                              row=i, col=j)
            for value, label in _limit_lines(p):
                fig.add_hline(y=value, line={"color": "red", "width": 1, "dash": "dot"}, row=i, col=j,
                              annotation_text=label or "", annotation_font_size=9)
            for w in windows:
                fig.add_vrect(x0=w.start_s, x1=w.end_s, fillcolor="orange", opacity=0.15, line_width=0, row=i,
                              col=j)
            for e in events:
                fig.add_vline(x=e["t_s"], line={"color": "purple", "width": 1}, row=i, col=j)
            fig.update_yaxes(title_text=p.ylabel, row=i, col=j)
    for e in events:
        fig.add_trace(go.Scatter(x=[e["t_s"]], y=[0], mode="markers", marker={"color": "purple", "symbol": "x"},
                                 name=f"event at {e['t_s']:.3f} s: {e['event']}",
                                 hovertemplate=f"{_event_text(e)}<extra></extra>"), row=len(rows), col=1)
    fig.update_xaxes(title_text="t (s)", row=len(rows))
    fig.update_layout(title=title, height=260 * len(rows), showlegend=False, hovermode="closest",
                      margin={"l": 60, "r": 20, "t": 80, "b": 40})
    return fig


def _unit(ylabel: str) -> str:
    return ylabel[ylabel.rfind("(") + 1:-1] if ylabel.endswith(")") else ""


def _event_text(e: dict) -> str:
    extra = ", ".join(f"{k} {v}" for k, v in e.items() if k not in ("t_s", "event"))
    return f"{e['event']} at {e['t_s']:.3f} s" + (f" ({extra})" if extra else "")


def run_page(signals: dict, params: FacilityParams, events: list, windows: list, title: str, meta: str) -> str:
    """The run as one self-contained HTML page (:func:`lgcf.analysis.document.html_page`: plotly.js inlined,
    nothing fetched): the interactive panels, the events and the fault windows as tables."""
    from .document import Document, Plot, Section, Table, html_page

    items = [Plot("positions, dP, speeds, accelerations against their limits"
                  + (", motor currents and torques" if any(k.endswith("_current_a") for k in signals) else "")
                  + ("; bridge skew" if "skew_m" in signals else ""),
                  run_figure(signals, params, events, windows, title), "run")]
    items.append(Table("events", ["t (s)", "event", "details"],
                       [[f"{e['t_s']:.3f}", e["event"], _event_text(e)] for e in events]) if events
                 else "No events: no trip, no fault, no law left its feasible set.")
    if windows:
        items.append(Table("fault windows (shaded)", ["fault", "start (s)", "end (s)"],
                           [[w.label, f"{w.start_s:g}", f"{w.end_s:g}"] for w in windows]))
    return html_page(Document(title, meta, [Section("the run", items)]))
