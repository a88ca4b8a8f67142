"""Tracking cost of a plant that departs from the controllers' nominal model (drive fidelity).

Each case sets the true plant apart from the nominal (``[plant]`` overrides: the controllers, their gains,
feed-forward and models keep Table 1's values) on both axes: mass +/-20 %, rolling friction 0.03 or 0.08
(nominal 0.05), and the motors' R, L and psi_f together +/-10 %. The option cases set a drive or timing
option on plant and controllers alike (the readings of docs/mismatch.md). Prints max dP per path,
controller and case and its change from the default run.

Run: python examples/mismatch_study.py [--paths 1 2 3 4] [--controllers lqi empc empc-preview]
     [--cases nominal mass-20 ... torque=current ...] [--seed 0] [--workers 2]
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

from lgcf.params import FacilityParams, with_plant_values, with_values
from lgcf.sim.api import simulate

AXES = ("crane", "trolley")


def motor_scale(factor: float) -> dict:
    p = FacilityParams()
    return {f"{a}.motor.{k}": factor * getattr(p.axis(a).motor, k) for a in AXES
            for k in ("resistance_ohm", "inductance_h", "flux_wb")}


CASES = {
    "nominal": {},
    "mass-20": {f"{a}.mass_kg": 0.8 * FacilityParams().axis(a).mass_kg for a in AXES},
    "mass+20": {f"{a}.mass_kg": 1.2 * FacilityParams().axis(a).mass_kg for a in AXES},
    "mu=0.03": {f"{a}.rolling_friction": 0.03 for a in AXES},
    "mu=0.08": {f"{a}.rolling_friction": 0.08 for a in AXES},
    "RLpsi-10": motor_scale(0.9),
    "RLpsi+10": motor_scale(1.1),
}


# options of the drive and the command timing, set for everything (not a mismatch)
OPTIONS = {
    "torque=current": {"drive.torque_limit": "current"},
    "speed-delayed": {"sensors.encoder_speed_delayed": True},
    "cmd-delay-1": {"position_loop.command_delay_steps": 1},
}


def run(job):
    path, controller, case, seed = job
    params = (with_values(FacilityParams(), OPTIONS[case]) if case in OPTIONS
              else with_plant_values(FacilityParams(), CASES[case]))
    m = simulate(path, controller, "drive", params, seed).metrics
    return job, m["max_error_m"], m["rms_error_m"], m["constraint_violations"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", nargs="+", type=int, default=[1, 2, 3, 4])
    ap.add_argument("--controllers", nargs="+", default=["lqi", "empc", "empc-preview"])
    ap.add_argument("--cases", nargs="+", choices=[*CASES, *OPTIONS], default=list(CASES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    cases = ["nominal", *[c for c in args.cases if c != "nominal"]]
    jobs = [(p, c, case, args.seed) for p in args.paths for c in args.controllers for case in cases]
    with ProcessPoolExecutor(args.workers) as pool:
        results = {job: rest for job, *rest in pool.map(run, jobs)}
    print(f"{'path':>4} {'controller':>12} {'case':>9} {'max dP (m)':>11} {'RMS dP (m)':>11} {'change':>8} "
          f"{'violations':>10}")
    for p in args.paths:
        for c in args.controllers:
            ref = results[p, c, "nominal", args.seed][0]
            for case in cases:
                mx, rms, viol = results[p, c, case, args.seed]
                print(f"{p:>4} {c:>12} {case:>9} {mx:11.4f} {rms:11.4f} {100 * (mx / ref - 1):+7.1f}% {viol:10d}")


if __name__ == "__main__":
    main()
