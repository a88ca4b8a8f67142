"""Results table, the paper's claims checked against it, and the report (Markdown, self-contained HTML)."""

from __future__ import annotations

from pathlib import Path

from ..analysis.colours import controller_colour
from ..analysis.document import Document, Image, Plot, Section, Table, Verdict, html_page, markdown
from ..analysis.metrics import THERMAL_WINDOW_S
from ..fileio import atomic_write_text, json_text
from ..position.registry import controllers_with, paper_ranking
from .fault_study import RIDE_THROUGH

# The paper's claims (Sec. 5, Eq. 41-42, Conclusions) that a reproduction can measure.
PAPER_MAX_ERROR_M = 0.2
PAPER_EPS_H = 0.125
PAPER_EPS_V = 0.00045
# Eq. 42's bound consistent with Eq. 41's dP = 0.2 m under Eq. 36-40 (H = 10 m): 1 - cos(atan(0.02)); the
# printed 0.00045 is Eq. 40 at dP = 0.30 m (lgcf.analysis.metrics)
PAPER_EPS_V_CONSISTENT = 0.0002
PREVIEW_TARGET_M = 0.10
PAPER_CONTROLLERS = paper_ranking()  # the paper's ranking, best first (the registry's paper_rank)

COLUMNS = (
    ("path", "path", "{}"), ("controller", "controller", "{}"),
    ("crane_max_error_m", "max dP_x (m)", "{:.4f}"), ("crane_rms_error_m", "RMS dP_x (m)", "{:.4f}"),
    ("trolley_max_error_m", "max dP_y (m)", "{:.4f}"), ("trolley_rms_error_m", "RMS dP_y (m)", "{:.4f}"),
    ("max_error_m", "max dP (m)", "{:.4f}"), ("rms_error_m", "RMS dP (m)", "{:.4f}"),
    ("eps_h", "eps_h", "{:.4f}"), ("eps_v", "eps_v", "{:.2e}"),
    ("crane_peak_speed_mps", "peak v_x (m/s)", "{:.3f}"), ("trolley_peak_speed_mps", "peak v_y (m/s)", "{:.3f}"),
    ("crane_peak_accel_mps2", "peak a_x (m/s^2)", "{:.3f}"), ("trolley_peak_accel_mps2", "peak a_y (m/s^2)", "{:.3f}"),
    ("crane_accel_violations_cmd", "commanded a_x > a_max (steps)", "{}"),
    ("trolley_accel_violations_cmd", "commanded a_y > a_max (steps)", "{}"),
    ("crane_accel_excursions_axis", "axis a_x > a_max (steps)", "{}"),
    ("trolley_accel_excursions_axis", "axis a_y > a_max (steps)", "{}"),
    ("peak_motor_current_a", "peak motor current (A)", "{:.1f}"),
    ("constraint_violations", "violations (commanded: Eq. 7, 17-18, field)", "{}"),
    ("constraint_violations_axis", "past a limit on the axis (steps; docs/duty.md)", "{}"),
)

# the actuator-duty table: one row per run and axis (row keys without the axis prefix)
DUTY_COLUMNS = (
    ("max_error_m", "max dP (m)", "{:.4f}"),
    ("accel_limit_fraction", "steps at a_max (%)", "{:.1%}"), ("rms_jerk_mps3", "RMS jerk (m/s^3)", "{:.1f}"),
    ("rms_current_max_a", "RMS current, worst motor (A)", "{:.1f}"), ("rated_current_a", "I_N (A)", "{:.0f}"),
    ("thermal_load_max", "I^2t load, worst motor (x rated)", "{:.2f}"), ("thermal_window_s", "window (s)", "{:.2f}"),
    ("regen_energy_j", "energy returned to bus (kJ)", "{:.1f}", 1e-3),
    ("regen_peak_energy_j", "largest braking energy (kJ)", "{:.2f}", 1e-3),
    ("regen_peak_power_w", "peak regenerated power (kW)", "{:.1f}", 1e-3),
    ("peak_bus_current_a", "peak DC-bus current (A)", "{:.1f}"),
)
DUTY_AXIS_KEYS = ("accel_limit_fraction", "rms_jerk_mps3", "accel_excursions_axis", "motor_rms_current_a",
                  "motor_thermal_load", "rated_current_a", "regen_energy_j", "regen_peak_energy_j",
                  "regen_peak_power_w", "peak_bus_current_a")
LIMITS = (
    ("commanded acceleration a_max (Eq. 17-18)", "the position loop's output: abs(v(k) - v(k-1)) / Ts <= a_max "
     "on every step; the MPC's constraint and lgcf's command limiter, counted in 'violations'"),
    ("axis acceleration", "not bounded by Eq. 17-18: the drive follows the speed command with its own speed "
     "loop, and the axis brakes harder than the command (drive braking plus rolling friction, the speed loop's "
     "overshoot and the chatter at the final stop); counted on the axis basis as 'axis a > a_max' (beyond the "
     "drive's rated overshoot), bounded only by the torque limit (Eq. 10) and the adhesion (Eq. 8-9)"),
    ("motor current sqrt(2) I_N (Eq. 7)", "each motor's stator-current amplitude at every drive tick, counted in "
     "'violations' (eq7)"),
    ("rated current I_N (Table 1)", "the motors' heating: the I^2t load is the worst mean of I_rms^2 over the "
     "window (meta thermal_window_s) over I_N^2; above 1 the motor runs hotter than its rating"),
)


def results_table(runs: dict) -> list[dict]:
    """One flat row per (path, controller) run from its metrics."""
    rows = []
    for (path, controller), result in sorted(runs.items()):
        m = result.metrics
        row = {"path": path, "controller": controller}
        for axis in ("crane", "trolley"):
            for key in ("max_error_m", "rms_error_m", "peak_speed_mps", "peak_accel_mps2"):
                row[f"{axis}_{key}"] = m[axis][key]
        for key in ("max_error_m", "rms_error_m", "eps_h", "eps_v", "constraint_violations"):
            row[key] = m[key]
        row["constraint_violations_axis"] = m.get("constraint_violations_axis")
        row["peak_motor_current_a"] = m.get("peak_motor_current_a")
        for axis in ("crane", "trolley"):
            row[f"{axis}_accel_violations_cmd"] = m[axis]["violations"]["accel"]
            row.update({f"{axis}_{key}": m[axis][key] for key in DUTY_AXIS_KEYS if key in m[axis]})
        if "thermal_window_s" in m:
            row["thermal_window_s"] = m["thermal_window_s"]
        row.update({k: v for k, v in m.items() if k.startswith("n_regions")})
        rows.append(row)
    return rows


def paper_claims(by: dict, paths, best: str, order) -> list[dict]:
    """The paper's claims on the rows ``by[(path, controller)]``: ``best``'s max dP, eps_h and eps_v against the
    paper's bounds and, per path, the ranking ``order`` (best first). Each: claim, paper, measured, holds."""
    out = []
    for key, bound, text in (("max_error_m", PAPER_MAX_ERROR_M, "max dP < {} m on every path"),
                             ("eps_h", PAPER_EPS_H, "eps_h < {} (Eq. 41)"),
                             ("eps_v", PAPER_EPS_V, "eps_v < {} (Eq. 42)"),
                             ("eps_v", PAPER_EPS_V_CONSISTENT, "eps_v < {} (Eq. 42 at Eq. 41's dP = 0.2 m)")):
        worst = max(by[(p, best)][key] for p in paths)
        out.append({"claim": f"{best} " + text.format(bound), "paper": bound, "measured": worst,
                    "holds": worst < bound})
    for p in paths:
        errs = [by[(p, c)]["max_error_m"] for c in order]
        out.append({"claim": f"path {p}: max dP " + " < ".join(order), "paper": "ranking",
                    "measured": dict(zip(order, errs, strict=True)),
                    "holds": all(a < b for a, b in zip(errs, errs[1:], strict=False))})
    return out


def claims(rows: list[dict], controllers) -> list[dict]:
    """Each checkable claim of the paper: what it says, what was measured, whether it holds."""
    by = {(r["path"], r["controller"]): r for r in rows}
    paths = sorted({r["path"] for r in rows})
    best = PAPER_CONTROLLERS[0] if PAPER_CONTROLLERS[0] in controllers else controllers[-1]
    out = paper_claims(by, paths, best, [c for c in PAPER_CONTROLLERS if c in controllers])
    for c in (c for c in controllers_with(study="beyond-the-paper") if c in controllers):
        worst = max(by[(p, c)]["max_error_m"] for p in paths)
        claim = f"beyond the paper: {c} max dP <= {PREVIEW_TARGET_M} m on every path (its design target)"
        out.append({"claim": claim,
                    "paper": "-", "measured": worst, "holds": worst <= PREVIEW_TARGET_M})
    no_viol = sum(r["constraint_violations"] for r in rows)
    out.append({"claim": "no constraint of Eq. 7, 17-18 or the field violated", "paper": 0,
                "measured": no_viol, "holds": no_viol == 0})
    return out


def _fmt(v, spec, scale=None):
    if v is None:
        return "n/a"
    return spec.format(v if scale is None else v * scale)


def duty_rows(rows: list[dict]) -> list[list[str]]:
    """The actuator-duty table's cells: per run and axis; motor figures n/a at kinematic fidelity."""
    out = []
    for r in rows:
        for axis in ("crane", "trolley"):
            values = {key: r.get(f"{axis}_{key}") for key, *_ in DUTY_COLUMNS}
            values["max_error_m"] = r[f"{axis}_max_error_m"]
            values["thermal_window_s"] = r.get("thermal_window_s")
            motors = r.get(f"{axis}_motor_rms_current_a")
            values["rms_current_max_a"] = max(motors) if motors else None
            loads = r.get(f"{axis}_motor_thermal_load")
            values["thermal_load_max"] = max(loads) if loads else None
            out.append([str(r["path"]), r["controller"], axis]
                       + [_fmt(values[key], spec, *scale) for key, _, spec, *scale in DUTY_COLUMNS])
    return out


def _measured_text(measured) -> str:
    if isinstance(measured, dict):
        return ", ".join(f"{k} {v:.4f} m" for k, v in measured.items())
    return f"{measured:.4g}" if isinstance(measured, float) else str(measured)


def _cell(cell: dict) -> str:
    """One cell of the assumptions table: verdict and measured value(s)."""
    m = cell["measured"]
    value = "/".join(f"{v:.3g}" for v in m.values()) if isinstance(m, dict) else f"{m:.4g}"
    return Verdict(f"{'holds' if cell['holds'] else 'FAILS'} ({value})", cell["holds"])


def assumption_items(assumptions: dict, fidelity: str) -> list:
    """The assumptions table and its legend (nothing without the table)."""
    if not assumptions:
        return []
    keys = [c["key"] for c in assumptions["conditions"]]
    body = [[c["claim"], str(c["paper"])] + [_cell(c["cells"][k]) for k in keys] for c in assumptions["claims"]]
    legend = [[c["key"], c["label"]] for c in assumptions["conditions"]]
    if fidelity == "kinematic":
        legend[-1][1] += " (the default at this fidelity: the same runs)"
    return ["Each column changes one assumption of lgcf's default reading and measures the claims again (same "
            "seed and paths; docs/assumptions.md). Rankings give the max dP in m, best first.",
            Table("The claims under each condition", ["claim", "paper"] + keys, body),
            Table(f"The conditions ({fidelity} fidelity)", ["condition", "what changes"], legend)]


# the colour of each fault outcome (lgcf.studies.fault_study.verdict): a controlled stop is safe, not tracking
OUTCOME_GRADES = {"rode through": "good", "controlled stop": "warn", "tracking degraded": "bad"}

FIGURE_CAPTIONS = {"fig4": "Fig. 4: path 1, the rover's desired path", "fig5": "Fig. 5: path 2",
                   "fig6": "Fig. 6: path 3", "fig7": "Fig. 7: path 4",
                   "fig8": "Fig. 8: the trolley's critical regions at X_ref = 0 m",
                   "fig8_zoom": "Fig. 8 (zoom): the unsaturated regions near X_u = 0",
                   "fig9": "Fig. 9: path 1, the controllers compared", "fig10": "Fig. 10: path 2, compared",
                   "fig11": "Fig. 11: path 3, compared", "fig12": "Fig. 12: path 4, compared"}


def error_plot(path, series: dict, plot_id: str):
    """Interactive dP(t) of each controller on one path: ``series`` {controller: (t_s, dP_m)}."""
    import plotly.graph_objects as go

    fig = go.Figure([go.Scatter(x=t, y=e, mode="lines", name=c, line={"color": controller_colour(c)},
                                hovertemplate=f"{c}: %{{y:.4f}} m<extra></extra>")
                     for c, (t, e) in series.items()])
    fig.update_layout(xaxis_title="t (s)", yaxis_title="dP (m)", height=340, margin={"t": 40},
                      hovermode="x unified", title=f"Path {path}: dP(t) of each controller",
                      xaxis={"hoverformat": ".3f", "ticksuffix": " s"})
    return Plot(f"Path {path}: the following error dP(t) of each controller (zoom, hover for values)", fig, plot_id)


def fault_section(study: dict) -> Section:
    """The fault study's section: ``study`` {controller, path, rows of
    :func:`lgcf.studies.fault_study.fault_table`}, each outcome coloured, its criterion stated."""
    rows = [[r["fault"], Verdict(r["outcome"], OUTCOME_GRADES[r["outcome"]]), f"{r['max_error_m']:.3f}",
             _fmt(r.get("trip_t_s"), "{:.3f}"), _fmt(r.get("detected_after_s"), "{:.3f}"),
             _fmt(r.get("stop_duration_s"), "{:.3f}"), str(r["vision_frames_rejected"]),
             Verdict("YES" if r["field_crossed"] else "no", not r["field_crossed"])]
            for r in study["rows"]]
    return Section("Faults", [
        f"Outcomes: {RIDE_THROUGH}.",
        Table(f"{study['controller']} on path {study['path']}, each fault injected at 6 s (supervisor outcome; "
              "max dP while tracking)", ["fault", "outcome", "max dP (m)", "trip at (s)", "detected after (s)",
                                         "stop took (s)", "frames rejected", "field crossed"], rows)])


def reproduction_document(rows, checks, meta, figures, notes=(), series=None) -> Document:
    """The reproduction report as a document (Markdown and HTML from the same sections)."""
    title = f"Reproduction of the paper's Section 5 ({meta['fidelity']} fidelity, seed {meta['seed']})"
    intro = (f"lgcf {meta['lgcf_version']}; controllers: {', '.join(meta['controllers'])}; paths 1-4 (Sec. 4.1). "
             "Lengths in m, speeds in m/s, accelerations in m/s^2, currents in A.")
    claim_rows = [[c["claim"], str(c["paper"]), _measured_text(c["measured"]),
                   Verdict("yes" if c["holds"] else "NO", c["holds"])] for c in checks]
    law_rows = [[axis, str(v["n_regions"]), str(v["paper_n_regions"]), str(v["tree_depth"]),
                 _fmt(v["build_s"], "{:.2f}")] for axis, v in meta.get("explicit_laws", {}).items()]
    drive = any("thermal_window_s" in r for r in rows)
    sections = [
        Section("The paper's claims, as measured", [
            *([meta["summary"]] if meta.get("summary") else []),
            Table("Each checkable claim of Sec. 5 and the Conclusions against this run",
                  ["claim", "paper", "measured", "holds"], claim_rows)]),
        Section("Which assumption each claim depends on", assumption_items(meta.get("assumptions", {}),
                                                                            meta["fidelity"])),
        Section("Why, where a claim fails", list(notes) or ["Every claim holds."]),
        Section("Results", [
            Table("Per path and controller: tracking, peaks and the constraint counts", [h for _, h, _ in COLUMNS],
                  [[_fmt(r.get(k), spec) for k, _, spec in COLUMNS] for r in rows]),
            *(error_plot(p, s, f"dp-{i}") for i, (p, s) in enumerate((series or {}).items()))]),
        Section("Actuator duty", [
            "What sizes the hardware (docs/duty.md): " + (f"I^2t over a sliding {THERMAL_WINDOW_S:g} s window, or "
                                                          "the run if shorter." if drive else
                                                          "n/a: no motors at kinematic fidelity."),
            Table("Per run and axis", ["path", "controller", "axis"] + [h for _, h, *_ in DUTY_COLUMNS],
                  duty_rows(rows)),
            Table("What each limit constrains", ["limit", "constrains"], [list(x) for x in LIMITS])]),
    ]
    if law_rows:
        sections.append(Section("Explicit laws", [
            Table("Critical regions beside the paper's (docs/empc.md: the formulation choices behind the counts)",
                  ["axis", "critical regions", "paper", "tree depth", "build (s)"], law_rows)]))
    sensor_rows = [[r["sensors"], str(r["path"]), f"{r['max_error_m']:.4f}", f"{r['rms_error_m']:.4f}",
                    f"{r['estimation_floor_m']:.4f}", str(r["sensors_excluded"])]
                   for r in meta.get("beyond_the_paper", [])]
    if sensor_rows:
        sections.append(Section("Beyond the paper: cable-angle sensing and rover telemetry", [
            Table(f"{controllers_with(study='beyond-the-paper')[0]} on the fusion estimator with each sensor "
                  "configuration (docs/sensors.md)",
                  ["sensors", "path", "max dP (m)", "RMS dP (m)", "estimation floor (m)", "sensors excluded"],
                  sensor_rows)]))
    skew_rows = [[str(r["path"]), r["controller"], r["sync"], f"{1e3 * r['max_skew_m']:.2f}",
                  str(r["flange_contacts"]), f"{r['max_error_m']:.4f}"] for r in meta.get("bridge_skew", [])]
    if skew_rows:
        sections.append(Section("Bridge skew alongside", [
            Table("The rows above keep the paper's rigid crane; the same runs with the planar bridge (docs/skew.md), "
                  "its skew stop at 1 m so that each run ends",
                  ["path", "controller", "scheme", "max skew (mm)", "flange contacts", "max dP (m)"], skew_rows)]))
    if meta.get("fault_study", {}).get("rows"):
        sections.append(fault_section(meta["fault_study"]))
    sections.append(Section("Figures", [Image(FIGURE_CAPTIONS.get(k, k), f) for k, f in figures.items()]))
    return Document(title, intro, sections)


def write_report(out: Path, rows, checks, meta, figures, notes=(), series=None) -> dict:
    """Write results.json, report.md and report.html into ``out``; returns their paths. ``series``: {path:
    {controller: (t_s, dP_m)}}, the interactive time series."""
    payload = json_text({**meta, "rows": rows, "claims": checks, "notes": list(notes)})
    doc = reproduction_document(rows, checks, meta, figures, notes, series)
    files = {
        "results": atomic_write_text(out / "results.json", payload),
        "report_md": atomic_write_text(out / "report.md", markdown(doc, "report.html")),
        "report_html": atomic_write_text(out / "report.html", html_page(doc)),
    }
    return {k: str(v) for k, v in files.items()}
