"""File I/O shared by every reader and writer: atomic writes (a file appears whole or not at all), text,
TOML, CSV tables of numbers, and JSON without NaN (NaN and inf are written as null)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import LgcfError


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix or ".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the mode open() would
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_text(path: str | os.PathLike, what: str = "") -> str:
    """The text of a UTF-8 file; a missing, unreadable or undecodable file raises one LgcfError line
    naming ``what`` (e.g. "--input") and the path."""
    where = f"{what} {path}".strip()
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LgcfError(f"{where}: no such file") from None
    except IsADirectoryError:
        raise LgcfError(f"{where}: cannot read (a folder, not a file)") from None
    except OSError as exc:
        raise LgcfError(f"{where}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise LgcfError(f"{where}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None


def read_toml(path: str | os.PathLike, what: str = "") -> dict:
    """A TOML file as a dict (:func:`read_text`'s errors, and invalid TOML as one LgcfError line)."""
    import tomllib

    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise LgcfError(f"{f'{what} {path}'.strip()}: not valid TOML ({exc})") from None


def read_csv_table(path: str | os.PathLike, what: str, columns: tuple[str, ...],
                   header_required: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The rows of a CSV file of finite numbers in ``columns`` and their 1-based line numbers.

    Line 1 is the header naming ``columns`` (case and spaces ignored); without ``header_required`` it may
    also be left out (a line 1 that is not all numbers is taken as the header). Blank lines and lines
    starting with ``#`` are skipped. Errors are one LgcfError line naming ``what``, the file, the line and
    the column.
    """
    where = f"{what} {path}".strip()
    names = ",".join(columns)
    rows = list(csv.reader(io.StringIO(read_text(path, what))))
    first = [c.strip().lower() for c in rows[0]] if rows else None
    if first == [c.lower() for c in columns]:
        rows, start = rows[1:], 2
    elif header_required:
        got = ",".join(rows[0]) if rows else ""
        raise LgcfError(f"{where}: line 1 must be the header {names!r}, got {got!r}")
    elif rows and not all(_is_number_text(c) for c in rows[0]):
        rows, start = rows[1:], 2  # a header with other names
    else:
        start = 1
    data, lines = [], []
    for line, row in enumerate(rows, start=start):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if len(row) != len(columns):
            raise LgcfError(f"{where}: line {line} has {len(row)} columns, must have {len(columns)} ({names})")
        values = []
        for name, text in zip(columns, row, strict=True):
            try:
                value = float(text)
            except ValueError:
                raise LgcfError(f"{where}: line {line}: {name} = {text.strip()!r}: must be a number") from None
            if not math.isfinite(value):
                raise LgcfError(f"{where}: line {line}: {name} = {value!r}: not finite, must be a finite number")
            values.append(value)
        data.append(values)
        lines.append(line)
    return np.array(data, dtype=float).reshape(-1, len(columns)), np.array(lines, dtype=int)


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def json_ready(obj):
    """A JSON-safe copy of ``obj``: NaN and inf become None (null), numpy scalars and arrays Python numbers
    and lists, tuples lists, keys strings."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj, indent: int | None = 2, sort_keys: bool = False) -> str:
    """``obj`` as JSON text after :func:`json_ready` (so never NaN or Infinity): the one JSON writer."""
    return json.dumps(json_ready(obj), indent=indent, sort_keys=sort_keys)
