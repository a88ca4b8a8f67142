"""Start-up of the command line: wall and CPU seconds of ``lgcf --help``, every ``lgcf CMD --help``,
``lgcf info``, a kinematic ``lgcf simulate`` and a drive-fidelity one, each in a fresh process, warm (the
caches filled by an earlier run) and cold (a first run after an install: ``NUMBA_CACHE_DIR`` and
``LGCF_CACHE_DIR`` pointing to new empty folders). A drive-fidelity run's compile time is its cold wall
time less its warm one. Each command also shows whether it printed the compile note on stderr.

Baseline measured in the same run: ``python -c "import numpy"`` (one import of numpy, the least any
numerical command pays), against which each time is printed as a ratio. Targets: every help and ``info``
within 0.5 s wall, warm and cold; the first kinematic ``simulate`` within 10 s. On a shared machine the CPU
seconds (user + system of the process) are what an idle core would give.

    .venv/bin/python benchmarks/bench_startup.py [--repeats 3] [--skip-drive] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lgcf.cli import build_parser
from lgcf.jit import COMPILE_NOTE

SIMULATE = ["simulate", "--path", "1", "--controller", "pi", "--json"]


def commands() -> dict[str, list[str]]:
    """Name -> arguments of every measured command: the helps of all commands, info, the two simulations."""
    out = {"lgcf --help": ["--help"]}
    for action in build_parser()._subparsers._group_actions:
        for name in action.choices:
            out[f"lgcf {name} --help"] = [name, "--help"]
    out["lgcf info"] = ["info"]
    out["lgcf simulate (kinematic)"] = SIMULATE
    out["lgcf simulate --fidelity drive"] = [*SIMULATE, "--fidelity", "drive"]
    return out


def timed(argv: list[str], env: dict, cwd: str) -> dict:
    """One fresh process of ``argv``: wall and CPU seconds, exit status, whether it printed the compile note."""
    with tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        note = COMPILE_NOTE in err.read().decode()
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "status": proc.returncode, "note": note}


def cold_env(folder: Path) -> dict:
    for name in ("numba", "lgcf"):
        (folder / name).mkdir(parents=True)
    return {**os.environ, "NUMBA_CACHE_DIR": str(folder / "numba"), "LGCF_CACHE_DIR": str(folder / "lgcf")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="warm runs of each command (the best is kept)")
    ap.add_argument("--skip-drive", action="store_true", help="leave out the drive-fidelity simulation")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    lgcf = [sys.executable, "-m", "lgcf"]
    cases = commands()
    if args.skip_drive:
        cases.pop("lgcf simulate --fidelity drive")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        warm_env = {**os.environ, "LGCF_CACHE_DIR": str(Path(tmp) / "warm-lgcf")}
        baseline = min((timed([sys.executable, "-c", "import numpy"], warm_env, tmp) for _ in range(args.repeats)),
                       key=lambda r: r["wall_s"])
        for i, (name, argv) in enumerate(cases.items()):
            run = [*lgcf, *argv, *(["--out", "out", "--force"] if argv[0] == "simulate" else [])]
            cold = timed(run, cold_env(Path(tmp) / f"cold{i}"), tmp)
            timed(run, warm_env, tmp)  # fills the caches
            warm = min((timed(run, warm_env, tmp) for _ in range(args.repeats)), key=lambda r: r["wall_s"])
            rows[name] = {"warm": warm, "cold": cold}
    drive = rows.get("lgcf simulate --fidelity drive")
    summary = {"baseline_import_numpy": baseline, "commands": rows, "load_average": os.getloadavg(),
               "drive_compile_s": drive and drive["cold"]["wall_s"] - drive["warm"]["wall_s"],
               "drive_compile_cpu_s": drive and drive["cold"]["cpu_s"] - drive["warm"]["cpu_s"]}
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    b = baseline["wall_s"]
    print(f"baseline: python -c 'import numpy' {b:.3f} s wall, {baseline['cpu_s']:.3f} s CPU; "
          f"load average {summary['load_average'][0]:.1f} on {os.cpu_count()} cores")
    print(f"{'command':34s} {'warm wall':>9s} {'CPU':>6s} {'x numpy':>7s}   {'cold wall':>9s} {'CPU':>6s} "
          f"{'x numpy':>7s}  note (warm/cold)")
    for name, r in rows.items():
        w, c = r["warm"], r["cold"]
        assert w["status"] == c["status"] == 0, (name, w, c)
        notes = "/".join("yes" if x["note"] else "no" for x in (w, c))
        print(f"{name:34s} {w['wall_s']:9.3f} {w['cpu_s']:6.2f} {w['wall_s'] / b:7.1f}   {c['wall_s']:9.3f} "
              f"{c['cpu_s']:6.2f} {c['wall_s'] / b:7.1f}  {notes}")
    if drive:
        print(f"first drive-fidelity run: {summary['drive_compile_s']:.1f} s wall "
              f"({summary['drive_compile_cpu_s']:.1f} s CPU) of compilation beyond a warm run")


if __name__ == "__main__":
    main()
