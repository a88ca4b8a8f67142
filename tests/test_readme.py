"""The README's Quick start has exactly two commands and CI runs the second one verbatim."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def quick_start_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", section, re.S)


def test_two_commands_and_ci_runs_the_test_command():
    commands = quick_start_commands()
    assert len(commands) == 2 and all("\n" not in c for c in commands)
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert commands[1] in ci
    assert "pytest" in commands[1] and "lgcf" in commands[0]


def test_every_python_name_the_readme_gives_exists():
    """Dotted names (``lgcf.studies.sweep.run_sweep``) and the snippet's imports resolve to real objects."""
    import importlib

    text = (ROOT / "README.md").read_text()
    names = set(re.findall(r"\blgcf(?:\.[A-Za-z_]+)+", text))
    for line in re.findall(r"^from (lgcf[\w.]*) import (.+)$", text, re.M):
        names.update(f"{line[0]}.{n.strip()}" for n in line[1].split(","))
    assert "lgcf.studies.reproduce.reproduce" in names and "lgcf.sim.api.simulate" in names
    for name in sorted(names):
        parts = name.split(".")
        for i in range(len(parts), 0, -1):  # the longest importable prefix, then attributes
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ModuleNotFoundError:
                continue
            for attr in parts[i:]:
                assert hasattr(obj, attr), name
                obj = getattr(obj, attr)
            break
