"""Every script in examples/ runs and prints the results its docstring promises, with the findings they
support: LQI ahead of PI, the preview MPC ahead of the paper's explicit MPC, the oracle ahead of lgcf's
estimator."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))
ARGS = {"compare_controllers.py": ["--controllers", "pi", "lqi"],
        "tracking_study.py": ["--seeds", "1", "--paths", "3", "--workers", "1", "--no-budget"],
        "feasibility_study.py": ["--seeds", "1", "--paths", "3", "--workers", "1", "--grid", "small"],
        "mismatch_study.py": ["--paths", "3", "--controllers", "lqi", "--cases", "mass+20", "--workers", "1"]}
NUM = r"(-?\d+\.\d+)"


def run_example(name: str, tmp_path) -> str:
    script = next(p for p in EXAMPLES if p.name == name)
    out = subprocess.run([sys.executable, str(script), *ARGS.get(name, [])], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_every_example_is_checked():
    assert {p.name for p in EXAMPLES} == set(ARGS)


@pytest.mark.slow
def test_compare_controllers_table(tmp_path):
    """One row per path and controller; RMS <= max dP; LQI tracks better than PI on every path (Fig. 9-12)."""
    rows = re.findall(rf"^\s*([1-4])\s+(pi|lqi)\s+{NUM}\s+{NUM}\s+{NUM}\s+(\d+)$",
                      run_example("compare_controllers.py", tmp_path), re.M)
    table = {(int(p), c): (float(mx), float(rms), float(eps), int(v)) for p, c, mx, rms, eps, v in rows}
    assert len(rows) == len(table) == 8
    for (path, _), (mx, rms, eps_h, violations) in table.items():
        assert 0 < rms <= mx and 0 < eps_h < 1 and violations == 0, path
    for path in (1, 2, 3, 4):
        assert table[path, "lqi"][0] < 0.6 * table[path, "pi"][0]


@pytest.mark.slow
def test_tracking_study_row(tmp_path):
    """The preview MPC beats the paper's explicit MPC, and the printed ratio is max dP over the floor."""
    out = run_example("tracking_study.py", tmp_path)
    (row,) = re.findall(rf"^\s*3 \|\s+{NUM}\s+{NUM} \|\s+{NUM}\s+{NUM}\s+{NUM}\s+{NUM}\s+(\d+)$", out, re.M)
    empc_max, empc_rms, pv_max, pv_rms, floor, ratio = map(float, row[:6])
    assert 0 < empc_rms <= empc_max and 0 < pv_rms <= pv_max and int(row[6]) == 0
    assert pv_max < 0.5 * empc_max
    assert 0 < floor and ratio == pytest.approx(pv_max / floor, abs=0.01)


@pytest.mark.slow
def test_feasibility_study_sections(tmp_path):
    out = run_example("feasibility_study.py", tmp_path)
    weights = re.findall(rf"^\s+{NUM} / {NUM}\s+\{{", out, re.M)
    (count,) = re.findall(r"\((\d+) settings", out)
    assert len(weights) == int(count) >= 2
    oracle = {(fid, who): tuple(map(float, v)) for fid, who, *v in
              re.findall(rf"^\s+(drive|kinematic)\s+(lgcf|oracle): {NUM} / {NUM}, floor {NUM}$", out, re.M)}
    assert len(oracle) == 4
    for fidelity in ("drive", "kinematic"):
        # told the jump instants, the estimator's floor and the tracking error are both lower
        assert oracle[fidelity, "oracle"][0] < oracle[fidelity, "lgcf"][0]
        assert oracle[fidelity, "oracle"][2] < oracle[fidelity, "lgcf"][2]
    # the asymmetric lead: the RMS grows with the lead fraction c, from lgcf's own (c = 0) up
    leads = [(float(c), float(rms)) for c, _, rms in re.findall(rf"c = {NUM}: {NUM} / {NUM}", out)]
    rms = [oracle["drive", "lgcf"][1]] + [r for _, r in sorted(leads)]
    assert len(leads) >= 1 and rms == sorted(rms) and len(set(rms)) == len(rms)
    bound = re.findall(rf"^\s+(crane|trolley)\s+(paper|drive)\s+{NUM}\s+{NUM}\s+{NUM}\s+{NUM}\s+{NUM}\s+{NUM}$",
                       out, re.M)
    assert {(a, lim) for a, lim, *_ in bound} == {(a, lim) for a in ("crane", "trolley") for lim in ("paper", "drive")}
    for axis in ("crane", "trolley"):
        margin = {lim: float(m) for a, lim, m, *_ in bound if a == axis}
        assert margin["drive"] < margin["paper"]  # the drives give less acceleration than the paper's limit
        for lim in ("paper", "drive"):
            rows = sorted((float(s), float(err)) for a, li, _, s, _, _, _, err in bound if (a, li) == (axis, lim))
            assert [e for _, e in rows] == sorted(e for _, e in rows)  # less vision noise, no larger error


@pytest.mark.slow
def test_mismatch_study_rows(tmp_path):
    """Path 3, LQI at drive fidelity: the matched row and a plant 20 % heavier than the controllers' nominal;
    the heavier plant tracks differently, and the change column is the ratio of the printed max dP."""
    rows = re.findall(rf"^\s*3\s+lqi\s+(nominal|mass\+20)\s+{NUM}\s+{NUM}\s+([+-]\d+\.\d)%\s+(\d+)$",
                      run_example("mismatch_study.py", tmp_path), re.M)
    table = {case: (float(mx), float(rms), float(change), int(v)) for case, mx, rms, change, v in rows}
    assert sorted(table) == ["mass+20", "nominal"]
    (mx0, rms0, change0, _), (mx1, rms1, change1, _) = table["nominal"], table["mass+20"]
    assert change0 == 0.0 and 0 < rms0 <= mx0 and 0 < rms1 <= mx1
    assert mx1 != mx0 and change1 == pytest.approx(100 * (mx1 / mx0 - 1), abs=0.15)


@pytest.mark.slow
def test_tracking_study_sensor_row(tmp_path):
    """With telemetry beside the vision the preview MPC tracks to centimetres; the ratio is max over floor."""
    script = next(p for p in EXAMPLES if p.name == "tracking_study.py")
    out = subprocess.run([sys.executable, str(script), "--seeds", "1", "--paths", "3", "--workers", "1",
                          "--sensors", "vision,telemetry"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    (row,) = re.findall(rf"^\s*vision,telemetry\s+3 \|\s+{NUM}\s+{NUM}\s+{NUM}\s+{NUM}\s+(\d+)\s+(\d+)$",
                        out.stdout, re.M)
    mx, rms, floor, ratio = map(float, row[:4])
    assert 0 < rms <= mx < 0.05 and row[4] == row[5] == "0"
    assert 0 < floor and ratio == pytest.approx(mx / floor, abs=0.01)
