"""Interrupts are honoured at once and leave nothing (docs/reliability.md, "Interrupts"): one swallowed where
Python cannot raise it (a finalizer, a library's callback) still stops the command before it commits, SIGINT at
early instants of the real console script leaves nothing, and a long library call (qhull inside an mpQP solve)
is interrupted within a second."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import lgcf.sim.api
from lgcf.cli import EXIT_SIGINT, main
from lgcf.errors import RECEIVED

SCRIPT = Path(sys.executable).parent / "lgcf"  # the installed console script, as a user runs it


def run(argv, capsys) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


class SwallowsTheInterrupt:
    """An object whose finalizer receives SIGINT: Python reports the KeyboardInterrupt raised in it as
    "Exception ignored" and goes on."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        time.sleep(0.01)  # the handler runs here, inside the finalizer


def test_an_interrupt_swallowed_by_a_finalizer_still_stops_the_command_before_it_commits(tmp_path, capsys,
                                                                                          monkeypatch):
    real, calls = lgcf.sim.api.to_signals, []

    def signals_then_a_finalizer(*args):
        calls.append(time.perf_counter())
        SwallowsTheInterrupt()  # dropped at once: its __del__ runs here
        return real(*args)

    monkeypatch.setattr(lgcf.sim.api, "to_signals", signals_then_a_finalizer)
    t0 = time.perf_counter()
    code, err = run(["simulate", "--out", tmp_path / "d"], capsys)
    assert (code, err) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n")
    assert calls and time.perf_counter() - calls[0] < 1.0  # raised again at once, not at the end of the command
    assert list(tmp_path.iterdir()) == [] and RECEIVED == []
    assert time.perf_counter() - t0 < 60


def start(args, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen([str(SCRIPT), *args], cwd=cwd, env=env, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


def handlers_installed(pid: int) -> bool:
    """Whether the process ``pid`` catches SIGTERM: main() has installed its handlers (Python leaves SIGTERM
    at its default until then)."""
    with open(f"/proc/{pid}/status") as fh:
        caught = next(int(line.split()[1], 16) for line in fh if line.startswith("SigCgt:"))
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def test_sigint_at_early_instants_of_the_console_script_leaves_nothing(tmp_path):
    """SIGINT at several instants from main()'s start into the run of ``lgcf simulate --out D``: status 130,
    the one line, no folder and no hidden temporary."""
    for k, delay_s in enumerate((0.0, 0.05, 0.2, 0.5, 1.0)):
        out = tmp_path / f"d{k}"
        p = start(["simulate", "--controller", "empc-preview", "--out", str(out)], tmp_path)
        while p.poll() is None and not handlers_installed(p.pid):
            time.sleep(0.002)
        time.sleep(delay_s)
        p.send_signal(signal.SIGINT)
        sent = time.perf_counter()
        stdout, err = p.communicate(timeout=60)
        assert (p.returncode, err, stdout) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n", ""), delay_s
        assert time.perf_counter() - sent < 2.0, delay_s
        assert sorted(tmp_path.iterdir()) == [], delay_s


def large_mpqp(folder: Path, n_theta: int = 50) -> Path:
    """An mpQP of ``n_theta`` parameters whose first region is the whole box: qhull's halfspace intersection of
    its 2 ``n_theta`` sides (2^n_theta vertices) runs for hours in one call."""
    qp = {"H": [[1.0]], "F": [[0.0]] * n_theta, "A": [[1.0], [-1.0]], "b": [1.0, 1.0],
          "S": [[0.0] * n_theta] * 2, "theta_min": [-1.0] * n_theta, "theta_max": [1.0] * n_theta}
    f = folder / "qp.json"
    f.write_text(json.dumps(qp))
    return f


def test_sigint_inside_a_long_library_call_of_mpqp_solve_is_honoured_at_once(tmp_path):
    problem = large_mpqp(tmp_path)
    p = start(["mpqp", "solve", str(problem), "--allow-large", "--out", str(tmp_path / "law.npz")], tmp_path)
    time.sleep(6.0)  # imported, parsed and deep in the solve
    assert p.poll() is None
    p.send_signal(signal.SIGINT)
    sent = time.perf_counter()
    try:
        stdout, err = p.communicate(timeout=10)
    finally:
        p.kill()
    assert time.perf_counter() - sent < 2.0
    assert (p.returncode, err, stdout) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n", "")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["qp.json"]


STUDY_PATH = "t,x,y\n0,0,0\n0.5,0.2,0.1\n1,0.4,0.2\n1.5,0.5,0.3\n2,0.5,0.3\n"
STUDIES = {"sweep": 'path = "p.csv"\ncontroller = "pi"\nruns = 8\nseed = 1\n[distributions."sensors.vision_noise_m"]\n'
                    'kind = "uniform"\nlow = 0.005\nhigh = 0.02\n',
           "design": 'paths = ["p.csv"]\nseeds = [0, 1]\nsearch = "cheapest"\n[requirements]\nmax_error_m = 0.5\n'
                     '[variables]\ncontroller = ["pi", "lqi"]\n"sensors.vision_delay_samples" = [0, 1, 2]\n'}


@pytest.mark.slow
@pytest.mark.parametrize(("study", "workers", "delay_s"), [("design", "2", 0.3), ("design", "2", 1.5),
                                                           ("sweep", "1", 0.1), ("sweep", "2", 1.0)])
def test_ctrl_c_during_a_study_is_never_swallowed(tmp_path, study, workers, delay_s):
    """Ctrl-C (SIGINT to the whole process group) at an instant of a study's set-up or runs, in this process or
    with its local pool: status 130 within two seconds, the one line, and nothing committed (no summary, no
    manifest): the study does not finish its runs and report the interrupt afterwards."""
    (tmp_path / "p.csv").write_text(STUDY_PATH)
    (tmp_path / "study.toml").write_text(STUDIES[study])
    out = tmp_path / "out"
    p = subprocess.Popen([str(SCRIPT), study, "study.toml", "--workers", workers, "--out", str(out)], cwd=tmp_path,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"}, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True)
    try:
        while p.poll() is None and not handlers_installed(p.pid):
            time.sleep(0.002)
        time.sleep(delay_s)
        assert p.poll() is None, "the study ended before the interrupt: give it more runs"
        os.killpg(p.pid, signal.SIGINT)
        sent = time.perf_counter()
        stdout, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert (p.returncode, err) == (EXIT_SIGINT, "lgcf: interrupted (SIGINT)\n")
    assert time.perf_counter() - sent < 2.0
    kept = {x.name for x in out.iterdir()} if out.exists() else set()
    assert kept <= {"runs", "sweep.json", "spec.json"}, kept  # the runs done, never the study's results
