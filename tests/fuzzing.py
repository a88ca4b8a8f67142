"""The command line fuzzed through the installed ``lgcf`` console script, one case a process.

One generator per input class (:data:`CLASSES`): command-line options, TOML parameter files, design specs,
path CSVs, a study's resume state, the law cache, fault specs, and the rover sensors' and the bridge's
parameters. Each draws a case from a ``random.Random`` (so a seed repeats it): the input files in a fresh
folder, the command, and what the result must equal when the command succeeds. :func:`run_case` runs the
case's command in its own process group with a time limit and returns every broken promise:

- the process ends within the limit, with status 0 or 2 (4 for a design study with no answer);
- stderr holds no traceback, no exception's or warning's class name;
- status 2: stderr is exactly one line ``lgcf: error: ...`` and the case's folder is as it was (nothing
  written, nothing removed);
- status 0: ``--json`` printed one strict JSON document (no NaN) with the command's keys; an output folder
  holds a complete output set (:func:`lgcf.fileio.check_output_set`) and no staging folder; a damaged cache
  or resume state gives the same answer as an undamaged one.

``tests/test_fuzz.py`` runs a short seeded sample of every class; ``benchmarks/fuzz.py --minutes M`` runs
random cases for M minutes and prints the counts (docs/limits.md, "Testing").
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from lgcf.fileio import check_output_set
from lgcf.params import FacilityParams
from lgcf.params.schema import Params
from lgcf.position.registry import CONTROLLERS
from lgcf.safety.faults import FAULT_KINDS, Fault

LGCF = Path(sys.executable).with_name("lgcf")  # the console script of this environment
EXCEPTION_NAME = re.compile(r"\b[A-Z]\w*(Error|Exception|Warning)\b|Traceback")
PATH = "t,x,y\n0,0,0\n0.5,0.2,0.1\n1,0.4,0.2\n1.5,0.5,0.3\n2,0.5,0.3\n"
BUDGET = {"LGCF_MAX_WORK": "2e5"}  # a few runs of a few seconds of path; anything longer is refused at once
TOKENS = ["0", "1", "-1", "-0", "0.5", "2", "1e300", "1e-300", "1e400", "nan", "inf", "-inf", "1_0", "9" * 30,
          "0x10", "", " ", "x", "é", "true", "[", "]", "{", "}", ",", "=", ":", ".", "\n", "#", '"', "\ufeff"]
JSON_KEYS = {"simulate": ("max_error_m", "rms_error_m", "eps_h", "eps_v", "events", "files"),
             "sweep": ("runs", "ok", "failed", "files", "rerun"), "design": ("recommended", "files"),
             "info": (), "drive": (), "empc": (), "mpqp": ()}


@dataclass
class Case:
    """One case: ``argv`` run in ``folder`` with ``env``; ``out`` the output folder (or file) it may write;
    ``expect(stdout, out)`` the further problems of a successful run (e.g. another answer than the undamaged
    input's); ``label`` says what was drawn."""

    cls: str
    label: str
    folder: Path
    argv: list[str]
    out: Path | None = None
    env: dict = field(default_factory=dict)
    expect: Callable[[str, Path | None], list[str]] | None = None
    status: int | None = None  # the exit status, once run (None: ended by its time limit)


def token(rng: random.Random) -> str:
    return rng.choice(TOKENS)


def mutated(rng: random.Random, text: str, at_most: int = 4) -> str:
    """``text`` with up to ``at_most`` insertions, deletions or replacements of tokens or random text."""
    for _ in range(rng.randint(0, at_most)):
        i = rng.randint(0, len(text))
        j = min(len(text), i + rng.randint(1, 8))
        op = rng.choice(("insert", "delete", "replace"))
        new = "" if op == "delete" else rng.choice([token(rng), chr(rng.randint(0, 0x2FF)), "\x00"])
        text = text[:i] + new + text[i if op == "insert" else j:]
    return text


def numeric_fields(params: Params, prefix: str = "") -> list[tuple[str, dict]]:
    """Every numeric parameter of ``params`` (dotted name, declaration)."""
    out = []
    for f in fields(params):
        value = getattr(params, f.name)
        if isinstance(value, Params):
            out += numeric_fields(value, f"{prefix}{f.name}.")
        elif "lo" in f.metadata and not f.metadata.get("vector"):
            out.append((f"{prefix}{f.name}", f.metadata))
    return out


NUMERIC = numeric_fields(FacilityParams())


def value_of(rng: random.Random, meta: dict, default) -> str:
    """A TOML value for a numeric field: mostly in its range (its ends, near its default), sometimes beyond."""
    lo, hi = meta["lo"], meta["hi"]
    pick = rng.random()
    if pick < 0.4 and default is not None:
        value = default * rng.choice((0.5, 0.9, 1.0, 1.1, 2.0))
    elif pick < 0.7:
        value = rng.choice((lo, hi))
    elif pick < 0.9:
        value = rng.choice((lo - 1, hi * 10 + 1, -1e300, 1e300, math.nan, math.inf))
    else:
        return rng.choice(('"1"', "true", "[1, 2]", "{}", "1e400", "nan", "-inf"))
    if meta.get("integer") and math.isfinite(value):
        return str(int(round(value)))
    return repr(float(value))


def toml_table(values: dict[str, str]) -> str:
    """``{"a.b.c": "1"}`` as TOML tables ([a.b] c = 1)."""
    tables: dict[str, list[str]] = {}
    for dotted, value in values.items():
        table, _, key = dotted.rpartition(".")
        tables.setdefault(table, []).append(f"{key} = {value}")
    return "".join((f"[{t}]\n" if t else "") + "\n".join(lines) + "\n" for t, lines in tables.items())


def param_values(rng: random.Random, names=None, n: int = 3) -> dict[str, str]:
    pool = [(k, m) for k, m in NUMERIC if names is None or k.split(".")[0] in names]
    defaults = FacilityParams().to_dict()
    out = {}
    for name, meta in rng.sample(pool, min(n, len(pool))):
        node = defaults
        for part in name.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        out[name] = value_of(rng, meta, node if isinstance(node, int | float) and not isinstance(node, bool) else None)
    return out


def folder_of(root: Path, files: dict[str, str | bytes]) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="case-", dir=root))
    for name, content in files.items():
        data = content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass")
        (folder / name).write_bytes(data)
    return folder


def simulate_argv(folder: Path, *extra: str, path: str = "p.csv") -> tuple[list[str], Path]:
    out = folder / "out"
    return ["simulate", "--path", path, *extra, "--json", "--out", str(out)], out


# The input classes ---------------------------------------------------------------------------------------


def cli_options(rng: random.Random, root: Path, quick: bool) -> Case:
    """Options of ``simulate``, ``info``, ``empc eval``, ``mpqp solve`` and (not ``quick``) ``drive``, each value
    a valid one or a token, an option dropped, repeated or unknown."""
    folder = folder_of(root, {"p.csv": PATH, "rows.csv": "X_u,v_prev,X_ref\n0,0,1\n0.5,0.1,0.2\n"})
    commands = ["simulate", "info", "empc", "mpqp"] + ([] if quick else ["drive"])
    command = rng.choice(commands)
    out = folder / "out"
    if command == "simulate":
        argv = ["simulate", "--path", rng.choice(["1", "p.csv", "figure8", "estop", "5", "p.CSV", "-1"]),
                "--controller", rng.choice([*CONTROLLERS, "PI", ""]), "--fidelity", "kinematic",
                "--seed", rng.choice(["0", "7", "-1", "2147483647", "2147483648", "1.5", "nan"]), "--json",
                "--out", str(out)]
    elif command == "info":
        argv, out = ["info", "--json"], None
    elif command == "empc":
        argv = ["empc", "eval", "--axis", rng.choice(["crane", "trolley", "x"]), "--input", "rows.csv",
                "--output", str(out)]
    elif command == "mpqp":
        (folder / "qp.json").write_text(json.dumps({"H": [[2.0]], "F": [[1.0]], "A": [[1.0], [-1.0]], "b": [1.0, 1.0],
                                                    "S": [[1.0], [-1.0]], "theta_min": [-1.0], "theta_max": [1.0]}))
        argv = ["mpqp", "solve", "qp.json", "--json", "--out", str(out)]
    else:
        argv = ["drive", "--axis", rng.choice(["crane", "trolley"]), "--speed-profile", rng.choice(["step", "ramp"]),
                "--duration", rng.choice(["0.05", "0.2", "0", "-1", "3601", "nan"]), "--load-torque",
                rng.choice(["0", "100", "-20000", "inf"]), "--json", "--out", str(out)]
    for _ in range(rng.randint(0, 2)):
        op = rng.choice(("value", "drop", "repeat", "unknown"))
        i = rng.randrange(len(argv))
        if op == "value":
            argv[i] = token(rng)
        elif op == "drop" and len(argv) > 2:
            del argv[i]
        elif op == "repeat":
            argv.insert(i, argv[i])
        else:
            argv.insert(i, rng.choice(["--nope", "-x", "--json=1", "--", "--out"]))
    return Case("cli_options", " ".join(argv), folder, argv, out, dict(BUDGET))


PARAMS = ("[crane]\nmass_kg = 12000\ngear_ratio = 10\n[crane.motor]\nrated_current_a = 63\n[position_loop]\n"
          "Ts = 0.005\n[position_loop.crane.mpc]\nprediction_horizon = 12\ncontrol_horizon = 2\n"
          "q_state = [1e-5, 1e-5]\n[sensors]\ndrive_period_s = 1e-4\nvision_period_s = 0.05\n")


def param_files(rng: random.Random, root: Path, quick: bool) -> Case:
    """A parameter file: random parameters at, inside or beyond their ranges, or the template mutated; read by
    ``info`` or used by a kinematic ``simulate``."""
    text = toml_table(param_values(rng, n=rng.randint(1, 4))) if rng.random() < 0.6 else PARAMS
    text = mutated(rng, text, rng.choice((0, 0, 3)))
    folder = folder_of(root, {"p.csv": PATH, "params.toml": text})
    if rng.random() < 0.6:
        return Case("param_files", text, folder, ["info", "--config", "params.toml", "--json"], None, dict(BUDGET))
    argv, out = simulate_argv(folder, "--config", "params.toml")
    return Case("param_files", text, folder, argv, out, dict(BUDGET))


def design_specs(rng: random.Random, root: Path, quick: bool) -> Case:
    """A design spec: random requirements, variables (candidates, ranges, repeated values, sensors) and costs,
    sometimes mutated, or (one in three) a valid spec; run serially on a short path."""
    if rng.random() < 1 / 3:
        return valid_design_spec(rng, root)
    requirements = {k: rng.choice(("0.5", "0.05", "1e-9", "-1", "nan", "2")) for k in
                    rng.sample(["max_error_m", "rms_error_m", "eps_h", "constraint_violations", "thermal_load"],
                               rng.randint(1, 2))}
    variables = {"controller": rng.choice(('["pi", "lqi"]', '["pi"]', '["mpc-preview", "empc-preview"]', '[]',
                                           '["pi", "pi"]'))}
    if rng.random() < 0.5:
        variables["sensors"] = rng.choice(('["vision", "vision,cable-angle"]', '["vision,telemetry"]', '["x"]'))
    for name, meta in rng.sample(NUMERIC, rng.randint(0, 2)):
        if rng.random() < 0.3:
            variables[f'"{name}"'] = f"{{low = {meta['lo']!r}, high = {meta['hi']!r}, steps = {rng.randint(0, 3)}}}"
        else:
            picks = [value_of(rng, meta, None) for _ in range(rng.randint(1, 2))]
            variables[f'"{name}"'] = "[" + ", ".join(picks) + "]"
    text = (f'paths = ["p.csv"]\nseeds = [0]\nsearch = "{rng.choice(["grid", "cheapest"])}"\n[requirements]\n'
            + "".join(f"{k} = {v}\n" for k, v in requirements.items()) + "[variables]\n"
            + "".join(f"{k} = {v}\n" for k, v in variables.items()))
    if rng.random() < 0.3:
        text += "[costs]\ncontroller = [0, 1]\n"
    text = mutated(rng, text, rng.choice((0, 0, 2)))
    folder = folder_of(root, {"p.csv": PATH, "spec.toml": text})
    out = folder / "out"
    return Case("design_specs", text, folder, ["design", "spec.toml", "--workers", "1", "--json", "--out", str(out)],
                out, dict(BUDGET))


def valid_design_spec(rng: random.Random, root: Path) -> Case:
    """A spec every field of which is valid (it may have no answer: status 4)."""
    preview = rng.random() < 0.5
    variables = {"controller": '["mpc-preview", "empc-preview"]' if preview else rng.choice(('["pi", "lqi"]', '["pi"]'))}
    if preview and rng.random() < 0.5:
        variables["sensors"] = rng.choice(('["vision", "vision,cable-angle"]', '["vision", "vision,telemetry"]'))
    name, values = rng.choice((("sensors.vision_delay_samples", "[0, 1]"), ("sensors.vision_noise_m", "[0.005, 0.02]"),
                               ("estimator.gate_sigma", "[4.0, 8.0]")))
    if rng.random() < 0.7:
        variables[f'"{name}"'] = values
    text = (f'paths = ["p.csv"]\nseeds = [0{rng.choice(("", ", 1"))}]\nsearch = "{rng.choice(["grid", "cheapest"])}"\n'
            f'[requirements]\nmax_error_m = {rng.choice(("0.5", "0.2", "0.01"))}\n[variables]\n'
            + "".join(f"{k} = {v}\n" for k, v in variables.items()))
    folder = folder_of(root, {"p.csv": PATH, "spec.toml": text})
    out = folder / "out"
    return Case("design_specs", text, folder, ["design", "spec.toml", "--workers", rng.choice(("1", "2")), "--json",
                                               "--out", str(out)], out, dict(BUDGET))


VALID_FAULT = {"start_s": ("0", "0.3", "1"), "duration_s": ("0.3", "0.5"), "axis": ("crane", "trolley"),
               "motor": ("0", "1"), "factor": ("20",), "fraction": ("0.3",), "accel_mps2": ("1", "-1"),
               "magnitude_m": ("0.3",), "angle_rad": ("0.01",), "latency_s": ("0.2",), "rail": ("left", "right"),
               "offset_m": ("0.002",)}
KINEMATIC_FAULTS = ("vision_dropout", "vision_outlier", "vision_freeze", "rover_overrun")
SENSOR_FAULTS = ("angle_dropout", "angle_stuck", "angle_bias", "telemetry_loss", "telemetry_latency", "telemetry_bias")
DRIVE_FAULTS = ("encoder_burst", "encoder_loss", "motor_failure", "bus_sag")


def valid_faults(rng: random.Random, root: Path, quick: bool) -> Case:
    """One to three valid faults (overlapping as they fall) the run's fidelity and sensors can take."""
    drive = not quick and rng.random() < 0.4
    sensors = rng.random() < 0.4
    kinds = KINEMATIC_FAULTS + (SENSOR_FAULTS if sensors else ()) + (DRIVE_FAULTS if drive else ())
    extra = ["--fidelity", "drive" if drive else "kinematic"]
    extra += (["--controller", "mpc-preview", "--sensors", "vision,cable-angle,telemetry"] if sensors else
              ["--controller", rng.choice(("pi", "lqi", "mpc-preview"))])
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(kinds)
        extra += ["--fault", f"{kind}:" + ",".join(f"{k}={rng.choice(VALID_FAULT[k])}" for k in FAULT_KINDS[kind].fields)]
    folder = folder_of(root, {"p.csv": PATH})
    argv, out = simulate_argv(folder, *extra)
    return Case("fault_specs", " ".join(extra), folder, argv, out, dict(BUDGET))


def path_csvs(rng: random.Random, root: Path, quick: bool) -> Case:
    """A path CSV: random rows (times out of order, repeated, non-finite, huge), headers, encodings, or the
    template mutated."""
    if rng.random() < 0.5:
        header = rng.choice(("t,x,y", "t,x,y", "T,X,Y", "t,x", "t;x;y", "\ufefft,x,y", "t,x,y,z", ""))
        rows, t = [], 0.0
        for _ in range(rng.randint(0, 8)):
            t += rng.choice((0.5, 0.5, 0.0, -0.1, 1e-4, 1e6))
            rows.append(",".join([repr(t)] + [rng.choice(("0", "0.1", "1", "-1", "nan", "1e9", token(rng)))
                                              for _ in range(2)]))
        text = "\n".join([header, *rows]) + rng.choice(("\n", "", "\r\n"))
    else:
        text = mutated(rng, PATH)
    folder = folder_of(root, {"path.csv": text})
    argv, out = simulate_argv(folder, "--controller", rng.choice(("pi", "lqi")), path="path.csv")
    return Case("path_csvs", text, folder, argv, out, dict(BUDGET))


def fault_specs(rng: random.Random, root: Path, quick: bool) -> Case:
    """One to three faults (overlapping or not) of any kind, as --fault options or a fault file, each field a
    valid value or not, or (one in three) valid ones (:func:`valid_faults`); kinematic, or drive when not
    ``quick``."""
    if rng.random() < 1 / 3:
        return valid_faults(rng, root, quick)
    defaults = {f.name: f.default for f in fields(Fault)}
    specs = []
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice([*FAULT_KINDS, "nope"])
        names = FAULT_KINDS[kind].fields if kind in FAULT_KINDS else ("start_s",)
        values = {}
        for name in names:
            if name in ("axis",):
                values[name] = rng.choice(("crane", "trolley", "z"))
            elif name == "rail":
                values[name] = rng.choice(("left", "right", "middle"))
            elif name in ("start_s", "duration_s"):
                values[name] = rng.choice(("0", "0.3", "1", "1.9", "5", "-1", "nan"))
            else:
                values[name] = rng.choice((repr(defaults[name]), "0", "-1", "1e9", "nan", "3"))
        if rng.random() < 0.1:
            values[rng.choice(("magnitude_m", "bogus", "motor"))] = "1"
        specs.append((kind, values))
    folder = folder_of(root, {"p.csv": PATH})
    extra = ["--fidelity", "kinematic" if quick or rng.random() < 0.6 else "drive",
             "--controller", rng.choice(("pi", "lqi", "mpc-preview"))]
    if rng.random() < 0.5:
        for kind, values in specs:
            extra += ["--fault", mutated(rng, f"{kind}:" + ",".join(f"{k}={v}" for k, v in values.items()),
                                         rng.choice((0, 0, 1)))]
    else:
        text = "".join(f'[[faults]]\nkind = "{kind}"\n' + "".join(
            f'{k} = {v if k not in ("axis", "rail") else json.dumps(v)}\n' for k, v in values.items())
            for kind, values in specs)
        (folder / "faults.toml").write_text(mutated(rng, text, rng.choice((0, 0, 2))), "utf-8", "surrogatepass")
        extra += ["--faults", "faults.toml"]
    argv, out = simulate_argv(folder, *extra)
    return Case("fault_specs", " ".join(extra), folder, argv, out, dict(BUDGET))


def sensor_bridge_params(rng: random.Random, root: Path, quick: bool) -> Case:
    """The rover's sensors (--sensors) with random cable-angle, telemetry and fusion parameters, or the
    bridge's (planar, its clearances, adhesion patches) at kinematic or (not ``quick``) drive fidelity."""
    sensors = rng.choice(("vision", "vision,cable-angle", "vision,telemetry", "vision,cable-angle,telemetry",
                          "cable-angle", "vision,vision", "", "vision,x"))
    sections = ("cable_angle", "telemetry", "fusion", "estimator") if rng.random() < 0.6 else ("bridge",)
    values = param_values(rng, sections, rng.randint(1, 3))
    if "bridge" in sections and rng.random() < 0.6:
        values["bridge.model"] = '"planar"'
    text = toml_table(values)
    folder = folder_of(root, {"p.csv": PATH, "s.toml": text})
    fidelity = "kinematic" if quick or "bridge" not in sections or rng.random() < 0.3 else "drive"
    argv, out = simulate_argv(folder, "--sensors", sensors, "--config", "s.toml", "--fidelity", fidelity,
                              "--controller", rng.choice(("empc-preview", "mpc-preview", "pi")))
    return Case("sensor_bridge_params", f"{sensors} {text!r}", folder, argv, out, dict(BUDGET))


# Damaged state: a resumed sweep and the law cache, each against its undamaged answer ----------------------

SCENARIO = 'path = "{path}"\ncontroller = "pi"\nruns = 2\nseed = 1\n[distributions."sensors.vision_noise_m"]\n' \
           'kind = "uniform"\nlow = 0.005\nhigh = 0.02\n'  # the path where the copies of the sweep find it
ROWS = "X_u,v_prev,X_ref\n0,0,1\n0.5,0.1,0.2\n-1,0,0\n"


@dataclass
class Templates:
    """What the damaged-state classes start from, made once in ``root`` by the real command: a complete sweep
    (and its summary) and a law cache with the trolley's explicit law (and the first moves it gives)."""

    root: Path
    _sweep: Path | None = None
    _cache: Path | None = None
    summary: dict | None = None
    moves: str | None = None

    def sweep(self) -> Path:
        if self._sweep is None:
            folder = self.root / "template-sweep"
            folder.mkdir()
            (folder / "p.csv").write_text(PATH)
            (folder / "s.toml").write_text(self.scenario())
            run = _run([str(LGCF), "sweep", "s.toml", "--workers", "1", "--json", "--out", "out"], folder, {}, 300)
            assert run.returncode == 0, run.stderr
            self.summary = comparable(json.loads((folder / "out" / "summary.json").read_text()))
            self._sweep = folder
        return self._sweep

    def scenario(self, seed: int = 1) -> str:
        return SCENARIO.format(path=self.root / "template-sweep" / "p.csv").replace("seed = 1", f"seed = {seed}")

    def cache(self) -> Path:
        if self._cache is None:
            folder = self.root / "template-cache"
            (folder / "laws").mkdir(parents=True)
            (folder / "rows.csv").write_text(ROWS)
            env = {"LGCF_CACHE_DIR": str(folder / "laws")}
            run = _run([str(LGCF), "empc", "eval", "--axis", "trolley", "--input", "rows.csv", "--output", "u.csv"],
                       folder, env, 300)
            assert run.returncode == 0, run.stderr
            self.moves = (folder / "u.csv").read_text()
            (folder / "u.csv").unlink()
            self._cache = folder
        return self._cache


def comparable(summary: dict) -> dict:
    """A sweep summary without what depends on how it was run (none of its figures)."""
    return {k: v for k, v in summary.items() if k not in ("wall_s", "executed", "reused", "rerun")}


def damage_run_file(rng: random.Random, file: Path) -> str:
    """One way to damage a run file of a study; returns what was done."""
    op = rng.choice(("delete", "truncate", "flip", "figure", "type", "fifo", "symlink", "folder", "huge", "empty"))
    if op == "delete":
        file.unlink()
    elif op == "truncate":
        file.write_bytes(file.read_bytes()[: rng.randint(0, 200)])
    elif op == "flip":
        data = bytearray(file.read_bytes())
        i = rng.randrange(len(data))
        data[i] = rng.randrange(256)
        file.write_bytes(bytes(data))
    elif op in ("figure", "type"):
        record = json.loads(file.read_text())
        if "metrics" in record:
            record["metrics"]["max_error_m"] = 99.0 if op == "figure" else rng.choice(("x", None, [1], {}))
        else:
            record["status"] = rng.choice(("ok", 1, None))
        file.write_text(json.dumps(record))
    elif op == "fifo":
        file.unlink()
        os.mkfifo(file)
    elif op == "symlink":
        file.unlink()
        file.symlink_to(rng.choice(("/dev/zero", "/nonexistent", "00000.json")))
    elif op == "folder":
        file.unlink()
        file.mkdir()
    elif op == "huge":
        with open(file, "r+b") as fh:
            fh.truncate(80 * 2**20)  # sparse, beyond the 64 MiB input limit
    else:
        file.write_bytes(b"")
    return f"{file.name}: {op}"


def resume_state(rng: random.Random, root: Path, quick: bool, templates: Templates) -> Case:
    """A complete sweep with its run files, study file or manifest damaged, resumed: either refused (status 2,
    nothing changed) or completed with the undamaged sweep's summary."""
    folder = Path(tempfile.mkdtemp(prefix="case-", dir=root))
    shutil.copytree(templates.sweep(), folder, dirs_exist_ok=True, symlinks=True)
    out = folder / "out"
    done = []
    for _ in range(rng.randint(1, 2)):
        target = rng.choice(("run", "run", "run", "study", "manifest", "extra"))
        if target == "run":
            runs = sorted(p for p in (out / "runs").glob("*.json") if p.is_file() and not p.is_symlink())
            if runs:
                done.append(damage_run_file(rng, rng.choice(runs)))
        elif target == "study":
            meta = out / "sweep.json"
            if meta.is_file() and rng.random() < 0.5:
                meta.unlink()
                done.append("sweep.json: delete")
            elif meta.is_file():
                meta.write_text(mutated(rng, meta.read_text(), 2))
                done.append("sweep.json: mutated")
        elif target == "manifest":
            manifest = out / "lgcf-manifest.json"
            if manifest.is_file():
                manifest.write_text(mutated(rng, manifest.read_text(), 2))
                done.append("manifest: mutated")
        else:
            (out / "runs" / rng.choice(("zz.json", "00009.json", ".lgcf-staging-x"))).write_text("{}")
            done.append("runs: extra file")
    same_scenario = rng.random() < 0.8
    if not same_scenario:
        (folder / "s.toml").write_text(templates.scenario(seed=2))
        done.append("another scenario")

    def expect(stdout: str, out_dir: Path | None) -> list[str]:
        got = comparable(json.loads((out_dir / "summary.json").read_text()))
        return [] if not same_scenario or got == templates.summary else ["resumed summary differs from the sweep's"]

    return Case("resume_state", "; ".join(done), folder,
                ["sweep", "s.toml", "--resume", "--workers", "1", "--json", "--out", str(out)], out, {}, expect)


def law_arrays(file: Path) -> dict:
    with np.load(file, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def damage_law(rng: random.Random, file: Path) -> str:
    """One way to damage a cached law (bytes, arrays, meta, the file itself); returns what was done."""
    op = rng.choice(("truncate", "flip", "index", "cycle", "nan", "empty", "dtype", "shape", "drop", "meta",
                     "fifo", "folder", "zero"))
    if op == "truncate":
        file.write_bytes(file.read_bytes()[: rng.randint(0, 4000)])
    elif op == "flip":
        data = bytearray(file.read_bytes())
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        file.write_bytes(bytes(data))
    elif op in ("fifo", "folder", "zero"):
        file.unlink()
        if op == "fifo":
            os.mkfifo(file)
        elif op == "folder":
            file.mkdir()
        else:
            file.symlink_to("/dev/zero")
    else:
        arrays = law_arrays(file)
        name = rng.choice([k for k in arrays if k != "meta"])
        a = arrays[name]
        if op == "index" and a.dtype.kind == "i":
            a.flat[rng.randrange(a.size)] = rng.choice((-2, a.size * 10, 2**62))
        elif op == "cycle":
            a = arrays["node_child"]
            a.flat[rng.randrange(a.size)] = rng.randrange(max(1, a.shape[0] // 4))
            name = "node_child"
        elif op == "nan" and a.dtype.kind == "f":
            a.flat[rng.randrange(a.size)] = rng.choice((math.nan, math.inf))
        elif op == "empty":
            a = a[:0]
        elif op == "dtype":
            a = a.astype(np.float32 if a.dtype.kind == "i" else np.int64)
        elif op == "shape":
            a = a.reshape(-1)[: max(0, a.size - 1)]
        elif op == "drop":
            del arrays[name]
        elif op == "meta":
            meta = json.loads(str(arrays["meta"]))
            meta[rng.choice(list(meta))] = rng.choice((None, "x", -1, [1]))
            arrays["meta"] = np.array(json.dumps(meta))
        if name in arrays and op != "meta":
            arrays[name] = a
        with open(file, "wb") as fh:
            np.savez(fh, **arrays)
    return f"{file.name}: {op}"


def caches(rng: random.Random, root: Path, quick: bool, templates: Templates) -> Case:
    """The law cache with the trolley's cached law damaged, then ``empc eval``: the same first moves as the
    undamaged cache gives (the law rebuilt) or a refusal."""
    folder = Path(tempfile.mkdtemp(prefix="case-", dir=root))
    laws = Path(tempfile.mkdtemp(prefix="laws-", dir=root))  # outside the folder: a rebuilt law is written
    template = templates.cache()
    shutil.copy(template / "rows.csv", folder / "rows.csv")
    shutil.copytree(template / "laws", laws, dirs_exist_ok=True)
    done = [damage_law(rng, f) for f in sorted(laws.glob("*.npz"))[:1]]
    out = folder / "u.csv"

    def expect(stdout: str, out_file: Path | None) -> list[str]:
        return [] if out_file.read_text() == templates.moves else ["first moves differ from the undamaged law's"]

    return Case("caches", "; ".join(done), folder,
                ["empc", "eval", "--axis", "trolley", "--input", "rows.csv", "--output", str(out)], out,
                {"LGCF_CACHE_DIR": str(laws)}, expect)


CLASSES = {"cli_options": cli_options, "param_files": param_files, "design_specs": design_specs,
           "path_csvs": path_csvs, "resume_state": resume_state, "caches": caches, "fault_specs": fault_specs,
           "sensor_bridge_params": sensor_bridge_params}
NEEDS_TEMPLATES = ("resume_state", "caches")


def make_case(cls: str, rng: random.Random, root: Path, quick: bool, templates: Templates) -> Case:
    make = CLASSES[cls]
    case = make(rng, root, quick, templates) if cls in NEEDS_TEMPLATES else make(rng, root, quick)
    case.argv = [a.replace("\x00", "") for a in case.argv]  # no process takes a NUL in its arguments
    return case


# Running a case ------------------------------------------------------------------------------------------


def _run(argv: list[str], cwd: Path, env: dict, timeout_s: float) -> subprocess.CompletedProcess:
    """``argv`` in ``cwd`` in its own process group; on timeout the group is killed and the status is None."""
    full_env = {**os.environ, **env}
    full_env.pop("LGCF_FUZZ_LONG", None)
    proc = subprocess.Popen(argv, cwd=cwd, env=full_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        code = None
    return subprocess.CompletedProcess(argv, code, stdout.decode("utf-8", "replace"), stderr.decode("utf-8", "replace"))


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder``: its kind, size, modification time and (for files) content."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        kind = "link" if p.is_symlink() else "dir" if p.is_dir() else "file" if p.is_file() else "other"
        content = p.read_bytes() if kind == "file" and st.st_size < 2**20 else None
        out[str(p.relative_to(folder))] = (kind, st.st_size, st.st_mtime_ns, content)
    return out


def strict_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} is not JSON")
    return json.loads(text, parse_constant=refuse)


def run_case(case: Case, timeout_s: float = 120.0) -> list[str]:
    """Run ``case`` through the console script; the promises it broke (none: an empty list)."""
    before = snapshot(case.folder)
    run = _run([str(LGCF), *case.argv], case.folder, case.env, timeout_s)
    problems = []
    code, err = run.returncode, run.stderr
    case.status = code
    if code is None:
        return [f"no end within {timeout_s:g} s"]
    allowed = (0, 2, 4) if case.argv[:1] == ["design"] else (0, 2)
    if code not in allowed:
        problems.append(f"exit status {code}")
    if EXCEPTION_NAME.search(err):
        problems.append("a traceback or exception on stderr")
    if code == 2:
        if not (err.startswith("lgcf: error: ") and err.count("\n") == 1):
            problems.append("not one 'lgcf: error:' line on stderr")
        if snapshot(case.folder) != before:
            problems.append("files changed by a refused command")
    elif code in (0, 4):
        problems += success_problems(case, run.stdout)
    return [f"{p} (stderr: {err.strip()[:300]!r})" for p in problems]


def success_problems(case: Case, stdout: str) -> list[str]:
    """What a successful run broke: its --json, its output set, its answer."""
    problems = []
    if "--json" in case.argv:
        try:
            doc = strict_json(stdout)
        except ValueError as exc:
            return [f"--json printed no strict JSON document ({exc})"]
        missing = [k for k in JSON_KEYS.get(case.argv[0], ()) if not isinstance(doc, dict) or k not in doc]
        if missing:
            problems.append(f"--json lacks {', '.join(missing)}")
    if case.out is not None and case.out.is_dir():
        try:
            check_output_set(case.out)
        except Exception as exc:  # noqa: BLE001 - reported as a problem
            problems.append(f"output set incomplete: {exc}")
    staging = [str(p) for p in case.folder.rglob(".lgcf-staging-*") if p.parent.name != "runs"]
    if staging:
        problems.append(f"staging left: {staging}")
    if case.expect is not None and not problems:
        try:
            problems += case.expect(stdout, case.out)
        except (OSError, ValueError, KeyError) as exc:
            problems.append(f"the answer cannot be read ({exc})")
    return problems
