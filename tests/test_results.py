"""Results container: save/load round trip, CSV export, refusal of foreign or wrong-version files."""

import json

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.sim.results import FORMAT_VERSION, SimulationResult, load_result


def sample():
    t = np.arange(5) * 0.005
    return SimulationResult({"t_s": t, "error_m": np.sin(t)}, {"path": "x", "seed": 3}, {"max_error_m": 0.1})


def test_round_trip(tmp_path):
    r = sample()
    f = r.save(tmp_path / "r.npz")
    back = load_result(f)
    assert back.meta == r.meta and back.metrics == r.metrics
    assert all(np.array_equal(back.signals[k], r.signals[k]) for k in r.signals)
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]  # no temporary left behind


def test_csv_export(tmp_path):
    f = sample().to_csv(tmp_path / "r.csv")
    table = np.genfromtxt(f, delimiter=",", names=True)
    assert table.dtype.names == ("t_s", "error_m") and np.allclose(table["error_m"], np.sin(table["t_s"]))


def test_bad_files(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(LgcfError, match="not an lgcf results file"):
        load_result(junk)
    with pytest.raises(LgcfError, match="no such file"):
        load_result(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array(json.dumps({"format_version": FORMAT_VERSION + 1})))
    with pytest.raises(LgcfError, match="format_version"):
        load_result(other)


def test_written_files_get_the_usual_mode(tmp_path):
    import os
    import stat

    from lgcf.fileio import atomic_write_text

    f = atomic_write_text(tmp_path / "a.txt", "x")
    plain = tmp_path / "b.txt"
    plain.write_text("x")
    assert stat.S_IMODE(os.stat(f).st_mode) == stat.S_IMODE(os.stat(plain).st_mode)
