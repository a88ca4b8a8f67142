"""``lgcf replay``: a recorded packet log fed through the controller unit; its commands and events written.

The log (``lgcf simulate --log-packets``, or recorded at the facility in the same format:
:mod:`lgcf.controller.packets`) names the controller, its estimator and its nominal parameters; the unit built
from them takes the log's inputs step by step and gives the speed commands, which for a simulated run's log
are that run's commands bit for bit.
"""

from __future__ import annotations

from pathlib import Path

from .common import add_force_option, output_dir, print_json, refuse_earlier_run


def register(subparsers) -> None:
    p = subparsers.add_parser("replay", help="feed a packet log through the controller unit; write its commands")
    p.add_argument("log", metavar="LOG.csv", help="a packet log (lgcf simulate --log-packets; docs/cli.md)")
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default ./out)")
    add_force_option(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def commands_csv(replay) -> str:
    """The replay's time series as CSV text: instant, each axis's command and reference, the mode."""
    header = "t_s,crane_speed_cmd_mps,trolley_speed_cmd_mps,crane_reference_m,trolley_reference_m,mode"
    rows = (",".join(map(repr, (float(t), *map(float, c), *map(float, r), float(m))))
            for t, c, r, m in zip(replay.t_s, replay.commands_mps, replay.reference_m, replay.mode, strict=True))
    return "\n".join([header, *rows]) + "\n"


def run(args) -> int:
    from ..controller.packets import replay_log
    from ..fileio import atomic_write_text, json_text, output_set, read_text

    log = Path(args.log)
    text = read_text(log, "packet log", regular=True)
    stem = f"replay_{log.stem}"
    names = {"commands": f"{stem}.csv", "events": f"{stem}_events.json"}
    out = output_dir(args.out, files=tuple(names.values()))
    refuse_earlier_run(out, names.values(), args.force)
    replay = replay_log(text, str(log))
    events = [e.as_dict() for e in replay.events]
    with output_set(out, "lgcf replay") as staged:
        atomic_write_text(staged.staging / names["commands"], commands_csv(replay))
        atomic_write_text(staged.staging / names["events"], json_text({"events": events}))
    files = {key: str(out / name) for key, name in names.items()}
    summary = {"steps": len(replay.t_s), "duration_s": float(replay.t_s[-1]) if len(replay.t_s) else 0.0,
               "events": events, "vision_frames_rejected": replay.frames_rejected, "files": files}
    if args.json:
        print_json(summary)
        return 0
    print(f"replayed {log}: {summary['steps']} position steps ({summary['duration_s']:g} s)")
    for e in events:
        print(f"  event at {e['t_s']:.3f} s: {e['event']} {e.get('reason', '')}")
    print(f"  wrote {', '.join(files.values())}")
    return 0
