"""Results container: signals, metadata and metrics of one run; saved as a versioned ``.npz`` (open format:
a zip of ``.npy`` arrays plus a JSON string ``meta``), loadable with :func:`load_result`, exportable to CSV.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fileio import atomic_write

FORMAT_VERSION = 1
# a signal's unit from the suffix of its name (SI units in the names), longest suffix first; others are
# dimensionless ("1": flags, counts)
UNIT_SUFFIXES = (("_mps2", "m/s^2"), ("_radps", "rad/s"), ("_mps", "m/s"), ("_rpm", "rpm"), ("_rad", "rad"),
                 ("_nm", "N m"), ("_s", "s"), ("_m", "m"), ("_a", "A"), ("_v", "V"), ("_n", "N"), ("_w", "W"),
                 ("_j", "J"))


def signal_unit(name: str) -> str:
    """The unit of the signal ``name`` from its suffix (``crane_speed_mps`` -> ``m/s``), "1" if it has none."""
    return next((unit for suffix, unit in UNIT_SUFFIXES if name.endswith(suffix)), "1")


@dataclass
class SimulationResult:
    """One simulated run. ``signals`` are 1-D arrays on the time base ``signals['t_s']`` (SI units in the
    names); ``meta`` holds path, controller, fidelity, seed, parameters and versions; ``metrics`` the summary;
    ``packet_log`` the controller unit's inputs as a packet log (:mod:`lgcf.controller.packets`; '' unless asked
    for, never saved in the run file)."""

    signals: dict[str, np.ndarray]
    meta: dict
    metrics: dict = field(default_factory=dict)
    packet_log: str = ""

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``path`` (.npz) atomically."""
        # Not lgcf.fileio.json_text: inside the .npz a NaN metric stays NaN, so load_result gives it back as is.
        payload = {"format_version": FORMAT_VERSION, "meta": self.meta, "metrics": self.metrics}
        arrays = {f"signal__{k}": np.asarray(v) for k, v in self.signals.items()}

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(json.dumps(payload)), **arrays)

        return atomic_write(Path(path), write)

    def to_csv(self, path: str | os.PathLike, names=None, units: bool = False) -> Path:
        """The signals ``names`` (default all) as columns of a CSV file, atomically: the header their names, with
        ``units`` each followed by its unit (``t_s [s]``, :func:`signal_unit`); each value the shortest text
        that reads back exactly."""
        names = list(self.signals) if names is None else list(names)
        table = np.column_stack([np.asarray(self.signals[n], dtype=float) for n in names])
        header = ",".join(f"{n} [{signal_unit(n)}]" if units else n for n in names)

        def write(tmp):
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(header + "\n")
                fh.writelines(",".join(map(repr, row)) + "\n" for row in table.tolist())

        return atomic_write(Path(path), write)


def load_result(path: str | os.PathLike) -> SimulationResult:
    """Read a file written by :meth:`SimulationResult.save`; a wrong or corrupt file raises LgcfError."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            payload = json.loads(str(data["meta"]))
            signals = {k[len("signal__"):]: data[k] for k in data.files if k.startswith("signal__")}
    except FileNotFoundError:
        raise LgcfError(f"{p}: no such file") from None
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise LgcfError(f"{p}: not an lgcf results file ({exc})") from None
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise LgcfError(f"{p}: results format_version = {version!r}, this lgcf reads {FORMAT_VERSION}")
    return SimulationResult(signals, payload["meta"], payload.get("metrics", {}))
