"""Tracking study: the paper's explicit MPC against the preview MPC on the rover estimator, at drive fidelity.

For each path and seed: max and RMS dP of both controllers, the estimation floor (max error of the estimator's
own rover position at the control instants) and the preview's max dP over that floor; then the error budget
of the preview controller, switching off in turn the vision noise, the vision delay, the drive (kinematic
fidelity: ideal speed loop), the drives' saturation (the motors' rated currents, hence the Eq. 7 current
limits, threefold: the drives then deliver the controller's 1.558 / 2.608 m/s^2) and, at kinematic fidelity,
the acceleration and speed limits (tenfold): what the estimator alone leaves.

With ``--sensors CONFIG ...`` (each a comma-separated set of vision, cable-angle, telemetry) the preview MPC runs
on the fusion estimator of each configuration instead (docs/sensors.md): max and RMS dP, the estimation floor,
max / floor, violations and sensors excluded (none should be in runs without faults); ``--sensor-budget``
adds each configuration's error budget, switching off in turn each sensor's noise, latency, rate limit (its
period made 0.5 ms (telemetry 1 ms, vision the control period)), the cable's bow and the biases, and the drive.

Run: python examples/tracking_study.py [--seeds N] [--paths 1 2 3 4 ...] [--sigma 0.01] [--workers W]
         [--sensors vision,cable-angle ...] [--sensor-budget] [--set KEY=VALUE ...]
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

from lgcf.events import EventKind, read_events
from lgcf.params import FacilityParams, with_values
from lgcf.sim.api import simulate
from lgcf.studies.reproduce import rover_offset_m

LIMITS_X10 = {f"{a}.{k}": v for a, lim in (("crane", (15.58, 50.0)), ("trolley", (26.08, 35.0)))
              for k, v in zip(("accel_limit_mps2", "speed_limit_mps"), lim, strict=True)}
STRONG_MOTORS = {"crane.motor.rated_current_a": 3 * 63.0, "trolley.motor.rated_current_a": 3 * 20.0}
# a noiseless camera's frames of an axis the rover stands still on repeat bit for bit: the supervisor takes
# them for a frozen camera (docs/sensors.md), that axis's estimate dead-reckons from the start, and the watchdog
# would stop the facility (3 s without a frame; past the largest allowed standard deviation, 1000 m, 18 s into
# paths 1 and 2), so the condition switches the supervisor's trips off
NOISELESS_VISION = {"sensors.vision_noise_m": 0.0, "supervisor.enabled": 0}
BUDGET = {
    "as is": ({}, "drive"),
    "no vision noise": (NOISELESS_VISION, "drive"),
    "no vision delay": ({"sensors.vision_delay_samples": 0}, "drive"),
    "no drive lag (kinematic)": ({}, "kinematic"),
    "no drive saturation (I_N x3)": (STRONG_MOTORS, "drive"),
    "no drive lag, no limits (x10)": (LIMITS_X10, "kinematic"),
}


# per sensor: what its budget switches off (label -> overrides)
SENSOR_BUDGET = {
    "vision": {"vision noise": NOISELESS_VISION, "vision delay": {"sensors.vision_delay_samples": 0},
               "vision rate (200 Hz)": {"sensors.vision_period_s": 0.005}},
    "cable-angle": {"angle noise": {"cable_angle.noise_rad": 0.0, "cable_angle.quantisation_rad": 0.0},
                    "angle latency": {"cable_angle.latency_s": 0.0},
                    "angle rate (2 kHz)": {"cable_angle.period_s": 0.0005},
                    "angle bias": {"cable_angle.bias_rad": 0.0, "cable_angle.bias_walk_rad_rts": 0.0},
                    "cable bow (massless cable)": {"rover.cable_mass_kgpm": 0.0}},
    "telemetry": {"telemetry noise": {"telemetry.accel_noise_mps2": 0.0, "telemetry.speed_noise_mps": 0.0},
                  "telemetry latency and loss": {"telemetry.latency_min_s": 0.0, "telemetry.latency_max_s": 0.0,
                                                 "telemetry.loss_prob": 0.0},
                  "telemetry rate (1 kHz)": {"telemetry.period_s": 0.001},
                  "telemetry bias": {"telemetry.accel_bias_mps2": 0.0, "telemetry.accel_bias_walk_mps2_rts": 0.0,
                                     "telemetry.speed_bias_mps": 0.0, "telemetry.speed_bias_walk_mps_rts": 0.0}},
}


def run(job):
    path, controller, fidelity, overrides, seed, *sensors = job
    r = simulate(path, controller, fidelity, with_values(FacilityParams(), overrides), seed,
                 sensors=tuple(sensors[0].split(",")) if sensors else ("vision",))
    excluded = sum(e.kind is EventKind.SENSOR_EXCLUDED for e in read_events(r.metrics["events"]))
    return (r.metrics["max_error_m"], r.metrics["rms_error_m"], rover_offset_m(r.signals),
            r.metrics["constraint_violations"], excluded)


def sensor_study(pool, args, noise) -> None:
    """The preview MPC on each sensor configuration of ``args.sensors``: the table and, with
    ``args.sensor_budget``, the error budgets."""
    seeds = range(args.seeds)
    print(f"preview MPC on the fusion estimator, drive fidelity, seeds 0..{args.seeds - 1} (worst over seeds)")
    print(f"{'sensors':>28} {'path':>10} | {'max':>7} {'rms':>7} {'floor':>7} {'ratio':>6} {'viol':>4} {'excl':>4}")
    for config in args.sensors:
        for path in args.paths:
            res = list(pool.map(run, [(path, "empc-preview", "drive", noise, s, config) for s in seeds]))
            worst, floor = max(r[0] for r in res), max(r[2] for r in res)
            print(f"{config:>28} {path:>10} | {worst:7.4f} {max(r[1] for r in res):7.4f} {floor:7.4f} "
                  f"{worst / floor:6.2f} {sum(r[3] for r in res):4d} {sum(r[4] for r in res):4d}", flush=True)
    if not args.sensor_budget:
        return
    for config in args.sensors:
        print(f"\nerror budget, {config}, worst over paths {' '.join(args.paths)} and seeds: max / RMS dP, "
              "estimation floor, max / floor")
        budget = {"as is": ({}, "drive")}
        for sensor in config.split(","):
            budget.update({f"no {label}": (o, "drive") for label, o in SENSOR_BUDGET[sensor].items()})
        budget["no drive lag (kinematic)"] = ({}, "kinematic")
        for label, (overrides, fidelity) in budget.items():
            jobs = [(p, "empc-preview", fidelity, {**noise, **overrides}, s, config) for p in args.paths for s in seeds]
            res = list(pool.map(run, jobs))
            worst, floor = max(r[0] for r in res), max(r[2] for r in res)
            print(f"{label:>36}: {worst:.4f} / {max(r[1] for r in res):.4f}, {floor:.4f}, {worst / floor:.2f}",
                  flush=True)


def study_parser(description: str) -> argparse.ArgumentParser:
    """The options both tracking studies take: seeds, paths, vision noise, workers."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--paths", nargs="+", default=["1", "2", "3", "4"])
    ap.add_argument("--sigma", type=float, default=0.01, help="vision noise sigma (m)")
    ap.add_argument("--workers", type=int, default=None)
    return ap


def main() -> None:
    ap = study_parser(__doc__.splitlines()[0])
    ap.add_argument("--no-budget", action="store_true")
    ap.add_argument("--sensors", nargs="+", metavar="CONFIG", help="sensor configurations (comma-separated sets)")
    ap.add_argument("--sensor-budget", action="store_true", help="the error budget of each sensor configuration")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a parameter override, e.g. rover.cable_mass_kgpm=0.065 (repeatable)")
    args = ap.parse_args()
    noise = {"sensors.vision_noise_m": args.sigma}
    noise.update({k.strip(): float(v) for k, _, v in (item.partition("=") for item in args.set)})
    seeds = range(args.seeds)
    with ProcessPoolExecutor(args.workers) as pool:
        if args.sensors:
            sensor_study(pool, args, noise)
            return
        print(f"sigma = {args.sigma} m, drive fidelity, seeds 0..{args.seeds - 1} (worst over seeds)")
        print(f"{'path':>10} | {'empc max':>8} {'rms':>7} | {'preview max':>11} {'rms':>7} {'floor':>7} "
              f"{'ratio':>6} {'viol':>4}")
        for path in args.paths:
            base = list(pool.map(run, [(path, "empc", "drive", noise, s) for s in seeds]))
            prev = list(pool.map(run, [(path, "empc-preview", "drive", noise, s) for s in seeds]))
            floor = max(p[2] for p in prev)
            worst = max(p[0] for p in prev)
            print(f"{path:>10} | {max(b[0] for b in base):8.4f} {max(b[1] for b in base):7.4f} | {worst:11.4f} "
                  f"{max(p[1] for p in prev):7.4f} {floor:7.4f} {worst / floor:6.2f} {sum(p[3] for p in prev):4d}")
        if args.no_budget:
            return
        print("\nerror budget of the preview MPC, worst over paths and seeds: max / RMS dP, estimation floor, "
              "max / floor, violations")
        for label, (overrides, fidelity) in BUDGET.items():
            jobs = [(p, "empc-preview", fidelity, {**noise, **overrides}, s) for p in args.paths for s in seeds]
            res = list(pool.map(run, jobs))
            worst, floor = max(r[0] for r in res), max(r[2] for r in res)
            print(f"{label:>36}: {worst:.4f} / {max(r[1] for r in res):.4f}, {floor:.4f}, {worst / floor:.2f}, "
                  f"{sum(r[3] for r in res)}")


if __name__ == "__main__":
    main()
