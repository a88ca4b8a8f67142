"""Packets as the controller unit receives them, and the packet log: a run's inputs to the unit, in order.

A packet is a row of :mod:`.intake`'s PK_* columns: its time of arrival (s), its stream (:data:`STREAMS`), its
sampling time (s) and its values (a vision frame: the rover's X and Y in m, NaN where the frame has none).

The packet log (``lgcf simulate --log-packets``, ``lgcf replay``) is a CSV file of format :data:`LOG_FORMAT`:
comment lines ``# key = value`` (the log's format, the controller, the estimator and its sensors, the nominal
parameters as JSON), then the header ``arrival_s,stream,sample_s,value_0,...,value_5`` and one row per input,
in the order the unit took them: a ``start`` row (the rover's start X, Y and the axes' start positions, m), then
per position step the packets that arrived by then and one ``axes`` row, arrival and sampling time t_k, values
the axes' readings (:data:`lgcf.controller.unit.INPUTS`; a rigid crane's skew NaN). Numbers are written as
the shortest text that reads back exactly, so a log read back gives the same bits, and :func:`replay_log`
gives the commands of the run that wrote it, bit for bit.
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

from ..errors import LgcfError
from ..estimation.registry import ESTIMATORS
from ..params import FacilityParams
from .intake import PK_ARRIVAL, PK_N, PK_SAMPLE, PK_STREAM, PK_VALUES, STREAM_VISION, arrived
from .unit import ControllerUnit

STREAMS = ("vision",)  # packet streams by index (PK_STREAM)
LOG_FORMAT = 1
LOG_VALUES = 6
LOG_COLUMNS = ("arrival_s", "stream", "sample_s", *(f"value_{i}" for i in range(LOG_VALUES)))
START, AXES_ROW = "start", "axes"


def vision_packets(vision) -> np.ndarray:
    """The frames of a :class:`lgcf.sensors.vision.VisionStream` as packets, sorted by arrival: frame j
    arrives ``delay_samples`` periods after it is taken; a frame without any value is never sent."""
    sent = np.isfinite(vision.x_m) | np.isfinite(vision.y_m)
    t = np.asarray(vision.t_s, dtype=float)[sent]
    rows = np.column_stack([t + vision.delay_samples * vision.period_s, np.full(len(t), STREAM_VISION), t,
                            np.asarray(vision.x_m)[sent], np.asarray(vision.y_m)[sent]])
    return rows[np.argsort(rows[:, PK_ARRIVAL], kind="stable")]


def _number(x: float) -> str:
    return repr(float(x))


def log_text(header: dict, start: tuple, packets: np.ndarray, inputs: np.ndarray, Ts: float) -> str:
    """The packet log of a run: ``header`` (comment lines), the ``start`` row, the ``packets`` delivered by
    each step and the axes' readings ``inputs`` (n_steps, 6) of each step."""
    lines = [f"# lgcf packet log, format = {LOG_FORMAT}"]
    lines += [f"# {key} = {json.dumps(value, sort_keys=True)}" for key, value in header.items()]
    lines.append(",".join(LOG_COLUMNS))
    lines.append(",".join(["0", START, "0", *map(_number, start), *[""] * (LOG_VALUES - len(start))]))
    bounds = np.concatenate([[0], arrived(packets, np.arange(len(inputs)) * Ts, Ts)])
    for k, row in enumerate(inputs):
        for p in range(bounds[k], bounds[k + 1]):
            values = packets[p, PK_VALUES:]
            lines.append(",".join([_number(packets[p, PK_ARRIVAL]), STREAMS[int(packets[p, PK_STREAM])],
                                   _number(packets[p, PK_SAMPLE]), *map(_number, values),
                                   *[""] * (LOG_VALUES - len(values))]))
        t = _number(k * Ts)
        lines.append(",".join([t, AXES_ROW, t, *map(_number, row)]))
    return "\n".join(lines) + "\n"


def read_log(text: str, where: str):
    """(header dict, start tuple, steps) of a packet log's ``text`` (``where`` names it in errors): steps a list
    of (packets (n, 5) delivered then, the axes' readings (6,)), in order."""
    header, rows = {}, []
    lines = text.splitlines()
    if not lines or not lines[0].startswith("# lgcf packet log"):
        raise LgcfError(f"{where}: not an lgcf packet log (its first line must be '# lgcf packet log, format = "
                        f"{LOG_FORMAT}')")
    for n, line in enumerate(lines, 1):
        if line.startswith("#"):
            key, _, value = line[1:].partition("=")
            try:
                header[key.strip().removeprefix("lgcf packet log, ")] = json.loads(value)
            except json.JSONDecodeError:
                raise LgcfError(f"{where} line {n}: header value {value.strip()!r} is not JSON") from None
            continue
        if line == ",".join(LOG_COLUMNS) or not line.strip():
            continue
        rows.append((n, line.split(",")))
    if header.get("format") != LOG_FORMAT:
        raise LgcfError(f"{where}: format = {header.get('format')!r}, must be {LOG_FORMAT}")
    if not rows or rows[0][1][1] != START:
        raise LgcfError(f"{where}: the first row must be the '{START}' row")
    start = tuple(_numbers(rows[0], where)[:4])
    steps, pending = [], []
    for n, cells in rows[1:]:
        values = _numbers((n, cells), where)
        if cells[1] == AXES_ROW:
            steps.append((np.array(pending).reshape(-1, PK_N), values))
            pending = []
        elif cells[1] in STREAMS:
            pending.append([float(cells[0]), float(STREAMS.index(cells[1])), float(cells[2]), *values[:2]])
        else:
            raise LgcfError(f"{where} line {n}: stream {cells[1]!r}, must be one of {', '.join((*STREAMS, AXES_ROW))}")
    return header, start, steps


def _numbers(row, where: str) -> np.ndarray:
    n, cells = row
    if len(cells) != len(LOG_COLUMNS):
        raise LgcfError(f"{where} line {n}: {len(cells)} columns, must be {len(LOG_COLUMNS)} ({','.join(LOG_COLUMNS)})")
    try:
        float(cells[0]), float(cells[2])
        return np.array([float(c) if c else np.nan for c in cells[3:]])
    except ValueError:
        raise LgcfError(f"{where} line {n}: a time or value is not a number") from None


class Replay(NamedTuple):
    """The unit's outputs over a replayed log: per step its instant (s), speed commands (n, 2) (m/s), reference
    positions (n, 2) (m) and supervisor mode (n,); its events and the vision frames it rejected."""

    t_s: np.ndarray
    commands_mps: np.ndarray
    reference_m: np.ndarray
    mode: np.ndarray
    events: list
    frames_rejected: int


def log_header(params: FacilityParams, controller: str, estimator: str) -> dict:
    """The header of a run's packet log: what the unit is built from."""
    return {"controller": controller, "estimator": estimator, "params": params.to_dict()}


def replay_log(text: str, where: str) -> Replay:
    """Feed a packet log (:func:`log_text`) through a controller unit built from its header."""
    header, start, steps = read_log(text, where)
    for key in ("controller", "estimator", "params"):
        if key not in header:
            raise LgcfError(f"{where}: its header has no '{key}' line")
    replayable = [name for name in ESTIMATORS if name != "table"]  # a table's rows are not in a log
    if header["estimator"] not in replayable:
        raise LgcfError(f"{where}: estimator = {header['estimator']!r}, must be one of {', '.join(replayable)}")
    params = FacilityParams.from_dict(header["params"])
    unit = ControllerUnit(params, header["controller"], start[:2], start[2:4], header["estimator"])
    n = len(steps)
    packets = np.concatenate([np.zeros((0, PK_N)), *(p for p, _ in steps)])
    delivered = np.concatenate([[0], np.cumsum([len(p) for p, _ in steps])])
    inputs = np.array([row for _, row in steps]).reshape(n, LOG_VALUES)
    commands, reference, mode = unit.run(packets, delivered, inputs)
    return Replay(np.arange(n) * unit.Ts, commands, reference, mode, sorted(unit.events(), key=lambda e: e.t_s),
                  unit.frames_rejected())
