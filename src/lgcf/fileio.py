"""File I/O shared by every reader and writer: atomic writes (a file appears whole or not at all), text,
TOML, JSON and CSV tables of numbers read within the limits of :mod:`lgcf.limits` (size, nesting, strict
numbers), and JSON written without NaN (NaN and inf are written as null)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from .errors import LgcfError
from .limits import MAX_NESTING, max_input_bytes, size_text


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
    """The text of a UTF-8 file of at most :func:`lgcf.limits.max_input_bytes`; a missing, unreadable,
    undecodable or larger file raises one LgcfError line naming ``what`` (e.g. "--input") and the path.
    At most limit + 1 bytes are read, so an endless file (``/dev/zero``) is refused at once."""
    where = f"{what} {path}".strip()
    limit = max_input_bytes()
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except FileNotFoundError:
        raise LgcfError(f"{where}: no such file") from None
    except IsADirectoryError:
        raise LgcfError(f"{where}: cannot read (a folder, not a file)") from None
    except OSError as exc:
        raise LgcfError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise LgcfError(f"{where}: larger than {size_text(limit)}, the limit of an input file "
                        "(set LGCF_MAX_INPUT_BYTES=<bytes> to allow more)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LgcfError(f"{where}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as a text-mode read


# Strings and comments of TOML and JSON, whose brackets do not nest (matched left to right).
_TOML_OPAQUE = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*')
_JSON_OPAQUE = re.compile(r'"(?:[^"\\]|\\.)*"')
_TOML_DOTTED = re.compile(rf"(?:[A-Za-z0-9_-]*[ \t]*\.[ \t]*){{{MAX_NESTING}}}")  # a key of > 64 parts
_BRACKET_STEP = np.zeros(256, dtype=np.int64)
_BRACKET_STEP[list(b"[{")], _BRACKET_STEP[list(b"]}")] = 1, -1


def _check_nesting(text: str, opaque: re.Pattern, where: str, dotted: re.Pattern | None = None) -> None:
    """Refuse text whose brackets (outside strings and comments) nest deeper than MAX_NESTING, or (TOML)
    with a dotted key of more parts, before parsing it: the parsers recurse once per level, and TOML's
    handling of a dotted key grows with the square of its length."""
    bare = opaque.sub("", text)
    codes = np.frombuffer(bare.encode("utf-8"), dtype=np.uint8)
    if (codes.size and np.cumsum(_BRACKET_STEP[codes]).max() > MAX_NESTING) or (dotted and dotted.search(bare)):
        raise LgcfError(f"{where}: nested deeper than {MAX_NESTING} levels, the limit of an input file")


def _check_depth(data, where: str) -> None:
    """Refuse parsed data (dicts and lists) nested deeper than MAX_NESTING (dotted TOML keys nest without
    brackets); iterative, so any depth is measured without recursion."""
    stack = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_NESTING:
            raise LgcfError(f"{where}: nested deeper than {MAX_NESTING} levels, the limit of an input file")
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)


def read_toml(path: str | os.PathLike, what: str = "") -> dict:
    """A TOML file as a dict (:func:`read_text`'s errors, and invalid or too deeply nested TOML as one
    LgcfError line)."""
    import tomllib

    where = f"{what} {path}".strip()
    text = read_text(path, what)
    _check_nesting(text, _TOML_OPAQUE, where, _TOML_DOTTED)
    try:
        data = tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError, or an integer of more than 4300 digits
        raise LgcfError(f"{where}: not valid TOML ({exc})") from None
    _check_depth(data, where)
    return data


def read_json(path: str | os.PathLike, what: str = ""):
    """A JSON file's value (:func:`read_text`'s errors; invalid JSON, NaN or Infinity, and nesting deeper
    than MAX_NESTING as one LgcfError line)."""
    where = f"{what} {path}".strip()
    text = read_text(path, what)
    _check_nesting(text, _JSON_OPAQUE, where)

    def constant(name):
        raise LgcfError(f"{where}: {name} is not JSON (a number must be finite)")

    try:
        data = json.loads(text, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise LgcfError(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        if isinstance(exc, LgcfError):
            raise
        raise LgcfError(f"{where}: not valid JSON ({exc})") from None
    _check_depth(data, where)
    return data


def read_csv_table(path: str | os.PathLike, what: str, columns: tuple[str, ...],
                   header_required: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The rows of a CSV file of finite numbers in ``columns`` and their 1-based line numbers.

    Line 1 is the header naming ``columns`` (case and spaces ignored); without ``header_required`` it may
    also be left out (a line 1 that is not all numbers is taken as the header). Blank lines and lines
    starting with ``#`` are skipped. A number is written in decimal (``1``, ``-2.5``, ``3e-4``; no ``1_0``,
    which Python's float() would read as 10). Errors are one LgcfError line naming ``what``, the file, the
    line and the column.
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
    elif rows and not all(is_number_text(c) for c in rows[0]):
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
            if not is_number_text(text):
                raise LgcfError(f"{where}: line {line}: {name} = {text.strip()!r}: must be a number")
            value = float(text)
            if not math.isfinite(value):
                raise LgcfError(f"{where}: line {line}: {name} = {value!r}: not finite, must be a finite number")
            values.append(value)
        data.append(values)
        lines.append(line)
    return np.array(data, dtype=float).reshape(-1, len(columns)), np.array(lines, dtype=int)


_NUMBER = re.compile(r"\s*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)\s*",
                     re.IGNORECASE)


def is_number_text(text: str) -> bool:
    """Whether ``text`` is a decimal number (or nan/inf, refused later as not finite): ASCII digits, no underscores."""
    return _NUMBER.fullmatch(text) is not None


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
