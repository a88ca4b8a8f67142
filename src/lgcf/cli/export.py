"""``lgcf export``: a run file's time series as CSV or MATLAB (.mat) files, to read without Python.

CSV: one column a signal, the header ``name [unit]`` (``t_s [s],crane_position_m [m],...``), every value as
the shortest text that reads back exactly. MAT (``scipy.io.savemat``, version 5): one variable a signal, a
struct ``units`` (the unit of each) and ``meta`` (the run's metadata and metrics as JSON text). Parquet is
not offered: it needs pyarrow, which lgcf does not depend on. The file is written atomically; nothing is
written on an error.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import LgcfError
from .common import output_file

FORMATS = ("csv", "mat")
NOT_OFFERED = {"parquet": "it needs pyarrow, which lgcf does not depend on; the CSV reads into any tool"}


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="write a run file's time series as CSV or MAT, with their units")
    p.add_argument("run", metavar="RUN.npz", help="a run file of lgcf simulate (or SimulationResult.save)")
    p.add_argument("--format", default="csv", metavar="{csv,mat}",
                   help="csv (header 'name [unit]') or mat (MATLAB, with a 'units' struct); default csv")
    p.add_argument("--signals", nargs="+", metavar="NAME",
                   help="only these signals (t_s always comes first); default every signal")
    p.add_argument("--out", metavar="FILE", help="the file to write (default: RUN with the format's suffix)")
    p.set_defaults(func=run)


def chosen_signals(signals: dict, names, run: Path) -> list[str]:
    """t_s and ``names`` (default every signal) in order, each a signal of the run, else a one-line error."""
    if not names:
        return list(signals)
    for name in names:
        if name not in signals:
            raise LgcfError(f"--signals {name!r}: not a signal of {run} (allowed: {', '.join(signals)})")
    return ["t_s", *dict.fromkeys(n for n in names if n != "t_s")]


def write_mat(path: Path, result, names: list[str]) -> None:
    """``names`` of the run as MATLAB variables with a ``units`` struct and the ``meta`` JSON text, atomically."""
    import numpy as np
    from scipy.io import savemat

    from ..fileio import atomic_write, json_text
    from ..sim.results import signal_unit

    data = {n: np.asarray(result.signals[n], dtype=float) for n in names}
    data["units"] = {n: signal_unit(n) for n in names}
    data["meta"] = json_text({"meta": result.meta, "metrics": result.metrics}, indent=None)

    def write(tmp):
        with open(tmp, "wb") as fh:
            savemat(fh, data, long_field_names=True, do_compression=True, oned_as="column")

    atomic_write(path, write)


def run(args) -> int:
    from ..sim.results import load_result

    fmt = args.format.lower()
    if fmt in NOT_OFFERED:
        raise LgcfError(f"--format = {args.format!r}: not offered ({NOT_OFFERED[fmt]}), must be one of "
                        f"{', '.join(FORMATS)}")
    if fmt not in FORMATS:
        raise LgcfError(f"--format = {args.format!r}: must be one of {', '.join(FORMATS)}")
    run_file = Path(args.run)
    out = output_file(args.out if args.out else run_file.with_suffix(f".{fmt}"))
    result = load_result(run_file)
    names = chosen_signals(result.signals, args.signals, run_file)
    if fmt == "csv":
        result.to_csv(out, names, units=True)
    else:
        write_mat(out, result, names)
    print(f"wrote {out} ({len(names)} signals, {len(result.signals['t_s'])} samples)")
    return 0
