"""``lgcf simulate``: both axes on a desired path with one position controller; figure, results, summary."""

from __future__ import annotations

import sys
from pathlib import Path

from ..choices import FIDELITIES, SENSORS
from ..fields import SEED
from ..params.schema import SYNC_SCHEMES, with_values
from ..position.registry import CONTROLLERS
from .common import add_config_option, declared_option, output_dir, params_from_args, print_json


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate the position loop of both axes on a path")
    p.add_argument("--path", default="1", metavar="{1,2,3,4,figure8,slalom,estop,accel-step,FILE.csv}",
                   help="built-in path or CSV (t,x,y)")
    p.add_argument("--controller", default="pi", choices=list(CONTROLLERS),
                   help="position controller of both axes (default pi)")
    p.add_argument("--fidelity", default="kinematic", choices=list(FIDELITIES),
                   help="kinematic (ideal speed loop) or drive (the full three-loop servo); default kinematic")
    p.add_argument("--seed", type=declared_option("--seed", SEED), default=0,
                   help="seed of path noise and sensors (default 0)")
    p.add_argument("--sensors", default="vision", metavar=",".join(SENSORS),
                   help="the rover's sensors, any of them comma-separated (default vision, the paper's; "
                        "others need a preview controller; docs/sensors.md)")
    add_config_option(p)
    p.add_argument("--sync", choices=SYNC_SCHEMES,
                   help="the crane as a planar bridge (two end trucks, per-wheel drive trains; needs --fidelity "
                        "drive) synchronised by this scheme; default: bridge.model of the parameters (rigid)")
    p.add_argument("--fault", action="append", default=[], metavar="KIND:KEY=VALUE,...",
                   help="inject a fault, e.g. vision_dropout:start_s=5,duration_s=1 (repeatable)")
    p.add_argument("--faults", metavar="FILE.toml", help="faults from a TOML file ([[faults]] tables)")
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default ./out)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def faults_from_args(args, params) -> tuple:
    """The faults named by ``--faults`` and ``--fault``."""
    from ..safety.faults import load_faults, parse_fault

    faults = load_faults(args.faults, params) if args.faults else ()
    return (*faults, *(parse_fault(text, params) for text in args.fault))


def run(args) -> int:
    from ..analysis.figures import plot_runs, plot_skew
    from ..fileio import output_set
    from ..sim.api import simulate

    params = params_from_args(args)
    if args.sync:
        params = with_values(params, {"bridge.model": "planar", "bridge.sync": args.sync})
    faults = faults_from_args(args, params)
    path_tag = f"path{args.path}" if args.path.isdigit() else Path(args.path).stem
    stem = f"simulate_{path_tag}_{args.controller}_{args.fidelity}_seed{args.seed}"
    if params.bridge.planar:
        stem += f"_{params.bridge.sync}"
    names = {"figure": f"{stem}.png", "results": f"{stem}.npz"}
    if params.bridge.planar:
        names["skew_figure"] = f"{stem}_skew.png"
    out = output_dir(args.out, files=tuple(names.values()))
    sensors = tuple(filter(None, (n.strip() for n in args.sensors.split(","))))
    result = simulate(args.path, args.controller, args.fidelity, params, args.seed, faults, sensors)
    files = {key: str(out / name) for key, name in names.items()}
    with output_set(out, "lgcf simulate") as staged:
        plot_runs({args.controller: result.signals}, staged.staging / names["figure"],
                  title=f"{result.meta['path']}, {args.controller}")
        if "skew_figure" in names:
            plot_skew(result.signals, result.metrics["bridge"], staged.staging / names["skew_figure"],
                      title=f"{result.meta['path']}, {args.controller}, {params.bridge.sync}")
        result.save(staged.staging / names["results"])
    m = result.metrics
    if m["ignored_parameters"]:
        print(f"lgcf: warning: {args.fidelity} fidelity ignores {', '.join(m['ignored_parameters'])} (set, they "
              "change nothing)", file=sys.stderr)
    bridge = m.get("bridge", {})
    skew = {"max_skew_m": bridge.get("max_skew_m"), "flange_contacts": bridge.get("flange_contacts"),
            "wheel_slip": bridge.get("wheels"), "sync": bridge.get("sync")}
    if args.json:
        print_json({**m, **skew, "files": files, "path": result.meta["path"], "controller": args.controller,
                    "sensors": result.meta["sensor_stats"]})
        return 0
    print(f"path {result.meta['path']}, controller {args.controller}, fidelity {args.fidelity}, seed {args.seed}, "
          f"sensors {','.join(result.meta['sensors'])}")
    for axis in ("crane", "trolley"):
        a = m[axis]
        print(f"  {axis:8s} max dP {a['max_error_m']:.4f} m  RMS {a['rms_error_m']:.4f} m  "
              f"peak v {a['peak_speed_mps']:.3f} m/s  violations {sum(a['violations'].values())}")
        duty = (f"    duty: {a['accel_limit_fraction']:.1%} of steps at a_max  "
                f"RMS jerk {a['rms_jerk_mps3']:.1f} m/s^3  "
                f"axis a > a_max on {a['accel_excursions_axis']} steps")
        if "motor_rms_current_a" in a:
            duty += (f"  RMS current {max(a['motor_rms_current_a']):.1f} A (I_N {a['rated_current_a']:g} A)  "
                     f"I^2t load {max(a['motor_thermal_load']):.2f} ({m['thermal_window_s']:g} s)  "
                     f"regen {a['regen_energy_j'] / 1e3:.1f} kJ  peak bus {a['peak_bus_current_a']:.1f} A")
        print(duty)
    print(f"  combined max dP {m['max_error_m']:.4f} m  RMS {m['rms_error_m']:.4f} m  "
          f"eps_h {m['eps_h']:.4f}  eps_v {m['eps_v']:.2e}  violations {m['constraint_violations']}")
    if bridge:
        slipping = [f"{w['axis']} {w['motor']}" for w in bridge["wheels"] if w["slip_time_s"] > 0]
        print(f"  bridge ({bridge['sync']}): max skew {bridge['max_skew_m'] * 1e3:.2f} mm  flange contacts "
              f"{bridge['flange_contacts']}  slipping wheels: {', '.join(slipping) or 'none'}")
    else:
        print("  bridge: rigid (one body, no skew)")
    for e in m["events"]:
        print(f"  event at {e['t_s']:.3f} s: {e['event']} {e.get('fault', '')}{e.get('reason', '')}")
    print(f"  wrote {', '.join(files.values())}")
    return 0
