"""Which assumption each of the paper's claims depends on.

The claims of Sec. 5 (EMPC max dP < 0.2 m, eps_h < 0.125 (Eq. 41), eps_v < 4.5e-4 (Eq. 42), EMPC < LQI < PI
on each path) are measured again with one assumption of lgcf's default reading changed at a time: where a
claim fails by default and holds under a condition, that condition is what the paper's simulation must have
had. :func:`condition_job` says what each condition changes in a run; :func:`assumption_table` evaluates the
claims on the runs.
"""

from __future__ import annotations

from ..params import FacilityParams, with_values
from ..position.formulation import paper_literal
from ..position.registry import controller_spec
from .report import PAPER_CONTROLLERS, paper_claims

# (key, what the condition changes against lgcf's default reading)
CONDITIONS = (
    ("default", "lgcf's default reading"),
    ("eq20-literal", "Eq. 20 as printed (Riccati of Q alone), every limit of Eq. 19 hard"),
    ("no-vision-delay", "no vision delay: each frame used at the instant it is taken"),
    ("vision-control-rate", "vision at the control rate Ts (no 50 ms hold), same 50 ms latency"),
    ("perfect-vision", "the rover's position at t_k exactly (no delay, hold or noise), held over the horizon"),
    ("known-path", "the rover's path known: the MPC previews its position, speed and acceleration at t_k "
                   "(lgcf's preview law); PI and LQI follow its position"),
    ("ideal-drives", "ideal drives: kinematic fidelity (the speed command is the axis speed)"),
)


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
    elif key == "known-path":
        source = "path"
        controller = controller_spec(controller).preview_variant or controller
    elif key == "ideal-drives":
        fidelity = "kinematic"
    return path, controller, fidelity, params, seed, source


def assumption_table(rows_of: dict, paths, controllers) -> dict:
    """The claims under every condition: ``rows_of[key][(path, controller)]`` are the result rows of
    condition ``key`` (the controller named as in the paper). Returns {"conditions": [{key, label}],
    "claims": [{claim, paper, cells: {key: {measured, holds}}}]}; ``controllers`` must include one of
    :data:`PAPER_CONTROLLERS`, the best present standing for the EMPC."""
    order = [c for c in PAPER_CONTROLLERS if c in controllers]
    table = {key: paper_claims(rows_of[key], paths, order[0], order) for key, _ in CONDITIONS}
    claims = []
    for i, claim in enumerate(table["default"]):
        cells = {key: {"measured": table[key][i]["measured"], "holds": table[key][i]["holds"]} for key, _ in CONDITIONS}
        claims.append({"claim": claim["claim"], "paper": claim["paper"], "cells": cells})
    return {"conditions": [{"key": k, "label": label} for k, label in CONDITIONS], "claims": claims}
