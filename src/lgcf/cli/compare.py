"""``lgcf compare``: runs side by side: their signals overlaid and their metrics with the differences from the
first run, as one self-contained HTML page (``--out``) and, with ``--json``, on stdout.

Every numeric metric the runs share is compared (``max_error_m``, ``crane.rms_error_m``,
``trolley.violations.speed``, ...); a metric a run lacks is null there. The page overlays per axis the
position (with the first run's rover), dP, the speed, and the combined dP, each run on its own time base.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import LgcfError
from .common import add_force_option, output_file, print_json


def register(subparsers) -> None:
    p = subparsers.add_parser("compare", help="overlay runs' signals and set their metrics side by side")
    p.add_argument("runs", nargs="+", metavar="RUN.npz", help="two or more run files of lgcf simulate")
    p.add_argument("--out", default="out/compare.html", metavar="FILE.html",
                   help="the HTML page to write (default ./out/compare.html)")
    add_force_option(p)
    p.add_argument("--json", action="store_true", help="print the runs and the metrics with differences as JSON")
    p.set_defaults(func=run)


def numeric_metrics(metrics: dict, prefix: str = "") -> dict:
    """The numeric leaves of ``metrics`` by dotted key (``crane.max_error_m``); lists and text are left out."""
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update(numeric_metrics(value, f"{prefix}{key}."))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[f"{prefix}{key}"] = float(value)
    return out


def metric_table(results: list) -> dict:
    """{key: {"values": [per run], "differences": [value - the first run's, None for the first]}} over every
    numeric metric of any run, in the first run's order."""
    flat = [numeric_metrics(r.metrics) for r in results]
    keys = list(dict.fromkeys(k for f in flat for k in f))
    table = {}
    for key in keys:
        values = [f.get(key) for f in flat]
        base = values[0]
        diffs = [None] + [None if v is None or base is None else v - base for v in values[1:]]
        table[key] = {"values": values, "differences": diffs}
    return table


def labels(files: list[Path]) -> list[str]:
    """Each run's label: its file's stem, with its folder where stems repeat."""
    stems = [f.stem for f in files]
    return [f"{f.parent.name}/{f.stem}" if stems.count(f.stem) > 1 else f.stem for f in files]


def _xy(t, y) -> dict:
    from ..analysis.figures_run import envelope

    t, y = envelope(t, y)
    return {"x": t, "y": y}


def with_drive_signals(signals: dict) -> dict:
    """``signals`` and, at drive fidelity, per axis the largest motor current |i| of its motors (A) and their
    summed torque (N m) at each step (``<axis>_motor_current_max_a``, ``<axis>_motor_torque_sum_nm``)."""
    import numpy as np

    out = dict(signals)
    for axis in ("crane", "trolley"):
        currents = [v for k, v in signals.items() if k.startswith("motor") and k.endswith(f"_{axis}_current_a")]
        torques = [v for k, v in signals.items() if k.startswith("motor") and k.endswith(f"_{axis}_torque_nm")]
        if currents:
            out[f"{axis}_motor_current_max_a"] = np.max(currents, axis=0)
        if torques:
            out[f"{axis}_motor_torque_sum_nm"] = np.sum(torques, axis=0)
    return out


def overlay_figure(results: list, names: list[str]):
    """Per axis position, dP and speed, where every run has them its motors' largest current and summed torque,
    and the combined dP of every run, overlaid (plotly; each trace's :func:`~lgcf.analysis.figures_run.envelope`)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    signals = [with_drive_signals(r.signals) for r in results]
    rows = [("position", "{axis}_position_m", "m"), ("dP", "{axis}_error_m", "m"), ("speed", "{axis}_speed_mps", "m/s")]
    rows += [(what, key, unit) for what, key, unit in (("largest motor |i|", "{axis}_motor_current_max_a", "A"),
                                                       ("summed motor torque", "{axis}_motor_torque_sum_nm", "N m"))
             if all(key.format(axis=a) in s for s in signals for a in ("crane", "trolley"))]
    titles = [f"{axis}: {what} ({unit})" for what, _, unit in rows for axis in ("crane", "trolley")]
    fig = make_subplots(rows=len(rows) + 1, cols=2, shared_xaxes=True, vertical_spacing=0.05,
                        subplot_titles=[*titles, "combined dP (m)", ""])
    colors = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
    first = results[0].signals
    for j, c in enumerate(("x", "y"), 1):
        fig.add_trace(go.Scatter(**_xy(first["t_s"], first[f"rover_{c}_m"]), name=f"rover ({names[0]})",
                                   line={"color": "black", "dash": "dash", "width": 1}, showlegend=j == 1,
                                   legendgroup="rover"), row=1, col=j)
    for n, (s, name) in enumerate(zip(signals, names, strict=True)):
        color = colors[n % len(colors)]
        for i, (_, key, unit) in enumerate(rows, 1):
            for j, axis in enumerate(("crane", "trolley"), 1):
                fig.add_trace(go.Scatter(**_xy(s["t_s"], s[key.format(axis=axis)]), name=name, legendgroup=name,
                                           showlegend=i == 1 and j == 1, line={"color": color, "width": 1},
                                           hovertemplate=f"{name}: %{{y:.4g}} {unit}<br>t = %{{x:.3f}} s"
                                                         "<extra></extra>"), row=i, col=j)
        fig.add_trace(go.Scatter(**_xy(s["t_s"], s["error_m"]), name=name, legendgroup=name, showlegend=False,
                                   line={"color": color, "width": 1},
                                   hovertemplate=f"{name}: %{{y:.4g}} m<br>t = %{{x:.3f}} s<extra></extra>"),
                      row=len(rows) + 1, col=1)
    fig.update_xaxes(title_text="t (s)", row=len(rows) + 1)
    fig.update_layout(height=230 * (len(rows) + 1), hovermode="closest", margin={"l": 60, "r": 20, "t": 40, "b": 40})
    return fig


def _number(v) -> str:
    return "" if v is None else f"{v:.6g}"


def compare_page(results: list, names: list[str], table: dict) -> str:
    """The comparison as one self-contained HTML page (:func:`lgcf.analysis.document.html_page`)."""
    from ..analysis.document import Document, Plot, Section, Table, html_page

    runs = Table("the runs", ["run", "path", "controller", "fidelity", "sensors", "seed", "events"],
                 [[n, str(r.meta.get("path")), str(r.meta.get("controller")), str(r.meta.get("fidelity")),
                   "+".join(r.meta.get("sensors", ())), str(r.meta.get("seed")), str(len(r.metrics.get("events", ())))]
                  for r, n in zip(results, names, strict=True)])
    header = ["metric", *names, *(f"{n} - {names[0]}" for n in names[1:])]
    rows = [[key, *map(_number, t["values"]), *map(_number, t["differences"][1:])] for key, t in table.items()]
    metrics = Table(f"metrics side by side, differences from {names[0]}", header, rows)
    plot = Plot("signals overlaid: per axis position (the first run's rover dashed), dP, speed and, at drive fidelity, "
                "the motors' largest current and summed torque; the combined dP",
                overlay_figure(results, names), "overlay")
    title = "lgcf compare: " + " vs ".join(names)
    doc = Document(title, f"{len(results)} runs", [Section("runs", [runs]), Section("metrics", [metrics]),
                                                   Section("signals", [plot])])
    return html_page(doc)


def run(args) -> int:
    from ..fileio import atomic_write_text
    from ..sim.results import load_result

    if len(args.runs) < 2:
        raise LgcfError(f"RUN.npz: {len(args.runs)} run file given, compare needs at least 2")
    out = output_file(args.out)
    if out.exists() and not args.force:
        raise LgcfError(f"--out {out}: exists (an earlier comparison's); pass --force to replace it, or choose "
                        "another --out")
    files = [Path(f) for f in args.runs]
    results = [load_result(f) for f in files]
    names = labels(files)
    table = metric_table(results)
    atomic_write_text(out, compare_page(results, names, table))
    if args.json:
        print_json({"runs": [{"file": str(f), "label": n, **{k: r.meta.get(k) for k in
                                                           ("path", "controller", "fidelity", "seed", "sensors")}}
                             for f, n, r in zip(files, names, results, strict=True)],
                    "metrics": table, "files": {"page": str(out)}})
        return 0
    for n, (name, f) in enumerate(zip(names, files, strict=True), 1):
        print(f"[{n}] {name} ({f})")
    width = max(map(len, table), default=0) + 2
    print(f"{'metric':{width}s}" + "".join(f"{f'[{n}] (- [1])' if n > 1 else '[1]':>24s}"
                                            for n in range(1, len(names) + 1)))
    for key, t in table.items():
        cells = [_number(v) + (f" ({d:+.3g})" if d is not None else "") for v, d in
                 zip(t["values"], t["differences"], strict=True)]
        print(f"{key:{width}s}" + "".join(f"{c:>24s}" for c in cells))
    print(f"wrote {out}")
    return 0
