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

from ...analysis.colours import controller_colour
from ...analysis.document import Document, Plot, Section, Table, Verdict, html_page, markdown
from ...fileio import atomic_write_text, json_text
from ...sim.api import DEFAULT_SENSORS
from ...sim.rover_sensors import ROVER_SENSORS
from .search import Evaluation, inactive, misses
from .spec import REQUIREMENTS, DesignSpec, design_params, motor_power_kw, sensor_tuple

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


def simulate_command(design, fidelity: str, path: str = "P", seed: str = "S",
                     config: str = "recommended.toml") -> str:
    """The ``lgcf simulate`` command that runs ``design`` as the study ran it: the parameter file and every
    option its runs used (controller, fidelity, the rover's sensors), for ``path`` and ``seed``."""
    sensors = "" if tuple(design.sensors) == DEFAULT_SENSORS else f" --sensors {','.join(design.sensors)}"
    return (f"lgcf simulate --config {config} --controller {design.controller} --fidelity {fidelity}{sensors} "
            f"--path {path} --seed {seed}")


def acting_values(design) -> dict:
    """The design's values of the variables that act in it (:func:`inactive`)."""
    off = inactive(design)
    return {k: v for k, v in design.values.items() if k not in off}


def recommended_toml(e: Evaluation, spec: DesignSpec) -> str:
    """The recommended design's parameters, for ``lgcf simulate --config`` (the command in the header); a
    variable that does not act in it keeps the base value."""
    off = inactive(e.design)
    params = design_params(spec.base, {k: v for k, v in e.design.values.items() if k not in off})
    head = (f"# lgcf {lgcf.__version__} design {e.design.index}: "
            + ", ".join(f"{k} = {v}" for k, v in acting_values(e.design).items()) + "\n"
            + "".join(f"# no effect in this design (the base value kept): {k} ({why})\n" for k, why in off.items())
            + f"# simulate it: {simulate_command(e.design, spec.fidelity)} (P, S: the spec's paths "
            f"{', '.join(spec.paths)}; seeds {', '.join(map(str, spec.seeds))})\n")
    return head + tomli_w.dumps(params.to_dict())


def _fmt(v) -> str:
    if v is None:
        return "-"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _unit(key: str) -> str:
    return REQUIREMENTS[key][1]


def _with_unit(value, key: str) -> str:
    return f"{_fmt(value)} {_unit(key)}".rstrip()


def hover_text(e: Evaluation, key: str) -> str:
    """A design's hover text: its index, values, cost and worst-case ``key`` with units."""
    values = "<br>".join(f"{k} = {v}" for k, v in acting_values(e.design).items())
    return (f"design {e.design.index}<br>{values}<br>cost {e.design.cost:.4g}<br>worst-case "
            f"{REQUIREMENTS[key][0]} {_with_unit(e.figures[key], key)}")


def pareto_axis(values) -> dict:
    """The figure axis of a Pareto plot: logarithmic where the values are positive and span more than a
    decade (a design that tripped far off would squash the others into a line), linear otherwise."""
    positive = [v for v in values if v > 0]
    if positive and len(positive) == len(values) and max(positive) > 10 * min(positive):
        return {"type": "log"}
    return {"type": "linear"}


def map_scale(z) -> dict:
    """The colour scale of a map: its cells' range; a range of one value is widened by 5 % each side (the
    colours then say "all equal" at that value); past ten times the smallest value the scale is clipped (the
    clipped cells still show their values)."""
    cells = [v for row in z for v in row if v is not None]
    if not cells:
        return {}
    lo, hi = min(cells), max(cells)
    if hi == lo:
        pad = 0.05 * abs(lo) or 1e-3
        return {"zmin": lo - pad, "zmax": hi + pad}
    return {"zmin": lo, "zmax": min(hi, 10 * lo) if lo > 0 else hi}


def cost_parts(design) -> tuple[float, float, float]:
    """(installed motor power in kW, the rover sensors' grades, the candidates' costs of ``[costs]``): the
    three parts of the design's cost."""
    grades = sum(ROVER_SENSORS[s].cost for s in design.sensors)
    kw = motor_power_kw(design.params)
    return kw, grades, design.cost - kw - grades


def charged(v, spec: DesignSpec) -> str:
    """What each candidate of variable ``v`` adds to a design's cost: its ``[costs]`` entry, plus the sensor
    grades for the sensors; a parameter that changes the motors adds through the installed motor power."""
    parts = []
    for c, cost in zip(v.candidates, v.costs, strict=True):
        if v.name == "sensors":
            grade = sum(ROVER_SENSORS[s].cost for s in sensor_tuple(c))
            parts.append(f"{cost:g} + grade {grade:g}" if cost else f"grade {grade:g}")
            continue
        kw = 0.0 if v.name == "controller" else (motor_power_kw(design_params(spec.base, {v.name: c}))
                                                 - motor_power_kw(spec.base))
        if abs(kw) <= 1e-9:
            parts.append(f"{cost:g}")
        else:
            parts.append(f"{cost:g} {kw:+.4g} kW" if cost else f"{kw:+.4g} kW")
    return ", ".join(parts)


def design_cells(e: Evaluation, names) -> list:
    """A design's index, its values (a variable that does not act in it marked) and its cost with its parts."""
    off = inactive(e.design)
    kw, grades, extra = cost_parts(e.design)
    return [str(e.design.index), *(f"{e.design.values[n]} (no effect)" if n in off else str(e.design.values[n])
                                   for n in names),
            f"{e.design.cost:.4g}", f"{kw:.4g}", f"{grades:g}", f"{extra:g}"]


COST_HEADER = ["cost", "motor kW", "sensor grades", "[costs]"]


def pareto_plot(evaluations, spec: DesignSpec, key: str):
    """Cost against the worst-case ``key``: every complete design (coloured by controller), the front, the bound."""
    import plotly.graph_objects as go

    pts = [e for e in evaluations if e.complete and e.figures.get(key) is not None]
    front = pareto_front(evaluations, key)
    label, unit = REQUIREMENTS[key][0], _unit(key)
    traces = []
    for c in dict.fromkeys(e.design.controller for e in pts):
        mine = [e for e in pts if e.design.controller == c]
        traces.append(go.Scatter(x=[e.design.cost for e in mine], y=[e.figures[key] for e in mine], mode="markers",
                                 name=c, marker={"color": controller_colour(c), "size": 8, "opacity": 0.7},
                                 text=[hover_text(e, key) for e in mine], hovertemplate="%{text}<extra></extra>"))
    traces.append(go.Scatter(x=[e.design.cost for e in front], y=[e.figures[key] for e in front],
                             mode="lines+markers", name="Pareto front", line={"color": "#333"},
                             marker={"color": "#333", "size": 5}, text=[hover_text(e, key) for e in front],
                             hovertemplate="%{text}<extra></extra>"))
    fig = go.Figure(traces)
    fig.add_hline(y=spec.requirements[key], line_dash="dash",
                  annotation_text=f"bound {_with_unit(spec.requirements[key], key)}")
    axis = pareto_axis([e.figures[key] for e in pts] + [spec.requirements[key]])
    fig.update_layout(title=f"Cost against the worst-case {label}", xaxis_title="cost (motor kW + grades + [costs])",
                      yaxis_title=f"worst-case {label}" + (f" ({unit})" if unit else "")
                      + (", log scale" if axis["type"] == "log" else ""),
                      yaxis=axis, height=400, margin={"t": 40})
    return Plot(f"Cost against the worst-case {label}" + (" (logarithmic axis)" if axis["type"] == "log" else ""),
                fig, f"pareto-{key}")


def map_plot(evaluations, spec: DesignSpec, a: str, b: str, plot_id: str):
    """The best worst-case max dP at each pair of values of ``a`` and ``b`` (cells labelled with it)."""
    import plotly.graph_objects as go

    x, y, z = design_map(evaluations, spec, a, b)
    scale = map_scale(z)
    clipped = bool(scale) and any(v is not None and v > scale["zmax"] for row in z for v in row)
    fig = go.Figure(go.Heatmap(x=x, y=y, z=z, colorscale="Viridis", **scale,
                               colorbar={"title": "max dP (m)" + (", clipped" if clipped else "")},
                               texttemplate="%{z:.3f}", hoverongaps=False,
                               hovertemplate=f"{a} = %{{x}}<br>{b} = %{{y}}<br>best worst-case max dP %{{z:.4f}} m"
                                             "<extra></extra>"))
    fig.update_layout(title=f"Worst-case max dP over {a} and {b}", xaxis_title=a, yaxis_title=b, height=380,
                      margin={"t": 40}, xaxis={"type": "category"}, yaxis={"type": "category"})
    return Plot(f"Worst-case max dP over {a} and {b}" + (" (colours clipped at 10x the smallest)" if clipped else ""),
                fig, plot_id)


def document(spec: DesignSpec, summary: dict, evaluations, sensitivity, answer: Evaluation | None,
             near=()) -> Document:
    """The design report; ``near``: the closest designs with their misses (:func:`closest`) when none meets."""
    names = [v.name for v in spec.variables]
    req_keys = list(spec.requirements)
    secs = []
    scope = (f"{len(spec.paths)} paths ({', '.join(spec.paths)}) x {len(spec.seeds)} seeds at {spec.fidelity} "
             f"fidelity; every figure is the worst case over these runs.")
    secs.append(Section("Specification", [
        scope,
        Table("Requirements (upper bounds on the worst case)", ["requirement", "bound", "unit"],
              [[REQUIREMENTS[k][0], _fmt(b), _unit(k) or "-"] for k, b in spec.requirements.items()]),
        "A design's cost is its installed motor power in kW (sum of n_motors x rated torque x rated speed; the "
        f"base parameters: {motor_power_kw(spec.base):.4g}), plus the grade of each rover sensor, plus the "
        "[costs] of its candidates. The table gives what each candidate adds (kW: the change of the motor power "
        "with that value alone).",
        Table("Design variables and candidates", ["variable", "candidates", "[costs]", "cost charged"],
              [[v.name, ", ".join(map(str, v.candidates)), ", ".join(f"{c:g}" for c in v.costs), charged(v, spec)]
               for v in spec.variables])]))
    if answer is not None:
        off = inactive(answer.design)
        items = [f"The cheapest design that meets every requirement: design {answer.design.index}, cost "
                 f"{answer.design.cost:.4g}. Its parameters are in recommended.toml: "
                 f"{simulate_command(answer.design, spec.fidelity)} reproduces its run of path P, seed S.",
                 Table("Recommended design", ["variable", "value"],
                       [[k, str(v)] for k, v in acting_values(answer.design).items()]),
                 *(["No effect in this design (not a recommendation; the base value is kept): "
                    + "; ".join(f"{k} ({why})" for k, why in off.items()) + "."] if off else []),
                 Table("Its worst case against the requirements", ["requirement", "worst case", "bound", "margin"],
                       [[REQUIREMENTS[k][0], _with_unit(answer.figures.get(k), k), _with_unit(b, k),
                         Verdict(f"{(1 - answer.figures[k] / b) * 100:.0f} %", answer.figures[k] <= b) if b else "-"]
                        for k, b in spec.requirements.items()])]
    else:
        items = ["No design meets every requirement. The closest designs, and what each misses by:",
                 Table("Closest designs", ["design", *names, *COST_HEADER, "misses"],
                       [[*design_cells(e, names), Verdict(miss_text(m), False)] for e, m in near])]
    secs.append(Section("Answer", items))
    meeting = sorted((e for e in evaluations if e.meets), key=lambda e: (e.design.cost, e.design.index))
    secs.append(Section("Designs that meet the spec", [
        f"{len(meeting)} of {len(evaluations)} evaluated designs meet every requirement (cheapest first; all in "
        "meeting.csv). '(no effect)': a variable that does not act in that design.",
        Table("Meeting designs", ["design", *names, *COST_HEADER, *req_keys],
              [[*design_cells(e, names), *(_fmt(e.figures.get(k)) for k in req_keys)] for e in meeting[:20]])]))
    pareto_items = ["Each plot: every completely evaluated design (coloured by controller), the front of designs "
                    "no other beats on both cost and the figure (line), the bound (dashed). Hover for the design; "
                    "a figure spanning more than a decade is on a logarithmic axis."]
    pareto_items += [pareto_plot(evaluations, spec, k) for k in req_keys]
    secs.append(Section("Pareto fronts of cost against each requirement", pareto_items))
    pairs = [(a, b) for a, b in itertools.combinations(names, 2)
             if min(len(v.candidates) for v in spec.variables if v.name in (a, b)) > 1][:MAX_MAPS]
    map_items = ["The best worst-case max dP (m) at each pair of values, over the other variables' candidates "
                 "(blank: not evaluated)."]
    map_items += [map_plot(evaluations, spec, a, b, f"map-{n}") for n, (a, b) in enumerate(pairs)]
    if not pairs:
        map_items.append("(fewer than two variables with several candidates: no map)")
    secs.append(Section("Maps of the worst-case max dP", map_items))
    secs.append(Section("Sensitivity of the answer to each variable", [
        "Each variable that acts changed alone from the " + ("recommended" if answer else "closest")
        + " design (all runs):",
        Table("One variable at a time", ["variable", "value", "design", "cost", *req_keys, "meets"],
              [[r["variable"], str(r["value"]), str(r["index"]), _fmt(r["cost"]), *(_fmt(r.get(k)) for k in req_keys),
                Verdict("yes" if r["meets"] else "no", r["meets"])] for r in sensitivity])]))
    s = summary
    secs.append(Section("Search", [
        f"Search '{spec.search}': {s['search_runs']} runs for the answer ({s['search_runs'] / s['grid_runs']:.0%} of "
        f"the grid's {s['grid_runs']} = {s['distinct_designs']} designs to run x {len(spec.pairs())} runs; "
        f"{s['n_designs']} designs, those that differ only in variables that do not act run once), "
        f"{s['sensitivity_runs']} more for the sensitivity; {s['executed']} run by this call, the others resumed; "
        f"wall time {s['wall_s']:.1f} s."]))
    return Document("lgcf design study", f"lgcf {lgcf.__version__}; {scope}", secs)


def miss_text(missed: dict) -> str:
    """What a design misses, by how much, with units: "max dP by 0.034 m; eps_h (Eq. 41) by 0.02"."""
    return "; ".join(f"{REQUIREMENTS[k][0]} by {_with_unit(v, k)}" for k, v in missed.items())


def write_outputs(out: Path, spec: DesignSpec, summary: dict, evaluations, sensitivity, answer, near=()) -> dict:
    """Every output file into ``out`` (``recommended.toml`` only with an answer); returns {key: path}."""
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
        "report_md": markdown(doc, OUTPUT_FILES["report_html"]),
        "report_html": html_page(doc),
    }
    if answer is not None:  # no answer, no parameter file
        files["recommended"] = recommended_toml(answer, spec)
    return {k: str(atomic_write_text(out / OUTPUT_FILES[k], text)) for k, text in files.items()}
