"""Run records: their text and content digest, and the checks a record passes before a resumed study reuses
it (:func:`verified_record`: a regular file within the input limit, the size and SHA-256 the manifest lists,
whole JSON of this format with its content digest, the record of this very job, the schema of
:func:`check_record`)."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import LgcfError
from ..events import read_events
from ..fileio import MANIFEST, decode_text, json_ready, json_text, parse_json, read_bytes, read_json

if TYPE_CHECKING:
    from .runner import Job

RUN_FORMAT_VERSION = 2  # 2: the job digest and the record's content digest


def digest(obj) -> str:
    """The SHA-256 (hex) of ``obj``'s JSON text with sorted keys: a name of its content."""
    return hashlib.sha256(json_text(obj, indent=None, sort_keys=True).encode()).hexdigest()


def record_text(record: dict) -> str:
    """The text of a run file (keys in the order written, so a record read back equals the one written)."""
    return json_text(record, indent=1) + "\n"


def read_versioned(file: Path, what: str, label: str, version: int) -> dict:
    """A JSON object written by lgcf with ``format_version`` == ``version`` (a regular file within the input
    limit); else one LgcfError line."""
    try:
        data = read_json(file, regular=True)
    except LgcfError as exc:
        raise LgcfError(f"{file}: not an lgcf {what} ({str(exc).removeprefix(f'{file}: ')})") from None
    return _versioned(data, file, label, version)


def _versioned(data, file: Path, label: str, version: int) -> dict:
    if not isinstance(data, dict) or data.get("format_version") != version:
        found = data.get("format_version") if isinstance(data, dict) else None
        raise LgcfError(f"{file}: {label} format_version = {found!r}, this lgcf reads {version}")
    return data


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


# the only metrics that are text (a list's items: its name), every other leaf is a number or null
TEXT_METRICS = ("bridge.model", "bridge.sync", "ignored_parameters")
FIGURES = ("max_error_m", "rms_error_m", "eps_h", "eps_v", "constraint_violations")  # every run's, number or null


def _check_values(value, where: str) -> None:
    """Every leaf of ``value`` (dicts and lists) a number or null, or text at :data:`TEXT_METRICS`."""
    stack = [(value, where)]
    while stack:
        node, at = stack.pop()
        if isinstance(node, dict):
            stack.extend((v, f"{at}.{k}") for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{at}[{i}]") for i, v in enumerate(node))
        elif not (node is None or _is_number(node) or (isinstance(node, str) and re.sub(
                r"\[\d+\]$", "", at.removeprefix("metrics.")) in TEXT_METRICS)):
            raise LgcfError(f"{at} = {_short(node, 40)}: must be a number or null")


def check_record(record: dict) -> None:
    """The schema of a run record (one LgcfError line naming the field): ``status`` ok or error; an error's
    ``error`` text; a simulation's ``metrics`` (a table with the figures of :data:`FIGURES` as numbers or
    null, ``events`` as event records, every other value a number or null, in tables and lists); kept
    ``signals`` as lists of numbers or null."""
    status = record.get("status")
    if status not in ("ok", "error"):
        raise LgcfError(f"status = {_short(status, 40)}: must be ok or error")
    if status == "error":
        if not isinstance(record.get("error"), str):
            raise LgcfError(f"error = {_short(record.get('error'), 40)}: must be the error's text")
        return
    if "metrics" in record:
        metrics = record["metrics"]
        if not isinstance(metrics, dict) or not isinstance(metrics.get("events"), list):
            raise LgcfError("metrics: must be a table with the run's events")
        for key in FIGURES:
            if key not in metrics:
                raise LgcfError(f"metrics.{key}: missing")
        read_events(metrics["events"])
        _check_values({k: v for k, v in metrics.items() if k != "events"}, "metrics")
    if "signals" in record:
        signals = record["signals"]
        if not isinstance(signals, dict) or not all(isinstance(v, list) for v in signals.values()):
            raise LgcfError("signals: must be a table of lists")
        _check_values(signals, "signals")


def verified_record(file: Path, job: Job, listed: dict | None) -> dict:
    """The record in run file ``file`` if it answers ``job`` (module docstring: a regular file within the
    input limit, the size and SHA-256 of ``listed``, the manifest's entry if there is one, JSON of this format
    with its content digest, the job's digest and identity, :func:`check_record`); else one LgcfError line
    saying why."""
    data = read_bytes(file, regular=True)
    if listed is not None and (listed.get("size") != len(data)
                               or listed.get("sha256") != hashlib.sha256(data).hexdigest()):
        raise LgcfError(f"{file}: differs from the size and SHA-256 in {MANIFEST}")
    record = _versioned(parse_json(decode_text(data, str(file)), str(file)), file, "run", RUN_FORMAT_VERSION)
    content = {k: v for k, v in record.items() if k != "digest"}
    if record.get("digest") != digest(content):
        raise LgcfError(f"{file}: differs from the content digest written with it")
    if record.get("job") != job.digest():
        raise LgcfError(f"{file}: the record of another job (not this study's, or another lgcf version)")
    for key, value in json_ready(job.identity).items():
        if record.get(key) != value:
            raise LgcfError(f"{file}: {key} = {_short(record.get(key))} is not this job's ({_short(value)})")
    try:
        check_record(record)
    except LgcfError as exc:
        raise LgcfError(f"{file}: {exc}") from None
    return record


def listed_files(out: Path) -> dict:
    """{name: entry} of the files the manifest in ``out`` lists ({} without a readable one: its digests are
    then not used, and every record still has its own)."""
    try:
        manifest = read_json(out / MANIFEST, regular=True)
        return {e["name"]: e for e in manifest["files"] if isinstance(e, dict) and isinstance(e.get("name"), str)}
    except (LgcfError, KeyError, TypeError):
        return {}


def _short(value, n: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= n else text[:n] + "..."
