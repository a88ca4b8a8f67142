"""Results table, the paper's claims checked against it, and the report (Markdown, self-contained HTML)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from ..analysis.metrics import THERMAL_WINDOW_S
from ..fileio import atomic_write_text, json_text

# The paper's claims (Sec. 5, Eq. 41-42, Conclusions) that a reproduction can measure.
PAPER_MAX_ERROR_M = 0.2
PAPER_EPS_H = 0.125
PAPER_EPS_V = 0.00045
PREVIEW_TARGET_M = 0.10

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
     "overshoot and the chatter at the final stop); counted apart as 'axis a > a_max', bounded only by the "
     "torque limit (Eq. 10) and the adhesion (Eq. 8-9)"),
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
        row["peak_motor_current_a"] = m.get("peak_motor_current_a")
        for axis in ("crane", "trolley"):
            row[f"{axis}_accel_violations_cmd"] = m[axis]["violations"]["accel"]
            row.update({f"{axis}_{key}": m[axis][key] for key in DUTY_AXIS_KEYS if key in m[axis]})
        if "thermal_window_s" in m:
            row["thermal_window_s"] = m["thermal_window_s"]
        row.update({k: v for k, v in m.items() if k.startswith("n_regions")})
        rows.append(row)
    return rows


def claims(rows: list[dict], controllers) -> list[dict]:
    """Each checkable claim of the paper: what it says, what was measured, whether it holds."""
    by = {(r["path"], r["controller"]): r for r in rows}
    paths = sorted({r["path"] for r in rows})
    best = "empc" if "empc" in controllers else controllers[-1]
    out = []
    worst = max(by[(p, best)]["max_error_m"] for p in paths)
    out.append({"claim": f"{best} max dP < {PAPER_MAX_ERROR_M} m on every path", "paper": PAPER_MAX_ERROR_M,
                "measured": worst, "holds": worst < PAPER_MAX_ERROR_M})
    eh = max(by[(p, best)]["eps_h"] for p in paths)
    out.append({"claim": f"{best} eps_h < {PAPER_EPS_H} (Eq. 41)", "paper": PAPER_EPS_H, "measured": eh,
                "holds": eh < PAPER_EPS_H})
    ev = max(by[(p, best)]["eps_v"] for p in paths)
    out.append({"claim": f"{best} eps_v < {PAPER_EPS_V} (Eq. 42)", "paper": PAPER_EPS_V, "measured": ev,
                "holds": ev < PAPER_EPS_V})
    order = [c for c in ("empc", "lqi", "pi") if c in controllers]
    for p in paths:
        errs = [by[(p, c)]["max_error_m"] for c in order]
        out.append({"claim": f"path {p}: max dP " + " < ".join(order), "paper": "ranking",
                    "measured": dict(zip(order, errs, strict=True)),
                    "holds": all(a < b for a, b in zip(errs, errs[1:], strict=False))})
    if "empc-preview" in controllers:
        worst = max(by[(p, "empc-preview")]["max_error_m"] for p in paths)
        claim = f"beyond the paper: empc-preview max dP <= {PREVIEW_TARGET_M} m on every path (its design target)"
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


def _sections(rows, checks, meta, notes=()):
    """(title, intro, [(heading, header, body rows)]) shared by the Markdown and HTML writers."""
    title = f"lgcf reproduction of the paper's Section 5 ({meta['fidelity']} fidelity, seed {meta['seed']})"
    intro = f"lgcf {meta['lgcf_version']}; controllers: {', '.join(meta['controllers'])}."
    claim_rows = [[c["claim"], str(c["paper"]), _measured_text(c["measured"]), "yes" if c["holds"] else "NO"]
                  for c in checks]
    table_rows = [[_fmt(r.get(k), spec) for k, _, spec in COLUMNS] for r in rows]
    law_rows = [[axis, str(v["n_regions"]), str(v["paper_n_regions"]), str(v["tree_depth"]),
                 _fmt(v["build_s"], "{:.2f}")] for axis, v in meta.get("explicit_laws", {}).items()]
    study = meta.get("fault_study", {})
    fault_rows = [[r["fault"], r["outcome"], f"{r['max_error_m']:.3f}", _fmt(r.get("trip_t_s"), "{:.3f}"),
                   _fmt(r.get("stop_duration_s"), "{:.3f}"), str(r["vision_frames_rejected"]),
                   "YES" if r["field_crossed"] else "no"] for r in study.get("rows", [])]
    tables = [("The paper's claims, as measured", ["claim", "paper", "measured", "holds"], claim_rows),
              ("Explicit laws (see docs/empc.md for the formulation choices behind the counts)",
               ["axis", "critical regions", "paper", "tree depth", "build (s)"], law_rows),
              ("Why, where a claim fails (measured)", ["note"], [[n] for n in notes]),
              ("Results table", [h for _, h, _ in COLUMNS], table_rows)]
    drive = any("thermal_window_s" in r for r in rows)
    tables.append(("Actuator duty (docs/duty.md): " + (f"I^2t over a sliding {THERMAL_WINDOW_S:g} s window, or the "
                                                      "run if shorter" if drive else "n/a: no motors at kinematic "
                                                      "fidelity"),
                   ["path", "controller", "axis"] + [h for _, h, *_ in DUTY_COLUMNS], duty_rows(rows)))
    tables.append(("What each limit constrains", ["limit", "constrains"], [list(x) for x in LIMITS]))
    skew_rows = [[str(r["path"]), r["controller"], r["sync"], f"{1e3 * r['max_skew_m']:.2f}", str(r["flange_contacts"]),
                  f"{r['max_error_m']:.4f}"] for r in meta.get("bridge_skew", [])]
    if skew_rows:
        tables.append(("Bridge skew alongside (docs/skew.md): the rows above keep the paper's rigid crane; the same "
                       "runs with the planar bridge, its skew stop at 1 m so that each run ends",
                       ["path", "controller", "scheme", "max skew (mm)", "flange contacts", "max dP (m)"], skew_rows))
    if fault_rows:
        tables.append((f"Faults: {study['controller']} on path {study['path']}, each fault injected at 6 s "
                       "(supervisor outcome; max dP while tracking)",
                       ["fault", "outcome", "max dP (m)", "trip at (s)", "stop took (s)", "frames rejected",
                        "field crossed"], fault_rows))
    return title, intro, tables


def markdown(rows, checks, meta, figures, notes=()) -> str:
    """The report as Markdown; figures are referenced by file name (they sit beside it)."""
    title, intro, tables = _sections(rows, checks, meta, notes)
    lines = [f"# {title}", "", intro, ""]
    for heading, header, body in tables:
        lines += [f"## {heading}", "", "| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in body] + [""]
    lines += ["## Figures", ""] + [f"### {k}\n\n![{k}]({Path(f).name})\n" for k, f in figures.items()]
    return "\n".join(lines) + "\n"


def html_report(rows, checks, meta, figures, notes=()) -> str:
    """The report as one self-contained HTML page (figures inlined as base64 PNG)."""
    title, intro, tables = _sections(rows, checks, meta, notes)
    e = html.escape
    parts = [f"<h1>{e(title)}</h1>", f"<p>{e(intro)}</p>"]
    for heading, header, body in tables:
        parts.append(f"<h2>{e(heading)}</h2><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in body]
        parts.append("</table>")
    parts.append("<h2>Figures</h2>")
    for key, f in figures.items():
        data = base64.b64encode(Path(f).read_bytes()).decode()
        parts.append(f'<h3>{e(key)}</h3><img alt="{e(key)}" src="data:image/png;base64,{data}" style="max-width:100%">')
    style = "body{font-family:sans-serif;max-width:1400px;margin:auto}td,th{border:1px solid #ccc;padding:2px 6px}"
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>{style}</style>"
            f"</head><body>{''.join(parts)}</body></html>")


def write_report(out: Path, rows, checks, meta, figures, notes=()) -> dict:
    """Write results.json, report.md and report.html into ``out``; returns their paths."""
    payload = json_text({**meta, "rows": rows, "claims": checks, "notes": list(notes)})
    files = {
        "results": atomic_write_text(out / "results.json", payload),
        "report_md": atomic_write_text(out / "report.md", markdown(rows, checks, meta, figures, notes)),
        "report_html": atomic_write_text(out / "report.html", html_report(rows, checks, meta, figures, notes)),
    }
    return {k: str(v) for k, v in files.items()}
