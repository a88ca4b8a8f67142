"""Summary of a sweep from its run records alone: statistics, worst runs, events, ``runs.csv``, figures and
the report (``report.md``, ``report.html``: the look of every lgcf report, :mod:`lgcf.analysis.document`)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

import lgcf

from ...analysis.colours import controller_colour
from ...analysis.document import Document, Image, Plot, Section, Table, Verdict, html_page, markdown
from ...events import read_events
from ...fileio import atomic_write, atomic_write_text, json_text
from .scenario import Distribution, SweepScenario, param_field

SUMMARY_FORMAT_VERSION = 1
N_WORST = 10
N_MARKED = 5
OUTPUT_FILES = {"summary": "summary.json", "table": "runs.csv", "histograms": "sweep_hist.png",
                "scatter": "sweep_scatter.png", "report_md": "report.md", "report_html": "report.html"}
N_INTERACTIVE = 6  # interactive scatter plots of the report: the first distributions
# the statistics the report tabulates: metric, label, unit, format
REPORT_METRICS = (("max_error_m", "max dP", "m", "{:.4f}"), ("rms_error_m", "RMS dP", "m", "{:.4f}"),
                  ("eps_h", "eps_h (Eq. 41)", "", "{:.4f}"), ("eps_v", "eps_v (Eq. 42)", "", "{:.2e}"),
                  ("constraint_violations", "constraint violations", "steps", "{:.0f}"))


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def record_text(obj) -> str:
    """The text of ``summary.json``."""
    return json_text(obj, indent=1, sort_keys=True) + "\n"


def scalar_metrics(records) -> list[str]:
    """Names of the top-level numeric metrics of the successful runs (sorted)."""
    names = set()
    for r in records:
        if r["status"] == "ok":
            names.update(k for k, v in r["metrics"].items() if v is None or _is_number(v))
    return sorted(names)


def statistics(values) -> dict:
    """min, median, p95, mean, max and count of the finite ``values`` (None where there are none)."""
    x = np.array([v for v in values if v is not None], dtype=float)
    if x.size == 0:
        return {"n": 0, "min": None, "median": None, "p95": None, "mean": None, "max": None}
    return {"n": int(x.size), "min": float(x.min()), "median": float(np.median(x)),
            "p95": float(np.percentile(x, 95)), "mean": float(x.mean()), "max": float(x.max())}


def event_kinds(record: dict) -> list[str]:
    """Kinds of the time-stamped events of a run (supervisor trip and standstill, faults, ...), their text
    sorted."""
    return sorted({e.kind.value for e in read_events(record.get("metrics", {}).get("events") or [])})


def event_runs(records) -> dict:
    """{event kind: {"runs": count, "indices": [...]}} over the successful runs."""
    out: dict = {}
    for r in records:
        if r["status"] == "ok":
            for kind in event_kinds(r):
                out.setdefault(kind, []).append(r["index"])
    return {k: {"runs": len(v), "indices": v} for k, v in sorted(out.items())}


def _or_inf(value) -> float:
    """A metric for ranking: a non-finite one (stored as None) ranks as the worst."""
    return math.inf if value is None else value


def violation_runs(ok: list, key: str) -> dict:
    """The runs among ``ok`` whose count ``key`` (``constraint_violations``: on the command;
    ``constraint_violations_axis``: on the physical axis; docs/duty.md) is above 0, and the counts' total."""
    violating = [r for r in ok if (r["metrics"].get(key) or 0) > 0]
    return {"runs_with_violations": len(violating), "total": int(sum(r["metrics"].get(key) or 0 for r in ok)),
            "runs": [r["index"] for r in violating]}


def summarize(records, scenario: SweepScenario) -> dict:
    """The content of ``summary.json`` from the run records (ordered by index) alone."""
    ok = [r for r in records if r["status"] == "ok"]
    failed = [{"index": r["index"], "seed": r["seed"], "error": r["error"]} for r in records
              if r["status"] == "error"]
    metrics = {name: statistics([r["metrics"].get(name) for r in ok]) for name in scalar_metrics(records)}
    ranked = sorted(ok, key=lambda r: (-_or_inf(r["metrics"]["max_error_m"]), r["index"]))
    worst = [{"index": r["index"], "seed": r["seed"], "max_error_m": r["metrics"]["max_error_m"],
              "rms_error_m": r["metrics"]["rms_error_m"],
              "constraint_violations": r["metrics"].get("constraint_violations"), "values": r["values"]}
             for r in ranked[:N_WORST]]
    fp = scenario.fingerprint()
    return {
        "format_version": SUMMARY_FORMAT_VERSION,
        "lgcf_version": lgcf.__version__,
        "scenario": {k: fp[k] for k in ("path", "controller", "fidelity", "seed", "vary_seed", "distributions")},
        "runs": len(records),
        "ok": len(ok),
        "failed": len(failed),
        "failed_runs": failed,
        "metrics": metrics,
        "violations": violation_runs(ok, "constraint_violations"),
        "violations_axis": violation_runs(ok, "constraint_violations_axis"),
        "events": event_runs(records),
        "worst_runs": worst,
        "files": {**OUTPUT_FILES, "runs": "runs/"},
    }


def runs_table(records, params: list[str], metrics: list[str]) -> str:
    """CSV text: one row per run (index, seed, status, drawn values, scalar metrics, event kinds, error)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["index", "seed", "status", *params, *metrics, "events", "error"])
    for r in records:
        m = r.get("metrics", {})
        writer.writerow([r["index"], r["seed"], r["status"], *(r["values"][p] for p in params),
                         *("" if m.get(k) is None else repr(m[k]) for k in metrics), ";".join(event_kinds(r)),
                         r.get("error", "")])
    return buf.getvalue()


def write_outputs(out: Path, records, summary: dict, scenario: SweepScenario) -> None:
    """summary.json, runs.csv, the two figures and the report (:data:`OUTPUT_FILES`) in ``out``, each
    atomically."""
    params = [d.param for d in scenario.distributions]
    atomic_write_text(out / OUTPUT_FILES["table"], runs_table(records, params, scalar_metrics(records)))
    plot_histograms(records, summary, out / OUTPUT_FILES["histograms"])
    plot_scatter(records, summary, scenario.distributions, out / OUTPUT_FILES["scatter"])
    doc = document(records, summary, scenario, out)
    atomic_write_text(out / OUTPUT_FILES["report_md"], markdown(doc, OUTPUT_FILES["report_html"]))
    atomic_write_text(out / OUTPUT_FILES["report_html"], html_page(doc))
    atomic_write_text(out / OUTPUT_FILES["summary"], record_text(summary))


def value_text(value, unit: str = "") -> str:
    """A drawn value as one reads it: a number to 4 significant digits (all its integer digits, no exponent
    below 1e15) with its unit, a choice as it is."""
    if isinstance(value, float) and math.isfinite(value):
        digits = max(4, math.floor(math.log10(abs(value))) + 1) if value else 4
        text = f"{value:.{min(digits, 15)}g}"
    else:
        text = str(value)
    return f"{text} {unit}".rstrip()


def param_unit(scenario: SweepScenario, param: str) -> str:
    """The unit of the swept parameter ``param`` ("" for none)."""
    return param_field(scenario.base, param)[1].get("unit", "")


def values_text(values: dict, units: dict) -> str:
    """A run's drawn values: ``name = value unit`` for each, separated by commas."""
    return ", ".join(f"{k} = {value_text(v, units.get(k, ''))}" for k, v in values.items())


def distribution_text(d: Distribution, unit: str) -> str:
    """How a distribution draws, in words."""
    if d.kind == "choice":
        return "one of " + ", ".join(value_text(v, unit) for v in d.values)
    if d.kind == "uniform":
        return f"uniform in [{value_text(d.low, unit)}, {value_text(d.high, unit)}]"
    return f"base value x (1 + uniform in [{d.low:g}, {d.high:g}])"


def document(records, summary: dict, scenario: SweepScenario, out: Path) -> Document:
    """The sweep's report: scenario, statistics, worst runs, events, failures and the figures."""
    units = {d.param: param_unit(scenario, d.param) for d in scenario.distributions}
    sc = summary["scenario"]
    setting = [["path", str(sc["path"])], ["controller", sc["controller"]], ["fidelity", sc["fidelity"]],
               ["runs", str(summary["runs"])], ["master seed", str(sc["seed"])],
               ["run seeds", "drawn per run" if sc["vary_seed"] else "the master seed for every run"]]
    stats = [[label + (f" ({unit})" if unit else ""), str(st["n"]),
              *(fmt.format(st[q]) if st[q] is not None else "-" for q in ("min", "median", "p95", "mean", "max"))]
             for key, label, unit, fmt in REPORT_METRICS if (st := summary["metrics"].get(key)) and st["n"]]
    v = summary["violations"]
    worst = [[str(w["index"]), str(w["seed"]), "-" if w["max_error_m"] is None else f"{w['max_error_m']:.4f}",
              "-" if w["rms_error_m"] is None else f"{w['rms_error_m']:.4f}",
              Verdict(str(w["constraint_violations"] or 0), not w["constraint_violations"]),
              *(value_text(w["values"][d.param]) for d in scenario.distributions)]
             for w in summary["worst_runs"]]
    sections = [
        Section("Scenario", [
            Table("What every run shares", ["setting", "value"], setting),
            Table("What each run draws", ["parameter", "unit", "drawn", "acts on"],
                  [[d.param, units[d.param] or "-", distribution_text(d, units[d.param]),
                    "the true plant only" if d.target == "plant" else "plant and controllers' model"]
                   for d in scenario.distributions])]),
        Section("Results", [
            Table("Over the successful runs", ["figure", "runs", "min", "median", "p95", "mean", "max"], stats),
            Table("Runs", ["outcome", "runs"], [
                ["ok", Verdict(str(summary["ok"]), True)],
                ["failed (an error; listed below)", Verdict(str(summary["failed"]), summary["failed"] == 0)],
                ["with constraint violations", Verdict(f"{v['runs_with_violations']} ({v['total']} steps)",
                                                        v["runs_with_violations"] == 0)],
                *([f"with the event '{kind}'", str(e["runs"])] for kind, e in summary["events"].items())])]),
        Section("Worst runs", [
            f"The {len(worst)} runs of the largest max dP, worst first, with what each drew "
            "(runs.csv has every run).",
            Table("Worst runs", ["run", "seed", "max dP (m)", "RMS dP (m)", "violations",
                                 *(d.param + (f" ({units[d.param]})" if units[d.param] else "")
                                   for d in scenario.distributions)], worst)]),
    ]
    if summary["failed_runs"]:
        sections.append(Section("Failed runs", [
            Table("Runs that raised an error", ["run", "seed", "error"],
                  [[str(f["index"]), str(f["seed"]), Verdict(f["error"], False)] for f in summary["failed_runs"]])]))
    plots = [scatter_plot(records, summary, d, units[d.param], f"scatter-{n}")
             for n, d in enumerate(scenario.distributions[:N_INTERACTIVE])]
    sections.append(Section("Figures", [
        *plots,
        Image(f"Histograms of max dP and RMS dP ({OUTPUT_FILES['histograms']})", str(out / OUTPUT_FILES["histograms"])),
        Image(f"max dP against each drawn value and the run seed ({OUTPUT_FILES['scatter']})",
              str(out / OUTPUT_FILES["scatter"]))]))
    title = (f"lgcf sweep: path {Path(str(sc['path'])).name}, {sc['controller']}, {sc['fidelity']} fidelity, "
             f"{summary['runs']} runs")
    return Document(title, f"lgcf {summary['lgcf_version']}; {summary['ok']} of {summary['runs']} runs ok", sections)


def scatter_plot(records, summary: dict, dist: Distribution, unit: str, plot_id: str) -> Plot:
    """Interactive: max dP of each successful run against its drawn value of ``dist`` (hover: the run)."""
    import plotly.graph_objects as go

    ok = [r for r in records if r["status"] == "ok" and r["metrics"]["max_error_m"] is not None]
    worst = {w["index"] for w in summary["worst_runs"][:N_MARKED]}
    colour = controller_colour(summary["scenario"]["controller"])
    traces = []
    for marked in (False, True):
        mine = [r for r in ok if (r["index"] in worst) == marked]
        traces.append(go.Scatter(
            x=[r["values"][dist.param] for r in mine], y=[r["metrics"]["max_error_m"] for r in mine], mode="markers",
            name=f"worst {N_MARKED}" if marked else "runs",
            marker={"color": "#000000" if marked else colour, "size": 9 if marked else 6,
                    "symbol": "diamond" if marked else "circle"},
            text=[f"run {r['index']} (seed {r['seed']})<br>{dist.param} = {value_text(r['values'][dist.param], unit)}"
                  f"<br>max dP {r['metrics']['max_error_m']:.4f} m" for r in mine],
            hovertemplate="%{text}<extra></extra>"))
    fig = go.Figure(traces)
    axis_title = dist.param + (f" ({unit})" if unit else "")
    fig.update_layout(title=f"max dP against {dist.param}", xaxis_title=axis_title, yaxis_title="max dP (m)",
                      height=360, margin={"t": 40})
    if dist.kind == "choice":
        fig.update_xaxes(type="category")
    return Plot(f"max dP of each run against its {dist.param} (hover for the run)", fig, plot_id)


def _title(summary: dict, what: str) -> str:
    s = summary["scenario"]
    return (f"sweep: path {Path(s['path']).name}, {s['controller']}, {s['fidelity']}, {summary['ok']} of "
            f"{summary['runs']} runs ok: {what}")


def plot_histograms(records, summary: dict, png: Path) -> None:
    """Histograms of max dP and RMS dP over the successful runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in zip(axes, ("max_error_m", "rms_error_m"), ("max dP (m)", "RMS dP (m)"), strict=True):
        x = [r["metrics"][key] for r in records if r["status"] == "ok" and r["metrics"][key] is not None]
        ax.hist(x, bins=max(5, min(50, int(math.sqrt(len(x) or 1)) * 2)),
                color=controller_colour(summary["scenario"]["controller"]) or "tab:blue", alpha=0.8)
        st = summary["metrics"].get(key)
        if st and st["n"]:
            for q, style in (("median", "-"), ("p95", "--"), ("max", ":")):
                ax.axvline(st[q], color="k", ls=style, lw=1, label=f"{q} {st[q]:.4f} m")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    fig.suptitle(_title(summary, "distributions of max dP and RMS dP"))
    fig.tight_layout()
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)


def plot_scatter(records, summary: dict, distributions, png: Path) -> None:
    """max dP against each swept parameter and the run seed, the worst runs marked and numbered."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in records if r["status"] == "ok" and r["metrics"]["max_error_m"] is not None]
    panels = [*distributions, None]
    cols = min(3, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.5 * cols, 3.5 * rows), squeeze=False)
    worst = {w["index"] for w in summary["worst_runs"][:N_MARKED]}
    y = np.array([r["metrics"]["max_error_m"] for r in ok])
    marked = np.array([r["index"] in worst for r in ok], dtype=bool)
    for ax, dist in zip(axes.flat, panels, strict=False):
        x = np.array([_abscissa(r, dist) for r in ok], dtype=float)
        ax.scatter(x[~marked], y[~marked], s=8, alpha=0.6,
                   color=controller_colour(summary["scenario"]["controller"]) or "tab:blue")
        ax.scatter(x[marked], y[marked], s=18, color="black", marker="D", label=f"worst {N_MARKED}")
        for r, xi, yi in zip(ok, x, y, strict=True):
            if r["index"] in worst:
                ax.annotate(str(r["index"]), (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if dist is not None and not all(_is_number(v) for v in dist.values or (0,)):
            ax.set_xticks(range(len(dist.values)), [str(v) for v in dist.values])
        ax.set_xlabel("run seed" if dist is None else dist.param)
        ax.set_ylabel("max dP (m)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(_title(summary, "max dP against each drawn value"))
    fig.tight_layout()
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)


def _abscissa(record: dict, dist: Distribution | None) -> float:
    """The run's seed (``dist`` None) or drawn value; a non-numeric choice is placed at its index."""
    if dist is None:
        return float(record["seed"])
    value = record["values"][dist.param]
    return float(value) if _is_number(value) else float(dist.values.index(value))

