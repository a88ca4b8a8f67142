"""The output layer: only regular files are replaced (never a device node, FIFO or socket), a command's files
appear as a complete set with a manifest or not at all, also under SIGINT and SIGTERM at random moments, and
``main()`` reports every failure as one line with its exit status."""

import json
import os
import random
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

import lgcf.cli.info
import lgcf.fileio
import lgcf.mpqp.cexport
import lgcf.mpqp.solver
import lgcf.sim.api
import lgcf.sim.results
import lgcf.studies.reproduce
import lgcf.studies.runner
import lgcf.studies.sweep.execution
from lgcf.cli import EXIT_INTERNAL, EXIT_SIGINT, EXIT_SIGTERM, main
from lgcf.errors import LgcfError, Terminated
from lgcf.fileio import MANIFEST, atomic_write, atomic_write_text, check_output_set, output_set

QP = {"H": [[1.0]], "F": [[0.0]], "A": [[1.0], [-1.0]], "b": [1.0, 1.0], "S": [[0.0], [0.0]],
      "theta_min": [-1.0], "theta_max": [1.0]}
SIMULATE_FILES = ("simulate_path1_pi_kinematic_seed0.png", "simulate_path1_pi_kinematic_seed0.npz",
                  "simulate_path1_pi_kinematic_seed0.html")
DRIVE_FILES = ("drive.png", "drive_signals.npz", "drive_summary.json")
EXPECTED = {signal.SIGINT: (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n"),
            signal.SIGTERM: (EXIT_SIGTERM, "lgcf: terminated (SIGTERM)\n")}


def run(argv, capsys) -> tuple[int, str]:
    """``main(argv)`` in-process: (exit status, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def hidden(folder: Path) -> list[str]:
    """Every hidden file or folder (a temporary or a staging folder) under ``folder``."""
    return sorted(str(p) for p in folder.rglob(".*"))


def kind(path: Path) -> str:
    return stat.filemode(os.lstat(path).st_mode)[0]


def assert_refused(code: int, err: str, path: Path):
    assert code == 2, err
    assert re.fullmatch(rf"lgcf: error: --(out|output) {re.escape(str(path))}: exists and is not a regular file\n",
                        err), err


# Device nodes, FIFOs, sockets and symlinks to them are never replaced ---------------------------------------


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="mknod needs root")
def test_a_character_device_given_as_output_is_untouched(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(lgcf.mpqp.solver, "solve_mpqp", lambda problem: pytest.fail("solved before checking --out"))
    qp = tmp_path / "ok.json"
    qp.write_text(json.dumps(QP))
    fake = tmp_path / "fakenull"
    os.mknod(fake, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    code, err = run(["mpqp", "solve", qp, "--out", fake], capsys)
    assert err == f"lgcf: error: --out {fake}: exists and is not a regular file\n" and code == 2
    assert stat.S_ISCHR(os.lstat(fake).st_mode)


OUTPUT_FILE_OPTIONS = {
    "mpqp_solve": ["mpqp", "solve", "{qp}", "--out", "{target}"],
    "empc_eval": ["empc", "eval", "--axis", "crane", "--input", "{p}", "--output", "{target}"],
    "empc_export_qp": ["empc", "export-qp", "--axis", "crane", "--out", "{target}"],
    "empc_plot": ["empc", "plot", "--axis", "crane", "--out", "{target}"],
}


def special(tmp_path: Path, what: str, name: str = "special") -> Path:
    """A FIFO, a socket, or a symlink to a FIFO at ``tmp_path/name``."""
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if what == "fifo":
        os.mkfifo(path)
    elif what == "socket":
        import socket

        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        sock.close()
    else:
        os.mkfifo(tmp_path / "fifo-target")
        path.symlink_to(tmp_path / "fifo-target")
    return path


@pytest.mark.parametrize("what", ["fifo", "socket", "symlink"])
@pytest.mark.parametrize("case", sorted(OUTPUT_FILE_OPTIONS))
def test_output_file_options_refuse_what_is_not_a_regular_file(tmp_path, capsys, monkeypatch, case, what):
    monkeypatch.setattr(lgcf.mpqp.solver, "solve_mpqp", lambda problem: pytest.fail("solved before checking --out"))
    (tmp_path / "qp.json").write_text(json.dumps(QP))
    (tmp_path / "p.csv").write_text("0,0,0\n")
    target = special(tmp_path, what)
    before = kind(target)
    argv = [a.format(qp=tmp_path / "qp.json", p=tmp_path / "p.csv", target=target) for a in OUTPUT_FILE_OPTIONS[case]]
    code, err = run(argv, capsys)
    assert_refused(code, err, target)
    assert kind(target) == before and hidden(tmp_path) == []


OUTPUT_FOLDER_OPTIONS = {
    "simulate": (["simulate", "--out", "{d}"], SIMULATE_FILES[0]),
    "simulate_manifest": (["simulate", "--out", "{d}"], MANIFEST),
    "reproduce": (["reproduce", "--controllers", "pi", "--out", "{d}"], "results.json"),
    "reproduce_figure": (["reproduce", "--controllers", "pi", "--out", "{d}"], "fig9_path1_comparison.png"),
    "drive": (["drive", "--duration", "0.01", "--out", "{d}"], "drive_signals.npz"),
    "empc_export_c": (["empc", "export-c", "--axis", "crane", "--out", "{d}"], "lgcf_empc_crane.c"),
    "sweep": (["sweep", "{scenario}", "--out", "{d}", "--workers", "1"], "summary.json"),
}


@pytest.mark.parametrize("case", sorted(OUTPUT_FOLDER_OPTIONS))
def test_files_inside_output_folders_that_are_not_regular_are_refused_before_any_work(tmp_path, capsys,
                                                                                       monkeypatch, case):
    for module, name in ((lgcf.sim.api, "simulate"), (lgcf.studies.runner, "executor")):
        monkeypatch.setattr(module, name, lambda *a, **k: pytest.fail("work started before checking --out"))
    scenario = tmp_path / "s.toml"
    scenario.write_text("path = 3\nruns = 2\n")
    argv, name = OUTPUT_FOLDER_OPTIONS[case]
    d = tmp_path / "d"
    fifo = special(d, "fifo", name)
    code, err = run([a.format(d=d, scenario=scenario) for a in argv], capsys)
    assert_refused(code, err, fifo)
    assert kind(fifo) == "p" and sorted(p.name for p in d.iterdir()) == [name]


def test_atomic_write_checks_again_right_before_the_rename(tmp_path):
    """A FIFO appearing at the target while the file is written is not replaced; no temporary is left."""
    target = tmp_path / "out.txt"
    with pytest.raises(LgcfError, match="out.txt: exists and is not a regular file"):
        atomic_write(target, lambda tmp: (Path(tmp).write_text("x"), os.mkfifo(target)))
    assert kind(target) == "p" and hidden(tmp_path) == []


def test_an_output_set_checks_its_targets_before_moving_any(tmp_path):
    d = tmp_path / "d"
    atomic_write_text(d / "a.txt", "old a")
    with pytest.raises(LgcfError, match="b.txt: exists and is not a regular file"), output_set(d, "test") as s:
        atomic_write_text(s.staging / "a.txt", "new a")
        atomic_write_text(s.staging / "b.txt", "new b")
        os.mkfifo(d / "b.txt")
    assert (d / "a.txt").read_text() == "old a" and kind(d / "b.txt") == "p" and hidden(tmp_path) == []


def test_a_regular_file_and_a_symlink_to_one_are_replaced_atomically(tmp_path):
    (tmp_path / "real.txt").write_text("real")
    (tmp_path / "link.txt").symlink_to(tmp_path / "real.txt")
    (tmp_path / "plain.txt").write_text("old")
    atomic_write_text(tmp_path / "plain.txt", "new")
    atomic_write_text(tmp_path / "link.txt", "new link")
    assert (tmp_path / "plain.txt").read_text() == "new" and (tmp_path / "real.txt").read_text() == "real"
    assert kind(tmp_path / "link.txt") == "-" and (tmp_path / "link.txt").read_text() == "new link"


# Output sets ------------------------------------------------------------------------------------------------


def test_a_new_output_set_appears_whole_with_its_manifest(tmp_path):
    d = tmp_path / "a" / "b"
    with output_set(d, "lgcf test") as s:
        atomic_write_text(s.staging / "x.txt", "x")
        atomic_write_text(s.staging / "sub" / "y.txt", "yy")
        assert not d.exists()  # nothing in place before the block succeeds
        assert s.final(s.staging / "sub" / "y.txt") == d / "sub" / "y.txt"
    manifest = json.loads((d / MANIFEST).read_text())
    assert manifest["command"] == "lgcf test" and manifest["format_version"] == 1
    assert [(f["name"], f["size"]) for f in manifest["files"]] == [("sub/y.txt", 2), ("x.txt", 1)]
    assert check_output_set(d) == ["sub/y.txt", "x.txt"] and hidden(tmp_path) == []
    assert stat.S_IMODE(d.stat().st_mode) == 0o777 & ~lgcf.fileio._umask()


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt(), Terminated()])
def test_a_failed_output_set_leaves_nothing_and_the_previous_set_untouched(tmp_path, exc):
    new = tmp_path / "new" / "deeper"
    with pytest.raises(type(exc)), output_set(new, "lgcf test") as s:
        atomic_write_text(s.staging / "x.txt", "x")
        raise exc
    assert list(tmp_path.iterdir()) == []  # not even the missing parent folder
    old = tmp_path / "old"
    with output_set(old, "lgcf test") as s:
        atomic_write_text(s.staging / "x.txt", "old")
    before = (old / MANIFEST).read_text()
    with pytest.raises(type(exc)), output_set(old, "lgcf test") as s:
        atomic_write_text(s.staging / "x.txt", "new")
        raise exc
    assert (old / MANIFEST).read_text() == before and check_output_set(old) == ["x.txt"]
    assert (old / "x.txt").read_text() == "old" and hidden(tmp_path) == []


def test_the_manifest_check_sees_a_changed_or_missing_file(tmp_path):
    with output_set(tmp_path / "d", "lgcf test", ) as s:
        atomic_write_text(s.staging / "x.txt", "x")
        atomic_write_text(s.staging / "y.txt", "y")
    (tmp_path / "d" / "x.txt").write_text("X")
    with pytest.raises(LgcfError, match="x.txt differs"):
        check_output_set(tmp_path / "d")
    (tmp_path / "d" / "x.txt").unlink()
    with pytest.raises(LgcfError, match="x.txt is missing"):
        check_output_set(tmp_path / "d")


def test_files_of_the_folder_outside_the_set_are_kept_and_keep_files_are_listed(tmp_path):
    d = tmp_path / "d"
    atomic_write_text(d / "mine.txt", "user's")
    atomic_write_text(d / "runs" / "1.json", "{}")
    with output_set(d, "lgcf test", keep=("runs/1.json",)) as s:
        atomic_write_text(s.staging / "x.txt", "x")
    assert (d / "mine.txt").read_text() == "user's"
    assert check_output_set(d) == ["runs/1.json", "x.txt"]


def test_a_write_error_in_the_staging_folder_names_the_output_folder(tmp_path):
    """A full disk while staging: one line naming the output folder, not the hidden temporary."""

    def full(tmp):
        raise OSError(28, "No space left on device", tmp)

    with pytest.raises(LgcfError, match=r"^\S+/d: cannot write the output files \(No space left on device\)$"), \
            output_set(tmp_path / "d", "lgcf test") as s:
        atomic_write(s.staging / "x.bin", full)
    assert list(tmp_path.iterdir()) == []


def test_signals_in_the_commit_are_delivered_after_it(tmp_path, monkeypatch):
    """SIGINT arriving while the files are moved into place: the set is completed, then interrupted."""
    commit = lgcf.fileio._commit

    def interrupted_commit(*args):
        signal.raise_signal(signal.SIGINT)
        commit(*args)

    monkeypatch.setattr(lgcf.fileio, "_commit", interrupted_commit)
    with pytest.raises(KeyboardInterrupt), output_set(tmp_path / "d", "lgcf test") as s:
        atomic_write_text(s.staging / "x.txt", "x")
    assert check_output_set(tmp_path / "d") == ["x.txt"] and hidden(tmp_path) == []


# The interrupts of the reproductions -------------------------------------------------------------------------


def test_simulate_interrupted_at_the_results_file_leaves_no_figure(tmp_path, capsys, monkeypatch):
    def interrupted(self, path):
        raise KeyboardInterrupt

    monkeypatch.setattr(lgcf.sim.results.SimulationResult, "save", interrupted)
    code, err = run(["simulate", "--out", tmp_path / "d"], capsys)
    assert (code, err) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_reproduce_interrupted_at_results_json_leaves_the_previous_set(tmp_path, capsys, monkeypatch):
    d = tmp_path / "d"
    with output_set(d, "lgcf reproduce") as s:  # a previous set
        for name in ("results.json", "fig9_path1_comparison.png"):
            atomic_write_text(s.staging / name, "previous")
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    argv = ["reproduce", "--controllers", "pi", "--workers", "1", "--json", "--out", d]

    def terminated(*args):
        raise Terminated

    monkeypatch.setattr(lgcf.studies.reproduce, "write_report", terminated)
    code, err = run(argv, capsys)
    assert (code, err) == (EXIT_SIGTERM, "lgcf: terminated (SIGTERM)\n")
    assert {p.name: p.read_bytes() for p in d.iterdir() if p.name != "runs"} == before and hidden(tmp_path) == []
    assert check_output_set(d) == ["fig9_path1_comparison.png", "results.json"]  # the previous set, whole
    assert_whole_run_files(d / "runs")  # and the finished runs, for --resume


def assert_whole_run_files(runs: Path) -> None:
    """``runs`` holds only whole run files (a study's, read by --resume)."""
    version = lgcf.studies.runner.RUN_FORMAT_VERSION
    assert runs.is_dir() and all(json.loads(p.read_text())["format_version"] == version for p in runs.iterdir())


def test_export_c_writes_both_files_or_neither(tmp_path, capsys, monkeypatch):
    real = lgcf.mpqp.cexport.atomic_write_text

    def second_fails(path, text):
        if str(path).endswith(".c"):
            raise KeyboardInterrupt
        return real(path, text)

    monkeypatch.setattr(lgcf.mpqp.cexport, "atomic_write_text", second_fails)
    code, err = run(["empc", "export-c", "--axis", "crane", "--out", tmp_path / "c"], capsys)
    assert code == EXIT_SIGINT and list(tmp_path.iterdir()) == []
    monkeypatch.setattr(lgcf.mpqp.cexport, "atomic_write_text", real)
    assert run(["empc", "export-c", "--axis", "crane", "--out", tmp_path / "c"], capsys)[0] == 0
    assert check_output_set(tmp_path / "c") == ["lgcf_empc_crane.c", "lgcf_empc_crane.h"]


def test_a_huge_seed_is_refused_before_any_folder_is_created(tmp_path, capsys):
    code, err = run(["simulate", "--seed", str(10**400), "--out", tmp_path / "d"], capsys)
    assert code == 2 and err.startswith("lgcf: error: ") and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_sweep_is_resumable_and_never_half_written(tmp_path, capsys, monkeypatch):
    scenario = tmp_path / "s.toml"
    scenario.write_text("path = 3\nruns = 4\n")
    d = tmp_path / "d"
    run_one = lgcf.studies.sweep.execution.simulation_record
    calls = []

    def interrupted_after_two(*arguments):
        calls.append(arguments)
        if len(calls) == 3:
            raise Terminated
        return run_one(*arguments)

    monkeypatch.setattr(lgcf.studies.sweep.execution, "simulation_record", interrupted_after_two)
    code, err = run(["sweep", scenario, "--out", d, "--workers", "1", "--json"], capsys)
    assert (code, err) == (EXIT_SIGTERM, "lgcf: terminated (SIGTERM)\n")
    runs = sorted(p.name for p in (d / "runs").iterdir())
    assert runs == ["00000.json", "00001.json"] and hidden(tmp_path) == []
    assert all(json.loads((d / "runs" / r).read_text())["status"] == "ok" for r in runs)
    assert sorted(p.name for p in d.iterdir()) == ["runs", "sweep.json"]  # resumable: no summary, no manifest
    monkeypatch.setattr(lgcf.studies.sweep.execution, "simulation_record", run_one)
    code, _ = run(["sweep", scenario, "--out", d, "--workers", "1", "--resume", "--json"], capsys)
    assert code == 0
    names = check_output_set(d)
    assert names == sorted(["runs.csv", "summary.json", "sweep.json", "sweep_hist.png", "sweep_scatter.png",
                            "report.md", "report.html",
                            *(f"runs/{i:05d}.json" for i in range(4))]) and hidden(tmp_path) == []


# Interrupts at random moments -------------------------------------------------------------------------------


def assert_previous_or_new_set(d: Path, previous: str | None, names: tuple[str, ...]):
    """``d`` holds exactly the previous complete set (manifest text ``previous``), or a complete new set of
    ``names``; nowhere under its parent a hidden temporary."""
    if previous is None and not d.exists():
        return
    listed = check_output_set(d)  # every listed file there, with its size and hash
    assert sorted(p.relative_to(d).as_posix() for p in d.rglob("*")) == sorted([*names, MANIFEST])
    if (d / MANIFEST).read_text() != previous:
        assert listed == sorted(names)


class SignalAtLine:
    """Runs ``main(argv)`` in-process and raises ``sig`` at the ``at``-th line executed in lgcf.fileio (a
    trace function): an interrupt at a chosen point of the output layer. ``lines`` counts the lines of the
    last run, ``fired`` tells whether the signal was raised."""

    def __init__(self, capsys):
        self.capsys, self.lines, self.fired = capsys, 0, False

    def __call__(self, argv, at: int | None = None, sig: int = signal.SIGINT):
        self.lines, self.fired = 0, False

        def local(frame, event, arg):
            self.lines += 1
            if self.lines == at:
                self.fired = True
                signal.raise_signal(sig)
            return local

        sys.settrace(lambda frame, event, arg: local if frame.f_code.co_filename == lgcf.fileio.__file__ else None)
        try:
            code, err = run(argv, self.capsys)
        finally:
            sys.settrace(None)
        assert (code, err) == (EXPECTED[sig] if self.fired else (0, "")), err
        return code


@pytest.mark.slow
def test_random_interrupts_inside_the_output_layer(tmp_path, capsys):
    """SIGINT or SIGTERM raised at a random line of lgcf.fileio during ``lgcf drive --out D`` (seeded)."""
    rng = random.Random(20240613)
    d = tmp_path / "d"
    traced = SignalAtLine(capsys)
    drive = ["drive", "--duration", "0.01", "--out", d, "--force", "--seed"]
    traced([*drive, 0])
    traced([*drive, 1])  # into an existing folder
    total = traced.lines
    assert total > 100
    codes = []
    for trial in range(10):
        previous = (d / MANIFEST).read_text() if d.exists() else None
        codes.append(traced([*drive, trial + 2], rng.randrange(1, total), rng.choice(list(EXPECTED))))
        assert_previous_or_new_set(d, previous, DRIVE_FILES)
        assert hidden(tmp_path) == []
    assert {EXIT_SIGINT, EXIT_SIGTERM} <= set(codes) and codes.count(0) <= 2


def test_random_interrupts_of_a_single_file_output(tmp_path, capsys):
    """``lgcf mpqp solve --out law.npz`` interrupted at random lines of lgcf.fileio: the old law or a whole
    new one, never a temporary."""
    from lgcf.mpqp.law import ExplicitLaw

    rng = random.Random(5)
    (tmp_path / "qp.json").write_text(json.dumps(QP))
    law = tmp_path / "law.npz"
    solve = ["mpqp", "solve", tmp_path / "qp.json", "--out", law]
    traced = SignalAtLine(capsys)
    traced(solve)
    total, regions = traced.lines, ExplicitLaw.load(law).n_regions
    for _ in range(10):
        before = law.read_bytes()
        traced(solve, rng.randrange(1, total), rng.choice(list(EXPECTED)))
        assert law.read_bytes() == before or ExplicitLaw.load(law).n_regions == regions
        assert sorted(p.name for p in tmp_path.iterdir()) == ["law.npz", "qp.json"]


@pytest.mark.slow
def test_random_signals_to_a_running_simulate(tmp_path):
    """``lgcf simulate --out D`` in a subprocess, SIGINT or SIGTERM at a random moment (seeded) of the run or
    of its writing: D holds the previous complete set or the new one, stderr one line, no hidden temporary."""
    rng = random.Random(7)
    d = tmp_path / "d"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}

    def start(*argv):
        return subprocess.Popen([sys.executable, "-m", "lgcf", *argv], cwd=tmp_path, env=env, text=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import lgcf.cli"], check=True, env=env)
    imported = time.perf_counter() - t0  # before main() runs, the default handlers are in force
    t0 = time.perf_counter()
    p = start("simulate", "--out", str(d))
    assert p.wait(60) == 0
    whole = time.perf_counter() - t0
    started = time.monotonic()
    outcomes = []
    while len(outcomes) < 2 or (len(outcomes) < 5 and time.monotonic() - started < 12):  # < 30 s when loaded
        previous = (d / MANIFEST).read_text()
        sig = rng.choice([signal.SIGINT, signal.SIGTERM])
        p = start("simulate", "--out", str(d), "--force")
        if rng.random() < 0.5:  # any moment of the run
            time.sleep(rng.uniform(2 * imported + 0.2, 0.9 * whole))
        else:  # a moment of the writing: once the staging folder is there
            while not list(d.glob(".lgcf-staging-*")) and p.poll() is None:
                time.sleep(0.01)
            time.sleep(rng.uniform(0, 0.2))
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        # -sig: the signal came while Python was exiting, after main() (its default action is then back)
        assert (p.returncode, err) in ((0, ""), EXPECTED[sig], (-sig, "")), err
        outcomes.append(p.returncode)
        assert_previous_or_new_set(d, previous, SIMULATE_FILES)
        assert hidden(tmp_path) == []
    assert {EXIT_SIGINT, EXIT_SIGTERM} & set(outcomes), outcomes


def quiet_workers(group: int) -> list[int]:
    """The processes of the process group ``group`` that ignore SIGINT: a study's workers once started
    (:func:`lgcf.studies.workers.quiet_worker`), read from /proc."""
    found = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            stat, status = (proc / "stat").read_text(), (proc / "status").read_text()
        except OSError:  # gone meanwhile
            continue
        pgrp = int(stat.rsplit(")", 1)[1].split()[2])
        ignored = int(re.search(r"^SigIgn:\s*([0-9a-f]+)$", status, re.M).group(1), 16)
        if pgrp == group and ignored >> (signal.SIGINT - 1) & 1:
            found.append(int(proc.name))
    return found


def wait_for(event, timeout_s: float = 120) -> None:
    """Until ``event()`` is true (polled every 20 ms), at most ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not event() and time.monotonic() < deadline:
        time.sleep(0.02)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "moment"), [(signal.SIGINT, "runs"), (signal.SIGTERM, "writing")])
def test_a_signal_to_the_process_group_of_reproduce_is_one_line_and_prompt(tmp_path, sig, moment):
    """Ctrl-C reaches the workers too: they stay quiet, the parent stops them and reports in one line. The
    signal comes while the workers run (once one of them is started) or while the figures are written (once the
    staging folder is there)."""
    p = subprocess.Popen([sys.executable, "-m", "lgcf", "reproduce", "--controllers", "pi", "lqi", "--json",
                          "--out", str(tmp_path / "d")], cwd=tmp_path, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    if moment == "runs":
        wait_for(lambda: quiet_workers(p.pid) or p.poll() is not None)
    else:
        wait_for(lambda: list(tmp_path.glob(".d.lgcf-staging-*")) or list(tmp_path.glob("d/.lgcf-staging-*"))
                 or p.poll() is not None)  # beside d, or inside it once a run file has made it
    assert p.poll() is None and (moment != "runs" or quiet_workers(p.pid))
    os.killpg(p.pid, sig)
    t0 = time.monotonic()
    _, err = p.communicate(timeout=60)
    assert (p.returncode, err) == EXPECTED[sig] and time.monotonic() - t0 < 10
    assert [p.name for p in tmp_path.iterdir()] in ([], ["d"])  # nothing, or the finished runs for --resume
    if (tmp_path / "d").exists():
        assert [p.name for p in (tmp_path / "d").iterdir()] == ["runs"]
        assert_whole_run_files(tmp_path / "d" / "runs")


# main(): one line and an exit status for every failure -------------------------------------------------------


def failing(exc):
    def func(args):
        raise exc

    return func


@pytest.mark.parametrize(("exc", "code", "line"), [
    (LgcfError("bad\ninput"), 2, "lgcf: error: bad\\ninput"),
    (OSError(28, "No space left on device", "f.txt"), 2, "lgcf: error: f.txt: No space left on device"),
    (RuntimeError("boom"), EXIT_INTERNAL,
     "lgcf: internal error: RuntimeError: boom (run with --debug for the traceback)"),
    (ZeroDivisionError("float division by zero"), EXIT_INTERNAL,
     "lgcf: internal error: ZeroDivisionError: float division by zero (run with --debug for the traceback)"),
    (KeyboardInterrupt(), EXIT_SIGINT, "lgcf: interrupted (SIGINT)"),
    (Terminated(), EXIT_SIGTERM, "lgcf: terminated (SIGTERM)"),
])
def test_every_failure_is_one_line_with_its_status_and_the_traceback_only_with_debug(capsys, monkeypatch, exc,
                                                                                     code, line):
    monkeypatch.setattr(lgcf.cli.info, "run", failing(exc))
    assert run(["info"], capsys) == (code, line + "\n")
    status, err = run(["--debug", "info"], capsys)
    assert status == code and err.startswith("Traceback") and err.endswith(line + "\n")


def test_a_closed_stdout_is_not_a_failure(capsys, monkeypatch):
    monkeypatch.setattr(lgcf.cli.info, "run", failing(BrokenPipeError(32, "Broken pipe")))
    monkeypatch.setattr(os, "dup2", lambda fd, fd2: None)  # keep pytest's stdout
    assert run(["info"], capsys) == (0, "")


def test_sigterm_during_a_command_is_a_clean_exit_143_and_the_handler_is_restored(capsys, monkeypatch):
    def command(args):
        signal.raise_signal(signal.SIGTERM)
        pytest.fail("SIGTERM did not stop the command")

    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(lgcf.cli.info, "run", command)
    assert run(["info"], capsys) == (EXIT_SIGTERM, "lgcf: terminated (SIGTERM)\n")
    assert signal.getsignal(signal.SIGTERM) is before


def test_the_console_script_reports_an_internal_error_in_one_line(tmp_path):
    """Through a real process: exit 3, one line, no traceback."""
    code = ("import sys, lgcf.cli, lgcf.cli.info as i; i.run = lambda args: 1 / 0; "
            "lgcf.cli.run()")
    p = subprocess.run([sys.executable, "-c", code, "info"], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 3 and p.stderr == ("lgcf: internal error: ZeroDivisionError: division by zero "
                                              "(run with --debug for the traceback)\n")




def test_the_program_interrupted_inside_eval_exits_130_with_its_line_and_output(tmp_path):
    """The ``lgcf`` program (``python -m lgcf``'s entry) when a KeyboardInterrupt comes inside eval() of a
    string, as namedtuple's does while matplotlib imports a plugin: status 130, the one line, and what the
    command had printed (still buffered: the program leaves without the interpreter's normal exit)."""
    code = ("import lgcf.cli, lgcf.cli.info as info\n"
            "def interrupted(args):\n"
            "    print('partial')\n"
            "    eval('(_ for _ in ()).throw(KeyboardInterrupt())')\n"
            "info.run = interrupted\n"
            "lgcf.cli.run()\n")
    (tmp_path / "interrupted_program.py").write_text(code)
    p = subprocess.run([sys.executable, "-m", "interrupted_program", "info"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert (p.returncode, p.stderr, p.stdout) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n", "partial\n")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_swallowed_by_a_ctypes_callback_still_ends_the_command(capsys, monkeypatch, sig):
    """A signal handled inside a ctypes callback (llvmlite's, while numba compiles): ctypes reports the
    exception as "Exception ignored" and the command goes on; it still ends as interrupted, with the one line
    and nothing else on stderr."""
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    compare = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)

    def signalled(a, b):
        signal.raise_signal(sig)
        return 0

    def command(args):
        items = (ctypes.c_int * 2)(2, 1)
        libc.qsort(items, 2, ctypes.sizeof(ctypes.c_int), compare(signalled))  # goes on past the callback
        return 0

    monkeypatch.setattr(lgcf.cli.info, "run", command)
    assert run(["info"], capsys) == EXPECTED[sig]
