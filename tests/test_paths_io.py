"""User paths from CSV, export round trip, load_path dispatch and the path figure (Sec. 4.1, Fig. 4-7)."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.paths import PathWarning, builtin_path, load_path, load_path_csv, plot_path, save_path_csv


def write(tmp_path, text, name="user.csv"):
    file = tmp_path / name
    file.write_text(text)
    return file


def csv_of(t, x, y, header="t,x,y"):
    rows = zip(map(float, t), map(float, x), map(float, y), strict=True)
    return header + "\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in rows)


def test_round_trip_of_a_builtin_path(tmp_path):
    original = builtin_path(3, seed=2)
    file = tmp_path / "p3.csv"
    save_path_csv(original, file)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p3.csv"]  # no temp file left behind
    with warnings.catch_warnings():
        warnings.simplefilter("error", PathWarning)
        loaded = load_path_csv(file)
    assert loaded.name == "p3.csv"
    assert np.array_equal(loaded.t_s, original.t_s)
    assert np.array_equal(loaded.x_m, original.x_m) and np.array_equal(loaded.y_m, original.y_m)
    # central differences of the exported positions recover the speeds within O(a dt)
    np.testing.assert_allclose(loaded.vx_mps, original.vx_mps, atol=2e-3)
    np.testing.assert_allclose(loaded.vy_mps, original.vy_mps, atol=2e-3)


def test_coarse_file_is_shifted_resampled_and_differentiated(tmp_path):
    t = np.arange(0.0, 6.01, 0.1)
    x = -10 + 0.25 * t**2  # a = 0.5 m/s^2, v = 0.5 t
    y = 2.0 - 1.5 * t  # v = -1.5 m/s
    path = load_path_csv(write(tmp_path, csv_of(t + 100.0, x, y)))
    assert path.t_s[0] == 0.0 and path.dt_s == pytest.approx(1e-3)
    assert path.duration_s == pytest.approx(6.0, abs=1e-9)
    inner = (path.t_s > 0.2) & (path.t_s < 5.8)
    np.testing.assert_allclose(path.vx_mps[inner], 0.5 * path.t_s[inner], atol=1e-9)
    np.testing.assert_allclose(path.ax_mps2[inner], 0.5, atol=1e-9)
    np.testing.assert_allclose(path.vy_mps, -1.5, atol=1e-9)
    assert path.at(3.05)[0] == pytest.approx((-10 + 0.25 * 3.0**2 + -10 + 0.25 * 3.1**2) / 2, abs=1e-9)


def test_header_is_case_and_space_tolerant_and_blank_lines_skipped(tmp_path):
    path = load_path_csv(write(tmp_path, " T , X , Y \n0,0,0\n\n1,0.5,0\n2,1,0\n"))
    assert path.x_m[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("", r"line 1 must be the header 't,x,y'"),
        ("0,0,0\n1,0,0\n2,0,0\n", r"line 1 must be the header"),
        ("t,x\n0,0\n1,0\n2,0\n", r"line 1 must be the header .*'t,x'"),
        ("t,x,y,z\n0,0,0,0\n", r"line 1 must be the header"),
        ("t,x,y\n0,0,0\n1,0,0,9\n2,0,0\n", r"line 3 has 4 columns, must have 3 \(t,x,y\)"),
        ("t,x,y\n0,0,0\n1,0\n2,0,0\n", r"line 3 has 2 columns, must have 3 \(t,x,y\)"),
        ("t,x,y\n0,0,0\n1,abc,0\n2,0,0\n", r"line 3: x = 'abc': must be a number"),
        ("t,x,y\n0,0,0\n1,nan,0\n2,0,0\n", r"line 3: x = nan: not finite, must be a finite number"),
        ("t,x,y\n0,0,0\n1,0,inf\n2,0,0\n", r"line 3: y = inf: not finite, must be a finite number"),
        ("t,x,y\n0,0,0\n2,0,0\n1,0,0\n", r"line 4: t = 1 s does not increase \(previous 2 s\)"),
        ("t,x,y\n0,0,0\n1,0,0\n1,0,0\n", r"line 4: t = 1 s does not increase"),
        ("t,x,y\n0,0,0\n1,0,0\n", r"2 data rows, need at least 3"),
        ("t,x,y\n0,0,0\n1,40.5,0\n2,0,0\n", r"line 3: x = 40.5 m is outside the field, allowed \[-40, 40\] m"),
        ("t,x,y\n0,0,0\n\n1,0,0\n2,0,-10.1\n", r"line 5: y = -10.1 m is outside the field, allowed \[-10, 10\] m"),
        ("t,x,y\n0,0,0\n1e-4,0,0\n2e-4,0,0\n", r"lasts 0.0002 s, must last at least dt_s"),
    ],
)
def test_bad_csv_is_refused_with_row_and_range(tmp_path, text, pattern):
    file = write(tmp_path, text)
    with pytest.raises(LgcfError, match=pattern) as info:
        load_path_csv(file)
    assert str(file) in str(info.value) and "\n" not in str(info.value)


def test_missing_file_is_an_lgcf_error(tmp_path):
    with pytest.raises(LgcfError, match="no such file"):
        load_path_csv(tmp_path / "absent.csv")


def test_too_fast_path_warns_with_peak_and_limit(tmp_path):
    t = np.arange(0.0, 5.01, 0.5)
    file = write(tmp_path, csv_of(t, -30 + 6.0 * t, 0 * t))  # 6 m/s in X, crane limit 5
    with pytest.warns(PathWarning, match=r"peak \|vx\| = 6 m/s .* crane speed limit 5 m/s"):
        load_path_csv(file)


def test_too_much_acceleration_warns_with_peak_and_limit(tmp_path):
    t = np.arange(0.0, 1.01, 0.1)
    file = write(tmp_path, csv_of(t, 0 * t, 1.5 * t**2))  # a = 3 m/s^2 in Y, trolley limit 2.608
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_path_csv(file)
    assert {w.category for w in caught} == {PathWarning}
    axis = [str(w.message) for w in caught if "peak |" in str(w.message)]  # the axes' limits (Eq. 17-18)
    assert len(axis) == 1  # speed (<= 3 m/s) is fine, only ay warns
    assert re.search(r"peak \|ay\| = 3 m/s\^2 .* trolley acceleration limit 2.608 m/s\^2", axis[0])
    assert any("rover acceleration 3 m/s^2" in str(w.message) for w in caught)  # beyond the rover's 1 m/s^2 too


def test_load_path_dispatch(tmp_path):
    assert load_path("2", seed=1).name == "path 2"
    assert np.array_equal(load_path(4, seed=3).x_m, builtin_path(4, seed=3).x_m)
    file = tmp_path / "mine.CSV"
    save_path_csv(builtin_path(1, seed=0, dt_s=0.01), file)
    assert load_path(file).name == "mine.CSV"
    assert load_path(str(file)).duration_s == pytest.approx(builtin_path(1, dt_s=0.01).duration_s)
    for bad in ("5", "0", "path.txt", "abc"):
        with pytest.raises(LgcfError, match=r"must be one of 1, 2, 3, 4, figure8, slalom, estop, accel-step or a .csv file"):
            load_path(bad)


@pytest.mark.parametrize("number", [1, 4])  # a single-axis and a two-axis path
def test_plot_writes_a_png(tmp_path, number):
    out = plot_path(builtin_path(number, seed=0), tmp_path / "p.png")
    data = Path(out).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png"]
