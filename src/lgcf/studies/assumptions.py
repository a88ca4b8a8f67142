"""Which assumption each of the paper's claims depends on.

The claims of Sec. 5 (EMPC max dP < 0.2 m, eps_h < 0.125 (Eq. 41), eps_v < 4.5e-4 (Eq. 42), EMPC < LQI < PI
on each path) are measured again with one assumption of lgcf's default reading changed at a time, every
controller of a condition given the same information: where a claim fails by default and holds under a
condition, the claim needs that assumption, or (``vision-estimate``) a realisable controller meets it.
:func:`condition_job` says what each condition changes in a run; :func:`assumption_table` evaluates the claims
on the runs; :func:`summary` reads the table in one sentence.
"""

from __future__ import annotations

from ..params import FacilityParams, with_values
from ..position.formulation import paper_literal
from ..position.registry import controller_spec
from .report import PAPER_CONTROLLERS, paper_claims

# (key, what the condition changes against lgcf's default reading: one assumption each, the same information
# for every controller of a condition)
CONDITIONS = (
    ("default", "lgcf's default reading: every controller on the paper's vision (20 Hz, 0.01 m, one frame late)"),
    ("eq20-literal", "Eq. 20 as printed (Riccati of Q alone), every limit of Eq. 19 hard"),
    ("no-vision-delay", "no vision delay: each frame used at the instant it is taken"),
    ("vision-control-rate", "vision at the control rate Ts (no 50 ms hold), same 50 ms latency"),
    ("perfect-vision", "every controller the rover's position at t_k exactly (no delay, hold or noise); the MPC "
                       "holds it over the horizon"),
    ("vision-estimate", "every controller the rover estimator's prediction from the paper's vision (the delay "
                        "removed): the MPC is lgcf's preview law over it; PI and LQI follow its position"),
    ("told-future", "every controller the rover's own path (position, speed and acceleration at t_k): the MPC, "
                    "lgcf's preview law, is told the rover's future over its horizon; PI and LQI follow its "
                    "position"),
    ("ideal-drives", "ideal drives: kinematic fidelity (the speed command is the axis speed)"),
)
# what each condition's sensors are, for the summary (the conditions that are no sensor say what they assume)
SENSING = {"default": "the paper's vision", "eq20-literal": "the paper's vision",
           "no-vision-delay": "the vision without its delay", "vision-control-rate": "vision at the control rate",
           "perfect-vision": "the rover's true position (no sensor)", "vision-estimate": "the paper's vision",
           "told-future": "the rover's own future path (no sensor)", "ideal-drives": "the paper's vision"}


def condition_job(key: str, path, controller: str, fidelity: str, params: FacilityParams, seed: int) -> tuple:
    """The run (path, controller, fidelity, params, seed, reference source) that measures ``controller`` on
    ``path`` under condition ``key``; equal tuples are the same run."""
    source = "vision"
    s = params.sensors
    if key == "eq20-literal" and "paper-law" in controller_spec(controller).studies:
        params = paper_literal(params)
    elif key == "no-vision-delay":
        params = with_values(params, {"sensors.vision_delay_samples": 0})
    elif key == "vision-control-rate":
        Ts = params.position_loop.Ts
        params = with_values(params, {"sensors.vision_period_s": Ts,
                                      "sensors.vision_delay_samples": round(s.vision_delay_samples
                                                                            * s.vision_period_s / Ts)})
    elif key == "perfect-vision":
        source = "path"
    elif key in ("vision-estimate", "told-future"):
        source = "estimate" if key == "vision-estimate" else "path"
        controller = controller_spec(controller).preview_variant or controller
    elif key == "ideal-drives":
        fidelity = "kinematic"
    return path, controller, fidelity, params, seed, source


UNREALISABLE = ("perfect-vision", "told-future")  # conditions no sensor gives


def summary(assumptions: dict, fidelity: str) -> str:
    """The reading of the table: which controller, on which sensors, meets every claim of the paper (the
    conditions whose column holds throughout), and which realisable one meets the paper's bounds, with the
    claims it fails beside the others given the same information."""
    if not assumptions:
        return ""
    claims, mpc_of = assumptions["claims"], assumptions["mpc_of"]
    keys = [c["key"] for c in assumptions["conditions"]]
    met = [k for k in keys if all(c["cells"][k]["holds"] for c in claims)]
    out = [f"At {fidelity} fidelity every claim of the paper holds for "
           + ("; ".join(f"{mpc_of[k]} on {SENSING[k]} (condition {k})" for k in met) if met else "no condition")
           + (", which no sensor gives." if met and all(k in UNREALISABLE for k in met) else ".")]
    bounds = [c for c in claims if c["paper"] != "ranking"]
    for k in keys:
        if k in UNREALISABLE or not all(c["cells"][k]["holds"] for c in bounds):
            continue
        values = ", ".join(f"{c['claim'].split(' ', 1)[1].split(' (')[0]}: {c['cells'][k]['measured']:.3g}"
                           for c in bounds)
        failed = [c["claim"].split(":")[0] for c in claims if not c["cells"][k]["holds"]]
        out.append(f"On {SENSING[k]}, {mpc_of[k]} (condition {k}) meets the paper's bounds ({values})"
                   + (f"; the ranking fails on {', '.join(failed)}, where a controller given the same "
                      "information is better." if failed else ", and the ranking on every path."))
    if len(out) == 1:
        out.append("No realisable controller meets the paper's bounds.")
    return " ".join(out)


def assumption_table(rows_of: dict, paths, controllers) -> dict:
    """The claims under every condition: ``rows_of[key][(path, controller)]`` are the result rows of
    condition ``key`` (the controller named as in the paper). Returns {"conditions": [{key, label}],
    "claims": [{claim, paper, cells: {key: {measured, holds}}}], "controllers": the paper's order present,
    "mpc_of": {key: the controller run in place of the best}}; ``controllers`` must include one of
    :data:`PAPER_CONTROLLERS`, the best present standing for the EMPC."""
    order = [c for c in PAPER_CONTROLLERS if c in controllers]
    table = {key: paper_claims(rows_of[key], paths, order[0], order) for key, _ in CONDITIONS}
    claims = []
    for i, claim in enumerate(table["default"]):
        cells = {key: {"measured": table[key][i]["measured"], "holds": table[key][i]["holds"]} for key, _ in CONDITIONS}
        claims.append({"claim": claim["claim"], "paper": claim["paper"], "cells": cells})
    mpc_of = {key: condition_job(key, 1, order[0], "kinematic", FacilityParams(), 0)[1] for key, _ in CONDITIONS}
    return {"conditions": [{"key": k, "label": label} for k, label in CONDITIONS], "claims": claims,
            "controllers": order, "mpc_of": mpc_of}
