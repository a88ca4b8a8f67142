"""Summary of a sweep from its run records alone: statistics, worst runs, events, ``runs.csv``, figures."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

import lgcf

from ...events import read_events
from ...fileio import atomic_write, atomic_write_text, json_text
from .scenario import Distribution, SweepScenario

SUMMARY_FORMAT_VERSION = 1
N_WORST = 10
N_MARKED = 5
OUTPUT_FILES = {"summary": "summary.json", "table": "runs.csv", "histograms": "sweep_hist.png",
                "scatter": "sweep_scatter.png"}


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
    """summary.json, runs.csv and the two figures (:data:`OUTPUT_FILES`) in ``out``, each atomically."""
    params = [d.param for d in scenario.distributions]
    atomic_write_text(out / OUTPUT_FILES["table"], runs_table(records, params, scalar_metrics(records)))
    plot_histograms(records, summary, out / OUTPUT_FILES["histograms"])
    plot_scatter(records, summary, scenario.distributions, out / OUTPUT_FILES["scatter"])
    atomic_write_text(out / OUTPUT_FILES["summary"], record_text(summary))


def _title(summary: dict) -> str:
    s = summary["scenario"]
    return (f"sweep: path {Path(s['path']).name}, {s['controller']}, {s['fidelity']}, {summary['ok']} of "
            f"{summary['runs']} runs ok")


def plot_histograms(records, summary: dict, png: Path) -> None:
    """Histograms of max dP and RMS dP over the successful runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in zip(axes, ("max_error_m", "rms_error_m"), ("max dP (m)", "RMS dP (m)"), strict=True):
        x = [r["metrics"][key] for r in records if r["status"] == "ok" and r["metrics"][key] is not None]
        ax.hist(x, bins=max(5, min(50, int(math.sqrt(len(x) or 1)) * 2)), color="tab:blue", alpha=0.8)
        st = summary["metrics"].get(key)
        if st and st["n"]:
            for q, style in (("median", "-"), ("p95", "--"), ("max", ":")):
                ax.axvline(st[q], color="k", ls=style, lw=1, label=f"{q} {st[q]:.4f} m")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    fig.suptitle(_title(summary))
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
        ax.scatter(x[~marked], y[~marked], s=8, alpha=0.6, color="tab:blue")
        ax.scatter(x[marked], y[marked], s=18, color="tab:red", label=f"worst {N_MARKED}")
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
    fig.suptitle(_title(summary))
    fig.tight_layout()
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)


def _abscissa(record: dict, dist: Distribution | None) -> float:
    """The run's seed (``dist`` None) or drawn value; a non-numeric choice is placed at its index."""
    if dist is None:
        return float(record["seed"])
    value = record["values"][dist.param]
    return float(value) if _is_number(value) else float(dist.values.index(value))

