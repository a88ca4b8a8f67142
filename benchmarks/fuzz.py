"""The long fuzz of the command line: random cases of every input class of ``tests/fuzzing.py`` (options,
parameter files, design specs, path CSVs, resume state, the law cache, fault specs, the rover sensors' and
the bridge's parameters), each through the installed ``lgcf`` console script in its own process with a time
limit, for ``--minutes`` minutes; prints the cases and failures per class and each failure with the seed
that repeats it (``--repeat SEED``). A failing case's folder is kept under ``--keep``.

    nice -n 15 .venv/bin/python benchmarks/fuzz.py --minutes 30 [--seed S] [--timeout 120] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fuzzing import CLASSES, Templates, make_case, run_case  # noqa: E402


def copy_regular(source: str, target: str) -> None:
    """Copy a regular file (a FIFO or a device left by a case is not opened)."""
    if Path(source).is_file():
        shutil.copy2(source, target)


def case_seed(base: str, index: int) -> str:
    return f"{base}-{index}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="how long to fuzz (default 30)")
    parser.add_argument("--seed", default=str(int(time.time())), help="base seed of the cases (default: the time)")
    parser.add_argument("--timeout", type=float, default=120.0, help="time limit of one case, s (default 120)")
    parser.add_argument("--classes", default=",".join(CLASSES), help="comma-separated input classes (default all)")
    parser.add_argument("--repeat", metavar="SEED", help="run the one case of this seed (CLASS:SEED) and say why")
    parser.add_argument("--keep", default="fuzz-failures", help="folder for the failing cases (default fuzz-failures)")
    parser.add_argument("--json", action="store_true", help="print the counts as JSON")
    args = parser.parse_args()
    classes = [c for c in args.classes.split(",") if c]
    with tempfile.TemporaryDirectory(prefix="lgcf-fuzz-") as tmp:
        root = Path(tmp)
        templates = Templates(root)
        os.environ["LGCF_CACHE_DIR"] = str(root / "cache")  # never the user's law cache
        if args.repeat:
            cls, _, seed = args.repeat.partition(":")
            case = make_case(cls, random.Random(seed), root, False, templates)
            problems = run_case(case, args.timeout)
            print(json.dumps({"class": cls, "seed": seed, "argv": case.argv, "input": case.label,
                              "problems": problems}, indent=1))
            return 1 if problems else 0
        counts = {c: {"cases": 0, "failures": 0} for c in classes}
        failures = []
        end = time.monotonic() + 60 * args.minutes
        index = 0
        while time.monotonic() < end:
            cls = classes[index % len(classes)]
            seed = case_seed(args.seed, index)
            index += 1
            try:
                case = make_case(cls, random.Random(seed), root, False, templates)
                problems = run_case(case, args.timeout)
            except Exception as exc:  # noqa: BLE001 - the harness's own fault, reported with its seed
                print(f"HARNESS {cls}:{seed}: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
                counts[cls]["harness_errors"] = counts[cls].get("harness_errors", 0) + 1
                continue
            counts[cls]["cases"] += 1
            outcome = {0: "succeeded", 2: "refused", 4: "succeeded"}.get(case.status, "other")
            counts[cls][outcome] = counts[cls].get(outcome, 0) + 1
            if problems:
                counts[cls]["failures"] += 1
                keep = Path(args.keep) / f"{cls}-{seed}"
                shutil.copytree(case.folder, keep, symlinks=True, dirs_exist_ok=True, copy_function=copy_regular)
                failures.append({"class": cls, "seed": f"{cls}:{seed}", "argv": case.argv, "input": case.label,
                                 "problems": problems})
                print(f"FAIL {cls}:{seed}: {case.label[:200]!r}: {problems}", file=sys.stderr, flush=True)
            shutil.rmtree(case.folder, ignore_errors=True)
    total = {"cases": sum(c["cases"] for c in counts.values()), "failures": len(failures),
             "classes": len(classes), "minutes": args.minutes, "seed": args.seed}
    if args.json:
        print(json.dumps({**total, "by_class": counts, "failed": failures}, indent=1))
    else:
        print(f"{total['cases']} cases of {total['classes']} classes in {args.minutes:g} min (seed {args.seed}): "
              f"{total['failures']} failures")
        for cls, c in counts.items():
            print(f"  {cls:22s} {c['cases']:5d} cases ({c.get('succeeded', 0)} succeeded, {c.get('refused', 0)} "
                  f"refused), {c['failures']} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
