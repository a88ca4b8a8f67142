"""Resuming a study trusts no run file unchecked: a record with a wrong type, an edited figure, another job's
record, a truncated, oversized or old-format file is run again (counted in the study's JSON, one line on
stderr) and the study's answer is the one of its true runs; a FIFO in a run file's place is refused at once;
and a design study leaves nothing behind when its scheduler cannot be reached."""

import csv
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lgcf.cli import main
from lgcf.fileio import MANIFEST

SCENARIO = """
path = "3"
controller = "lqi"
fidelity = "kinematic"
runs = 3
seed = 5

[distributions."sensors.vision_noise_m"]
kind = "uniform"
low = 0.005
high = 0.02
"""

SPEC = """
fidelity = "kinematic"
paths = ["{path}"]
seeds = [0]
search = "grid"
[requirements]
max_error_m = {bound}
[variables]
controller = ["pi", "lqi"]
[costs]
controller = [0, 10]
"""


def _seal(record: dict) -> dict:
    """``record`` with its content digest computed again (as an editor who knows the format would)."""
    content = {k: v for k, v in record.items() if k != "digest"}
    return {**content, "digest": hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()}


def _edit(change, seal=False, drop_manifest=False):
    def damage(file: Path) -> None:
        record = json.loads(file.read_text())
        change(record)
        file.write_text(json.dumps(_seal(record) if seal else record, indent=1) + "\n")
        if drop_manifest:
            (file.parent.parent / MANIFEST).unlink()

    return damage


def _set(path: str, value):
    def change(record):
        *parents, leaf = path.split(".")
        node = record
        for p in parents:
            node = node[p]
        node[leaf] = value

    return change


def _truncate(file: Path) -> None:
    file.write_text(file.read_text()[:60])


def _oversize(file: Path) -> None:  # whole JSON, padded beyond the input limit (LGCF_MAX_INPUT_BYTES = 100000)
    file.write_text(file.read_text() + " " * 150_000)
    (file.parent.parent / MANIFEST).unlink()


DAMAGES = {
    "wrong type": _edit(_set("metrics.max_error_m", "0.1")),
    "wrong type, digest sealed": _edit(_set("metrics.max_error_m", "0.1"), seal=True, drop_manifest=True),
    "events not a list, digest sealed": _edit(_set("metrics.events", {"event": 1}), seal=True, drop_manifest=True),
    "text count, digest sealed": _edit(_set("metrics.constraint_violations", "3"), seal=True, drop_manifest=True),
    "nested wrong type, digest sealed": _edit(_set("metrics.crane.violations.speed", [None, "x"]), seal=True,
                                              drop_manifest=True),
    "edited figure": _edit(_set("metrics.max_error_m", 99.0)),
    "edited figure, digest sealed": _edit(_set("metrics.max_error_m", 99.0), seal=True),  # the manifest tells
    "another job, digest sealed": _edit(_set("job", "0" * 64), seal=True, drop_manifest=True),
    "old format": _edit(_set("format_version", 1)),
    "truncated": _truncate,
    "oversized": _oversize,
}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("resume")
    (root / "scenario.toml").write_text(SCENARIO)
    assert main(["sweep", str(root / "scenario.toml"), "--out", str(root / "out"), "--workers", "1", "--json"]) == 0
    return root


@pytest.mark.slow
@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_run_file_is_run_again_and_counted(sweep, damage, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LGCF_MAX_INPUT_BYTES", "100000")
    copy = tmp_path / "copy"
    shutil.copytree(sweep / "out", copy)
    DAMAGES[damage](copy / "runs" / "00001.json")
    capsys.readouterr()
    code = main(["sweep", str(sweep / "scenario.toml"), "--out", str(copy), "--resume", "--workers", "1", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    assert (data["executed"], data["reused"], data["rerun"]) == (1, 2, 1)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("lgcf: sweep: 1 of the scenario's run files failed their check")
    assert f"{copy / 'runs' / '00001.json'}: " in lines[0]
    for name in ("summary.json", "runs.csv", "runs/00001.json"):
        assert (copy / name).read_text() == (sweep / "out" / name).read_text()


@pytest.mark.slow
def test_a_fifo_in_a_run_files_place_is_refused_at_once(sweep, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(sweep / "out", copy)
    fifo = copy / "runs" / "00001.json"
    fifo.unlink()
    os.mkfifo(fifo)
    script = Path(sys.executable).with_name("lgcf")
    try:
        proc = subprocess.run([str(script), "sweep", str(sweep / "scenario.toml"), "--out", str(copy), "--resume",
                               "--workers", "1", "--json"], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("the resume hangs on a FIFO")
    assert proc.returncode == 2
    assert proc.stderr == f"lgcf: error: {fifo}: exists and is not a regular file\n"
    assert fifo.is_fifo()


def _design(tmp_path: Path, path: str, out: Path, *extra) -> dict:
    spec = tmp_path / f"spec{path}.toml"
    spec.write_text(SPEC.format(path=path, bound=0.45))
    assert main(["design", str(spec), "--out", str(out), "--workers", "1", "--json", *extra]) == 0
    return json.loads((out / "design.json").read_text())


def _figures(folder: Path) -> list:
    with open(folder / "designs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_an_edited_figure_does_not_change_the_recommended_design(tmp_path, capsys):
    first = _design(tmp_path, "3", tmp_path / "d")
    index = first["recommended"]["index"]
    run = tmp_path / "d" / "runs" / f"{index:05d}.json"
    _edit(_set("metrics.max_error_m", 99.0))(run)
    capsys.readouterr()
    again = _design(tmp_path, "3", tmp_path / "d", "--resume")
    assert again["recommended"] == first["recommended"] and again["rerun"] == 1 and again["executed"] == 1
    assert "lgcf: design study: 1 of the spec's run files failed their check" in capsys.readouterr().err
    assert json.loads(run.read_text())["metrics"]["max_error_m"] == first["recommended"]["figures"]["max_error_m"]


@pytest.mark.slow
def test_without_its_spec_file_another_spec_does_not_reuse_the_old_runs(tmp_path):
    _design(tmp_path, "3", tmp_path / "d")
    (tmp_path / "d" / "spec.json").unlink()
    resumed = _design(tmp_path, "2", tmp_path / "d", "--resume")
    fresh = _design(tmp_path, "2", tmp_path / "fresh")
    assert (resumed["rerun"], resumed["reused"], resumed["executed"]) == (2, 0, 2)
    assert _figures(tmp_path / "d") == _figures(tmp_path / "fresh")
    assert resumed["recommended"] == fresh["recommended"]


@pytest.mark.slow
def test_an_unreachable_scheduler_leaves_nothing(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(path="3", bound=0.45))
    assert main(["design", str(spec), "--out", str(tmp_path / "d"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lgcf: error: --scheduler = 'tcp://127.0.0.1:9': cannot connect") and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]
