"""Golden runs: ``simulate()`` reproduces the stored metrics, events and traces of ``tests/golden/`` to 1e-9
relative, and the default explicit laws keep their region counts and tree depths."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parent / "golden"
_spec = importlib.util.spec_from_file_location("golden_regenerate", GOLDEN / "regenerate.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)

RTOL, ATOL = 1e-9, 1e-12
FILES = sorted((GOLDEN / "runs").glob("*.json"))
HOW = f"If the change is intended, regenerate the golden files with `{gen.COMMAND}` and commit them with it."


def is_number(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def worst_deviation(ref: list, new: list):
    """(index, |new - ref|, relative) of the largest deviation beyond tolerance, or None; None is NaN."""
    worst = None
    for i, (a, b) in enumerate(zip(ref, new, strict=True)):
        if a is None or b is None:
            if (a is None) != (b is None):
                return i, math.inf, math.inf
            continue
        dev = abs(b - a)
        scale = max(abs(a), abs(b))
        if dev > max(RTOL * scale, ATOL) and (worst is None or dev > worst[1]):
            worst = (i, dev, dev / scale)
    return worst


def differences(ref, new, where: str = "") -> list[str]:
    """What differs between the stored record ``ref`` and the rerun ``new``, one line per key or signal."""
    if isinstance(ref, dict) and isinstance(new, dict):
        out = [f"{where or 'record'}: key {k!r} {'added' if k in new else 'removed'}" for k in sorted(set(ref) ^ set(new))]
        for k in sorted(set(ref) & set(new)):
            out += differences(ref[k], new[k], f"{where}.{k}" if where else k)
        return out
    if isinstance(ref, list) and isinstance(new, list):
        if where.endswith("events"):
            inner = [] if len(ref) == len(new) else ["length"]
            for i, (a, b) in enumerate(zip(ref, new, strict=False)):
                inner += differences(a, b, f"{where}[{i}]")
            return [f"{where}: event list changed: {ref} -> {new}"] if inner else []
        if len(ref) != len(new):
            return [f"{where}: {len(ref)} values -> {len(new)}"]
        if all(map(is_number, ref + new)):
            worst = worst_deviation(ref, new)
            if worst is None:
                return []
            i, dev, rel = worst
            return [f"{where}: largest deviation {dev:.3g} (relative {rel:.3g}) at point {i}: {ref[i]!r} -> {new[i]!r}"]
        out = []
        for i, (a, b) in enumerate(zip(ref, new, strict=True)):
            out += differences(a, b, f"{where}[{i}]")
        return out
    if is_number(ref) and is_number(new) and ref is not None and new is not None:
        worst = worst_deviation([ref], [new])
        return [] if worst is None else [f"{where}: {ref!r} -> {new!r} (deviation {worst[1]:.3g}, relative {worst[2]:.3g})"]
    return [] if ref == new and type(ref) is type(new) else [f"{where}: {ref!r} -> {new!r}"]


def rerun(record: dict) -> dict:
    """The record of a fresh run of what ``record`` describes, as JSON data (what the stored file holds)."""
    return json.loads(json.dumps(gen.rerun(record), allow_nan=False))


@pytest.mark.parametrize("file", FILES, ids=lambda f: f.stem)
def test_golden_run_is_unchanged(file):
    record = json.loads(file.read_text())
    diff = differences(record, rerun(record))
    assert not diff, f"golden run {file.stem!r} changed (stored -> now):\n  " + "\n  ".join(diff) + "\n" + HOW


def test_golden_files_are_the_regenerated_cases():
    """Each case of regenerate.py has its file, with the same description (and no file is left over)."""
    assert len(FILES) >= 6
    assert {f.stem for f in FILES} == set(gen.CASES) | set(gen.DRIVE_CASES), HOW
    for f in FILES:
        record = json.loads(f.read_text())
        if f.stem in gen.DRIVE_CASES:
            assert record["drive"] == gen.DRIVE_CASES[f.stem], f"{f.stem}: description changed. {HOW}"
        else:
            assert record["run"] == gen.CASES[f.stem], f"{f.stem}: description changed. {HOW}"
        assert len(record["signals"]["t_s"]) == len(record["indices"]) == min(gen.POINTS, record["n_samples"])
    cases = gen.CASES.values()
    assert {c["fidelity"] for c in cases} == {"kinematic", "drive"}
    assert {"pi", "lqi", "mpc", "empc", "mpc-preview", "empc-preview"} <= {c["controller"] for c in cases}
    assert any(c["faults"] for c in cases)
    assert {c.get("params", {}).get("bridge.sync") for c in cases} >= {"independent", "master-slave", "cross-coupled"}
    fused = {tuple(c.get("sensors", ("vision",))) for c in cases}
    assert {("vision", "cable-angle"), ("vision", "telemetry"), ("vision", "cable-angle", "telemetry")} <= fused
    assert {gen.DRIVE_CASES[n][gen.DRIVE_CASES[n].index("--pwm") + 1] for n in gen.DRIVE_CASES} == {"switching"}


def test_explicit_law_sizes_are_unchanged():
    stored = json.loads((GOLDEN / "laws.json").read_text())["laws"]
    diff = differences(stored, gen.law_sizes(), "laws")
    assert not diff, "explicit law sizes changed (stored -> now):\n  " + "\n  ".join(diff) + "\n" + HOW


def test_the_comparison_sees_every_kind_of_change():
    """Within 1e-9 relative passes; a larger change, a changed NaN, key or event fails and is named."""
    ref = {"metrics": {"max_error_m": 0.5, "small": 1e-14, "events": [{"t_s": 6.0, "event": "fault"}]},
           "signals": {"x": [1.0, 2.0, None, 0.0]}}
    same = json.loads(json.dumps(ref))
    same["metrics"]["max_error_m"] *= 1 + 5e-10
    same["metrics"]["small"] = 5e-13
    same["signals"]["x"][1] += 1e-9
    assert differences(ref, same) == []

    def changed(edit):
        new = json.loads(json.dumps(ref))
        edit(new)
        return differences(ref, new)

    assert changed(lambda r: r["signals"]["x"].__setitem__(1, 2.0 + 1e-8)) == [
        "signals.x: largest deviation 1e-08 (relative 5e-09) at point 1: 2.0 -> 2.00000001"]
    assert "signals.x" in changed(lambda r: r["signals"]["x"].__setitem__(2, 0.0))[0]
    assert "signals.x" in changed(lambda r: r["signals"]["x"].__setitem__(3, 1e-11))[0]
    assert changed(lambda r: r["signals"].__setitem__("y", [0.0])) == ["signals: key 'y' added"]
    assert changed(lambda r: r["metrics"].pop("small")) == ["metrics: key 'small' removed"]
    for edit in (lambda r: r["metrics"]["events"].append({"t_s": 7.0, "event": "trip"}),
                 lambda r: r["metrics"]["events"][0].__setitem__("event", "trip"),
                 lambda r: r["metrics"]["events"][0].__setitem__("t_s", 6.1)):
        (line,) = changed(edit)
        assert line.startswith("metrics.events: event list changed")


def readme_rows() -> dict[str, list[str]]:
    """tests/golden/README.md's table: run name -> its other cells (path, controller, fidelity, seed, ...)."""
    lines = (GOLDEN / "README.md").read_text().splitlines()
    return {line.split("`")[1]: [c.strip() for c in line.strip().strip("|").split("|")[1:]]
            for line in lines if line.startswith("| `")}


def test_the_readme_lists_every_golden_run():
    """tests/golden/README.md's table has one row per case, and no row for a case that is gone; every case
    has its file in runs/ and every file there is a case."""
    assert set(readme_rows()) == set(gen.CASES) | set(gen.DRIVE_CASES)
    assert {f.stem for f in FILES} == set(gen.CASES) | set(gen.DRIVE_CASES)


def test_the_readme_describes_each_golden_run_as_it_is():
    """Each row of tests/golden/README.md names its case's path, controller, fidelity and seed; the text its
    command, the samples per signal and the tolerances as the check uses them."""
    rows = readme_rows()
    for name, case in gen.CASES.items():
        path, controller, fidelity, seed = rows[name][:4]
        assert (path, controller.split()[0], fidelity, int(seed)) == (
            str(case["path"]), case["controller"], case["fidelity"], case["seed"]), name
    for name, args in gen.DRIVE_CASES.items():
        assert (rows[name][2], int(rows[name][3])) == ("drive only", int(args[args.index("--seed") + 1])), name
    text = " ".join((GOLDEN / "README.md").read_text().split())
    assert f".venv/bin/{gen.COMMAND}" in text
    assert text.count(f"{gen.POINTS} evenly spaced samples") == 2
    def printed(x):
        return f"{x:.0e}".replace("e-0", "e-")
    assert f"beyond {printed(RTOL)} relative ({printed(ATOL)} absolute near zero)" in text
