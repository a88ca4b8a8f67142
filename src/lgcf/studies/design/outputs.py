"""What a design study writes: the evaluated designs, the designs that meet the spec, the Pareto fronts of cost
against each requirement, maps of the worst-case max dP over pairs of variables, the sensitivity of the answer
to each variable, the recommended design as a parameter file, and the report (Markdown and HTML)."""

from __future__ import annotations

import csv
import io
import itertools
from pathlib import Path

import tomli_w

import lgcf

from ...analysis.document import Document, Plot, Section, Table, html_page, markdown
from ...fileio import atomic_write_text, json_text
from .search import Evaluation, misses
from .spec import REQUIREMENTS, DesignSpec

FORMAT_VERSION = 1
OUTPUT_FILES = {"summary": "design.json", "designs_csv": "designs.csv", "designs_json": "designs.json",
                "meeting": "meeting.csv", "pareto": "pareto.csv", "sensitivity": "sensitivity.csv",
                "recommended": "recommended.toml", "report_md": "report.md", "report_html": "report.html"}
FIGURES = tuple(REQUIREMENTS)
MAX_MAPS = 6


def row(e: Evaluation, spec: DesignSpec) -> dict:
    """One evaluated design as a flat row."""
    out = {"index": e.design.index, **{v.name: e.design.values[v.name] for v in spec.variables},
           "cost": e.design.cost, "runs": e.runs, "complete": e.complete, "meets": e.meets,
           "failed_at": "" if e.failed_at is None else f"path {e.failed_at[0]} seed {e.failed_at[1]}"}
    out.update({k: e.figures.get(k) for k in FIGURES})
    return out


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    return buf.getvalue()


def pareto_front(evaluations: list[Evaluation], key: str) -> list[Evaluation]:
    """The complete designs no other beats on both cost and the worst-case figure ``key`` (by cost)."""
    pts = sorted((e for e in evaluations if e.complete and e.figures.get(key) is not None),
                 key=lambda e: (e.design.cost, e.figures[key], e.design.index))
    front, best = [], float("inf")
    for e in pts:
        if e.figures[key] < best:
            front.append(e)
            best = e.figures[key]
    return front


def closest(evaluations: list[Evaluation], requirements: dict, n: int = 5) -> list[tuple[Evaluation, dict]]:
    """The designs nearest to meeting the spec: smallest largest relative miss (miss / bound), then cost."""
    def score(e):
        m = misses(e.figures, requirements)
        return max((v / max(requirements[k], 1e-12) for k, v in m.items()), default=0.0), e.design.cost

    ranked = sorted((e for e in evaluations if e.figures), key=lambda e: (score(e), e.design.index))
    return [(e, misses(e.figures, requirements)) for e in ranked[:n]]


def design_map(evaluations: list[Evaluation], spec: DesignSpec, a: str, b: str) -> tuple[list, list, list]:
    """(x labels, y labels, z[y][x]): the best worst-case max dP over the other variables at each (a, b)."""
    xs = [v.candidates for v in spec.variables if v.name == a][0]
    ys = [v.candidates for v in spec.variables if v.name == b][0]
    z = [[None] * len(xs) for _ in ys]
    for e in evaluations:
        if e.complete and e.figures.get("max_error_m") is not None:
            i, j = ys.index(e.design.values[b]), xs.index(e.design.values[a])
            z[i][j] = e.figures["max_error_m"] if z[i][j] is None else min(z[i][j], e.figures["max_error_m"])
    return [str(x) for x in xs], [str(y) for y in ys], z


def simulate_options(design) -> str:
    """The ``lgcf simulate`` options that complete the parameter file: the controller and the sensors."""
    sensors = "" if design.sensors == ("vision",) else f" --sensors {','.join(design.sensors)}"
    return f"--controller {design.controller}{sensors}"


def recommended_toml(e: Evaluation) -> str:
    """The recommended design's parameters, for ``lgcf simulate --config`` (the controller in the header)."""
    head = (f"# lgcf {lgcf.__version__} design {e.design.index}: "
            + ", ".join(f"{k} = {v}" for k, v in e.design.values.items())
            + f"\n# simulate it: lgcf simulate --config recommended.toml {simulate_options(e.design)}\n")
    return head + tomli_w.dumps(e.design.params.to_dict())


def _fmt(v) -> str:
    if v is None:
        return "-"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def document(spec: DesignSpec, summary: dict, evaluations, sensitivity, answer: Evaluation | None,
             near=()) -> Document:
    """The design report; ``near``: the closest designs with their misses (:func:`closest`) when none meets."""
    import plotly.graph_objects as go

    names = [v.name for v in spec.variables]
    req_keys = list(spec.requirements)
    secs = []
    scope = (f"{len(spec.paths)} paths ({', '.join(spec.paths)}) x {len(spec.seeds)} seeds at {spec.fidelity} "
             f"fidelity; every figure is the worst case over these runs.")
    secs.append(Section("Specification", [
        scope,
        Table("Requirements (upper bounds on the worst case)", ["requirement", "bound", "unit"],
              [[REQUIREMENTS[k][0], _fmt(b), REQUIREMENTS[k][1] or "-"] for k, b in spec.requirements.items()]),
        Table("Design variables and candidates (cost added to the installed motor power in kW)",
              ["variable", "candidates", "costs"],
              [[v.name, ", ".join(map(str, v.candidates)), ", ".join(f"{c:g}" for c in v.costs)]
               for v in spec.variables])]))
    if answer is not None:
        items = [f"The cheapest design that meets every requirement: design {answer.design.index}, cost "
                 f"{answer.design.cost:.4g}. Its parameters are in recommended.toml: lgcf simulate --config "
                 f"recommended.toml {simulate_options(answer.design)} --path P --seed S reproduces each run.",
                 Table("Recommended design", ["variable", "value"],
                       [[k, str(v)] for k, v in answer.design.values.items()]),
                 Table("Its worst case against the requirements", ["requirement", "worst case", "bound", "margin"],
                       [[REQUIREMENTS[k][0], _fmt(answer.figures.get(k)), _fmt(b),
                         f"{(1 - answer.figures[k] / b) * 100:.0f} %" if b else "-"]
                        for k, b in spec.requirements.items()])]
    else:
        items = ["No design meets every requirement. The closest designs, and what each misses by:",
                 Table("Closest designs", ["design", *names, "cost", "misses"],
                       [[str(e.design.index), *(str(e.design.values[n]) for n in names), _fmt(e.design.cost),
                         "; ".join(f"{k} by {v:.4g}" for k, v in m.items())] for e, m in near])]
    secs.append(Section("Answer", items))
    meeting = sorted((e for e in evaluations if e.meets), key=lambda e: (e.design.cost, e.design.index))
    secs.append(Section("Designs that meet the spec", [
        f"{len(meeting)} of {len(evaluations)} evaluated designs meet every requirement (cheapest first; all in "
        "meeting.csv).",
        Table("Meeting designs", ["design", *names, "cost", *req_keys],
              [[str(e.design.index), *(str(e.design.values[n]) for n in names), _fmt(e.design.cost),
                *(_fmt(e.figures.get(k)) for k in req_keys)] for e in meeting[:20]])]))
    pareto_items = ["Each plot: every completely evaluated design (grey), the front of designs no other beats on "
                    "both cost and the figure (line), the bound (dashed). Hover for the design."]
    for k in req_keys:
        pts = [e for e in evaluations if e.complete and e.figures.get(k) is not None]
        front = pareto_front(evaluations, k)
        fig = go.Figure([
            go.Scatter(x=[e.design.cost for e in pts], y=[e.figures[k] for e in pts], mode="markers",
                       name="designs", marker={"color": "#999"},
                       text=[f"design {e.design.index}: {e.design.values}" for e in pts]),
            go.Scatter(x=[e.design.cost for e in front], y=[e.figures[k] for e in front], mode="lines+markers",
                       name="Pareto front", text=[f"design {e.design.index}" for e in front])])
        fig.add_hline(y=spec.requirements[k], line_dash="dash", annotation_text="bound")
        fig.update_layout(xaxis_title="cost", yaxis_title=f"worst-case {REQUIREMENTS[k][0]} "
                          f"({REQUIREMENTS[k][1] or '-'})", height=380, margin={"t": 30})
        pareto_items.append(Plot(f"Cost against the worst-case {REQUIREMENTS[k][0]}", fig, f"pareto-{k}"))
    secs.append(Section("Pareto fronts of cost against each requirement", pareto_items))
    pairs = [(a, b) for a, b in itertools.combinations(names, 2)
             if min(len(v.candidates) for v in spec.variables if v.name in (a, b)) > 1][:MAX_MAPS]
    map_items = ["The best worst-case max dP (m) at each pair of values, over the other variables' candidates "
                 "(blank: not evaluated)."]
    for n, (a, b) in enumerate(pairs):
        x, y, z = design_map(evaluations, spec, a, b)
        fig = go.Figure(go.Heatmap(x=x, y=y, z=z, colorscale="Viridis", colorbar={"title": "max dP (m)"},
                                   hovertemplate=f"{a} = %{{x}}<br>{b} = %{{y}}<br>max dP %{{z:.4f}} m<extra></extra>"))
        fig.update_layout(xaxis_title=a, yaxis_title=b, height=360, margin={"t": 30},
                          xaxis={"type": "category"}, yaxis={"type": "category"})
        map_items.append(Plot(f"Worst-case max dP over {a} and {b}", fig, f"map-{n}"))
    if not pairs:
        map_items.append("(fewer than two variables with several candidates: no map)")
    secs.append(Section("Maps of the worst-case max dP", map_items))
    secs.append(Section("Sensitivity of the answer to each variable", [
        "Each variable changed alone from the " + ("recommended" if answer else "closest") + " design (all runs):",
        Table("One variable at a time", ["variable", "value", "design", "cost", *req_keys, "meets"],
              [[r["variable"], str(r["value"]), str(r["index"]), _fmt(r["cost"]), *(_fmt(r.get(k)) for k in req_keys),
                "yes" if r["meets"] else "no"] for r in sensitivity])]))
    s = summary
    secs.append(Section("Search", [
        f"Search '{spec.search}': {s['search_runs']} runs for the answer ({s['search_runs'] / s['grid_runs']:.0%} of "
        f"the grid's {s['grid_runs']} = {s['n_designs']} designs x {len(spec.pairs())} runs), {s['sensitivity_runs']} "
        f"more for the sensitivity; {s['executed']} run by this call, the others resumed; wall time "
        f"{s['wall_s']:.1f} s."]))
    return Document("lgcf design study", f"lgcf {lgcf.__version__}; {scope}", secs)


def write_outputs(out: Path, spec: DesignSpec, summary: dict, evaluations, sensitivity, answer, near=()) -> dict:
    """Every output file into ``out``; returns {key: path}."""
    rows = [row(e, spec) for e in sorted(evaluations, key=lambda e: e.design.index)]
    pareto = [{"requirement": k, "index": e.design.index, "cost": e.design.cost, "value": e.figures[k]}
              for k in spec.requirements for e in pareto_front(evaluations, k)]
    doc = document(spec, summary, evaluations, sensitivity, answer, near)
    files = {
        "summary": json_text(summary),
        "designs_csv": csv_text(rows),
        "designs_json": json_text({"format_version": FORMAT_VERSION, "designs": rows}),
        "meeting": csv_text([r for r in rows if r["meets"]]),
        "pareto": csv_text(pareto),
        "sensitivity": csv_text(sensitivity),
        "recommended": recommended_toml(answer) if answer is not None else
        "# no design meets the spec: see design.json (closest)\n",
        "report_md": markdown(doc, OUTPUT_FILES["report_html"]),
        "report_html": html_page(doc),
    }
    return {k: str(atomic_write_text(out / OUTPUT_FILES[k], text)) for k, text in files.items()}
