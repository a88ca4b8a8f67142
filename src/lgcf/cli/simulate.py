"""``lgcf simulate``: both axes on a desired path with one position controller; figure, interactive page,
results, summary.

A run's files are named by what distinguishes it (:func:`run_stem`), and a run never replaces an earlier run's
files unless ``--force``. A path the facility or the rover cannot follow gives one ``lgcf: warning: ...`` line
per problem (time and value), or with ``--strict`` the error.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..choices import FIDELITIES, SENSORS
from ..fields import SEED
from ..params.schema import SYNC_SCHEMES, with_values
from ..position.registry import CONTROLLERS
from .common import (
    add_config_option,
    add_force_option,
    declared_option,
    output_dir,
    params_from_args,
    print_json,
    refuse_earlier_run,
)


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
    p.add_argument("--log-packets", action="store_true",
                   help="also write the controller unit's inputs as a packet log (<stem>_packets.csv; lgcf replay "
                        "reads it)")
    add_force_option(p)
    p.add_argument("--strict", action="store_true",
                   help="refuse a path the facility or the rover cannot follow instead of warning")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def config_digest(params, faults, path: str) -> str:
    """8 hex digits of SHA-256 over what the run's name does not show: the parameters of ``--config`` where they
    differ from the paper's (``--sync`` is in the name), the faults and a CSV path's content; '' when there is
    none of these."""
    import hashlib
    import json

    from ..params import FacilityParams

    parts = {}
    if params.to_dict() != FacilityParams().to_dict():
        parts["params"] = params.to_dict()
    if faults:
        parts["faults"] = [f.label() for f in faults]
    if Path(path).suffix.lower() == ".csv":
        parts["path"] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    if not parts:
        return ""
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:8]


def run_stem(args, params, sensors: tuple, digest: str) -> str:
    """The run's file stem: simulate_<path>_<controller>_<fidelity>_seed<N>, then the planar bridge's scheme,
    the sensors beyond the vision alone (joined by +) and the :func:`config_digest` where they apply."""
    path_tag = f"path{args.path}" if args.path.isdigit() else Path(args.path).stem
    stem = f"simulate_{path_tag}_{args.controller}_{args.fidelity}_seed{args.seed}"
    if params.bridge.planar:
        stem += f"_{params.bridge.sync}"
    if sensors != ("vision",):
        stem += "_" + "+".join(sensors)
    return f"{stem}_{digest}" if digest else stem


def load_checked_path(args, params):
    """The run's path, each :class:`~lgcf.paths.PathWarning` one ``lgcf: warning:`` line on stderr, or with
    ``--strict`` the first one as the error."""
    import sys
    import warnings

    from ..errors import LgcfError
    from ..paths import PathWarning, load_path

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PathWarning)
        desired = load_path(args.path, seed=args.seed, params=params)
    for w in caught:
        if not issubclass(w.category, PathWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        elif args.strict:
            raise LgcfError(f"--strict: {w.message}")
        else:
            print(f"lgcf: warning: {w.message}", file=sys.stderr)
    return desired


def fault_windows(faults, duration_s: float) -> list:
    """The faults' windows (:class:`~lgcf.analysis.figures_run.Window`): a fault with a duration to its end,
    any other to the run's end."""
    from ..analysis.figures_run import Window

    return [Window(f.label(), f.start_s, min(f.end_s, duration_s) if "duration_s" in f.spec.fields else duration_s)
            for f in faults]


def faults_from_args(args, params) -> tuple:
    """The faults named by ``--faults`` and ``--fault``."""
    from ..safety.faults import load_faults, parse_fault

    faults = load_faults(args.faults, params) if args.faults else ()
    return (*faults, *(parse_fault(text, params) for text in args.fault))


def run_title(result, args, digest: str) -> str:
    """The figure's and the page's title: path, controller, fidelity, sensors, seed and configuration."""
    config = Path(args.config).name if args.config else "the paper's parameters"
    config += f", digest {digest}" if digest else ""
    return (f"{result.meta['path']}: {args.controller}, {args.fidelity} fidelity, sensors "
            f"{'+'.join(result.meta['sensors'])}, seed {args.seed}, config {config}")


def run(args) -> int:
    from ..analysis.figures import plot_skew
    from ..analysis.figures_run import plot_run, run_page
    from ..fileio import atomic_write_text, output_set
    from ..sim.api import simulate

    params = configured = params_from_args(args)
    if args.sync:
        params = with_values(params, {"bridge.model": "planar", "bridge.sync": args.sync})
    faults = faults_from_args(args, params)
    sensors = tuple(filter(None, (n.strip() for n in args.sensors.split(","))))
    desired = load_checked_path(args, params)
    digest = config_digest(configured, faults, args.path)
    stem = run_stem(args, params, sensors, digest)
    names = {"figure": f"{stem}.png", "results": f"{stem}.npz", "page": f"{stem}.html"}
    if params.bridge.planar:
        names["skew_figure"] = f"{stem}_skew.png"
    if args.log_packets:
        names["packets"] = f"{stem}_packets.csv"
    out = output_dir(args.out, files=tuple(names.values()))
    refuse_earlier_run(out, names.values(), args.force)
    result = simulate(desired, args.controller, args.fidelity, params, args.seed, faults, sensors,
                      packet_log=args.log_packets)
    files = {key: str(out / name) for key, name in names.items()}
    title = run_title(result, args, digest)
    events, windows = result.metrics["events"], fault_windows(faults, desired.duration_s)
    with output_set(out, "lgcf simulate") as staged:
        plot_run(result.signals, params, events, windows, staged.staging / names["figure"], title)
        meta = (f"lgcf simulate {result.meta['lgcf_version']}: run file {names['results']} "
                f"(lgcf export, lgcf compare read it)")
        atomic_write_text(staged.staging / names["page"], run_page(result.signals, params, events, windows, title,
                                                                   meta))
        if "skew_figure" in names:
            plot_skew(result.signals, result.metrics["bridge"], staged.staging / names["skew_figure"],
                      title=f"{result.meta['path']}, {args.controller}, {params.bridge.sync}")
        result.save(staged.staging / names["results"])
        if args.log_packets:
            atomic_write_text(staged.staging / names["packets"], result.packet_log)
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
