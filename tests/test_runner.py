"""lgcf.studies.runner: run files written as jobs finish, a resumed runner reuses them (and counts them), a run
file of another job is refused, and the progress line gives the total and an ETA on its own line."""

import hashlib
import io
import json

import pytest

from lgcf.errors import LgcfError
from lgcf.studies.runner import Job, Progress, Runner, clock, run_file


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def square(x: int) -> dict:
    return {"status": "ok", "value": x * x}


def jobs(n: int, offset: int = 0) -> list[Job]:
    return [Job(f"{i:05d}", square, (i + offset,), {"index": i}) for i in range(n)]


def test_clock_format():
    assert [clock(s) for s in (0, 9.4, 61, 3599.6, 3600, 7384)] == ["0:00", "0:09", "1:01", "1:00:00", "1:00:00",
                                                                      "2:03:04"]


def test_progress_line_gives_total_reused_elapsed_and_eta_from_the_runs_executed():
    t = Clock()
    p = Progress("sweep (lqi, kinematic)", 10, stream=io.StringIO(), clock_s=t)
    assert p.line() == "sweep (lqi, kinematic): 0 of 10 runs (0 reused), 0:00 elapsed, ETA -"
    p.add(reused=4)  # reused runs take no time: they say nothing of the rate
    t.now += 30
    p.add(executed=2)  # 15 s a run, 4 runs left
    assert p.line() == "sweep (lqi, kinematic): 6 of 10 runs (4 reused), 0:30 elapsed, ETA 1:00"
    q = Progress("design (cheapest, kinematic)", 324, stream=io.StringIO(), clock_s=t, at_most=True)
    assert q.line().startswith("design (cheapest, kinematic): 0 of at most 324 runs (0 reused)")


def test_progress_off_a_terminal_writes_nothing():
    t, stream = Clock(), io.StringIO()
    p = Progress("reproduce (kinematic)", 3, stream=stream, clock_s=t)
    p.add(executed=1)
    t.now += 20
    p.add(executed=1)
    p.close(completed=False)
    p.close()
    assert stream.getvalue() == ""


def test_progress_on_a_terminal_updates_in_place_and_is_erased_before_an_error():
    t, stream = Clock(), Terminal()
    p = Progress("reproduce (kinematic)", 3, stream=stream, clock_s=t)
    p.add(executed=1)
    assert stream.getvalue().startswith("\rreproduce (kinematic): 1 of 3 runs") and not stream.getvalue().endswith("\n")
    p.close(completed=False)  # an error follows: its line replaces the progress line
    assert stream.getvalue().endswith("\r\x1b[K") and "\n" not in stream.getvalue()
    done = Terminal()
    q = Progress("reproduce (kinematic)", 1, stream=done, clock_s=t)
    q.add(executed=1)
    q.close()
    assert done.getvalue().endswith("reproduce (kinematic): 1 of 1 runs (0 reused), 0:00 elapsed, ETA 0:00\x1b[K\n")
    off = Terminal()
    Progress("x", 1, enabled=False, stream=off).add(executed=1)
    assert off.getvalue() == ""


def test_runner_writes_run_files_and_a_resumed_runner_reuses_them(tmp_path):
    quiet = Progress("t", 5, enabled=False)
    with Runner(tmp_path, "test study", "test", quiet, workers=1) as runner:
        first = runner.run(jobs(3))
    assert runner.executed == 3 and runner.reused == 0
    written = json.loads(run_file(tmp_path, "00002").read_text())
    assert written == first["00002"]
    content = {"format_version": 2, "job": jobs(3)[2].digest(), "index": 2, "status": "ok", "value": 4}
    assert written == {**content, "digest": hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()}
    with Runner(tmp_path, "test study", "test", quiet, workers=1, resume=True) as again:
        records = again.run(jobs(5))
    assert (again.reused, again.executed, again.rerun) == (3, 2, 0)
    assert [records[k]["value"] for k in sorted(records)] == [0, 1, 4, 9, 16]
    assert {k: records[k] for k in first} == first
    other = [Job("00001", square, (1,), {"index": 7}), Job("00002", square, (3,), {"index": 2})]
    with Runner(tmp_path, "test study", "test", quiet, workers=1, resume=True) as third:
        records = third.run(other)
    assert (third.reused, third.executed, third.rerun) == (0, 2, 2)  # another job's records are run again
    assert "00001.json: the record of another job" in third.refused["00001"]
    assert (records["00001"]["index"], records["00002"]["value"]) == (7, 9)


def test_jobs_of_other_arguments_or_functions_have_other_digests():
    assert Job("a", square, (2,)).digest() == Job("b", square, (2,)).digest()
    assert len({Job("a", square, (2,)).digest(), Job("a", square, (2.5,)).digest(), Job("a", dict, (2,)).digest(),
                Job("a", square, (2,), {"index": 1}).digest()}) == 4


def test_a_function_that_returns_no_record_is_refused(tmp_path):
    with pytest.raises(LgcfError, match="run 00000: its function returned no record with status ok or error"), \
            Runner(tmp_path, "test study", "test", Progress("t", 1, enabled=False), workers=1) as runner:
        runner.run([Job("00000", dict, (), {})])
    assert not (tmp_path / "runs").exists()
