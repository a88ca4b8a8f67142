"""File I/O shared by every reader and writer: atomic writes (a file appears whole or not at all), output
sets (a command's files appear together or not at all, with a manifest), text, TOML, JSON and CSV tables
of numbers read within the limits of :mod:`lgcf.limits` (size, nesting, strict numbers), and JSON written
without NaN (NaN and inf are written as null)."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import LgcfError, raise_if_interrupted
from .limits import MAX_NESTING, max_input_bytes, size_text

MANIFEST = "lgcf-manifest.json"
MANIFEST_FORMAT_VERSION = 1
STAGING_PREFIX = ".lgcf-staging-"
NAME_MAX = 255  # bytes in a file name (Linux, macOS, Windows)


def check_writable_target(path: str | os.PathLike, what: str = "") -> None:
    """Refuse (one LgcfError line) an existing ``path`` that is not a regular file (a folder, a device node,
    a FIFO, a socket or a symlink to one of these), or a missing one whose name is too long to create. A
    missing path or a dangling symlink passes."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        name = len(os.fsencode(Path(path).name))
        if name > NAME_MAX:
            raise LgcfError(f"{f'{what} {path}'.strip()}: file name too long ({name} bytes, at most "
                            f"{NAME_MAX})") from None
        return
    except OSError as exc:
        raise LgcfError(f"{f'{what} {path}'.strip()}: cannot check ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):
        raise LgcfError(f"{f'{what} {path}'.strip()}: exists and is not a regular file")


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it onto ``path``.

    An existing ``path`` that is not a regular file (:func:`check_writable_target`) is refused before and
    again right before the rename, so a device node or FIFO is never replaced."""
    path = Path(path)
    check_writable_target(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        with signals_deferred():  # no interrupt between creating the temporary and knowing its name
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:200]}.",
                                       suffix=(path.suffix or ".tmp")[:20])
            os.close(fd)
        _write_naming(path, write, tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the mode open() would
        check_writable_target(path)
        raise_if_interrupted()
        os.replace(tmp, path)
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
    return path


def _write_naming(path: Path, write, tmp: str) -> None:
    """``write(tmp)``; an OSError that names no file (a full disk, a file size limit) is raised naming ``path``."""
    try:
        write(tmp)
    except OSError as exc:
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the block, then deliver them to the handlers in force before it.
    Only in the main thread (elsewhere Python cannot set handlers, and the block runs as is)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    previous = {s: h for s, h in previous.items() if h is not None}  # None: a handler not set from Python
    for s in previous:
        signal.signal(s, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(pending):
            signal.raise_signal(s)


class OutputSet:
    """The files of one command, written into the hidden folder :attr:`staging` and moved into :attr:`target`
    together by :func:`output_set`. Writers write into ``staging`` (any writer, e.g. :func:`atomic_write`);
    :meth:`final` names where a staged file ends up."""

    def __init__(self, target: Path, staging: Path):
        self.target = target
        self.staging = staging

    def final(self, path: str | os.PathLike) -> Path:
        """The path in :attr:`target` of ``path`` (a file in :attr:`staging`)."""
        return self.target / Path(path).relative_to(self.staging)


def _file_entry(folder: Path, name: str) -> dict:
    digest = hashlib.sha256()
    with open(folder / name, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return {"name": name, "size": (folder / name).stat().st_size, "sha256": digest.hexdigest()}


def _staged_names(staging: Path) -> list[str]:
    return sorted(p.relative_to(staging).as_posix() for p in staging.rglob("*") if p.is_file())


def _remove_created(staging: Path | None, created: list[Path]) -> None:
    if staging is not None:
        shutil.rmtree(staging, ignore_errors=True)
    for folder in created:  # deepest first
        try:
            folder.rmdir()
        except OSError:
            break


@contextmanager
def output_set(target: str | os.PathLike, command: str, keep: tuple[str, ...] = ()) -> Iterator[OutputSet]:
    """A command's output files as one set: they appear in the folder ``target`` together, or not at all.

    Files are written into a hidden staging folder (inside ``target`` if it exists, else beside it). When
    the block succeeds they are moved into ``target`` (with SIGINT and SIGTERM held back; a new folder is
    renamed into place whole), then the manifest ``lgcf-manifest.json`` is written last: format version,
    ``command`` and each file's name, size and SHA-256, including the files ``keep`` (names relative to
    ``target``) already there. On any exception, SIGINT or SIGTERM the staging folder and any folder created
    for it are removed; ``target`` keeps its previous content. Files of ``target`` that the set does not
    name are left as they are."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise LgcfError(f"{target}: exists and is not a folder")
    created: list[Path] = []
    staging = None
    try:
        with signals_deferred():
            home = target if target.is_dir() else target.parent
            for folder in (home, *home.parents):
                if folder.exists():
                    break
                created.append(folder)
            home.mkdir(parents=True, exist_ok=True)
            prefix = STAGING_PREFIX if home == target else f".{target.name[:200]}{STAGING_PREFIX}"
            staging = Path(tempfile.mkdtemp(dir=home, prefix=prefix))
        try:
            yield OutputSet(target, staging)
        except OSError as exc:  # a write error names the output folder (without a file name: a writer's)
            if exc.filename is not None and not Path(exc.filename).is_relative_to(staging):
                raise
            raise LgcfError(f"{target}: cannot write the output files ({exc.strerror or exc})") from None
        with signals_deferred():
            raise_if_interrupted()
            _commit(target, staging, command, keep)
            staging = None
            created = []
    finally:
        with signals_deferred():
            _remove_created(staging, created)


def _commit(target: Path, staging: Path, command: str, keep: tuple[str, ...]) -> None:
    """Move the staged files into ``target`` and write the manifest last (signals held back by the caller)."""
    names = _staged_names(staging)
    for name in (*names, MANIFEST):
        check_writable_target(target / name)
    from . import __version__

    files = [_file_entry(staging, n) for n in names] + [_file_entry(target, n) for n in keep]
    manifest = json_text({"format_version": MANIFEST_FORMAT_VERSION, "lgcf_version": __version__,
                          "command": command, "files": sorted(files, key=lambda f: f["name"])})
    mode = 0o777 & ~_umask()
    if not target.exists():
        atomic_write_text(staging / MANIFEST, manifest)
        os.chmod(staging, mode)  # mkdtemp makes 0700; give the folder the mode mkdir would
        os.rename(staging, target)
        return
    for name in names:
        (target / name).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / name, target / name)
    atomic_write_text(target / MANIFEST, manifest)
    shutil.rmtree(staging)


def check_output_set(folder: str | os.PathLike) -> list[str]:
    """The names of the complete output set in ``folder``: every file its manifest lists is there with the
    listed size and SHA-256; else one LgcfError line naming the first file that differs."""
    folder = Path(folder)
    try:
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        files = manifest["files"]
        version = manifest["format_version"]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise LgcfError(f"{folder / MANIFEST}: not an lgcf manifest ({exc})") from None
    if version != MANIFEST_FORMAT_VERSION:
        raise LgcfError(f"{folder / MANIFEST}: format_version = {version!r}, this lgcf reads "
                        f"{MANIFEST_FORMAT_VERSION}")
    for entry in files:
        name = entry["name"]
        if not (folder / name).is_file():
            raise LgcfError(f"{folder}: {name} is missing (listed in {MANIFEST})")
        if _file_entry(folder, name) != entry:
            raise LgcfError(f"{folder}: {name} differs from {MANIFEST}")
    return [entry["name"] for entry in files]


def read_bytes(path: str | os.PathLike, what: str = "", regular: bool = False) -> bytes:
    """The bytes of a file of at most :func:`lgcf.limits.max_input_bytes`; a missing, unreadable or larger
    file raises one LgcfError line naming ``what`` (e.g. "--input") and the path. At most limit + 1 bytes are
    read, so an endless file (``/dev/zero``) is refused at once. ``regular``: only a regular file (or a
    symlink to one), opened without blocking, so a FIFO or a device in its place is refused at once."""
    where = f"{what} {path}".strip()
    limit = max_input_bytes()
    try:
        if regular:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise LgcfError(f"{where}: not a regular file")
            opened = os.fdopen(fd, "rb")
        else:
            opened = open(path, "rb")
        with opened as fh:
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
    return data


def read_text(path: str | os.PathLike, what: str = "", regular: bool = False) -> str:
    """The text of a UTF-8 file read by :func:`read_bytes` (its errors, and an undecodable file as one
    LgcfError line)."""
    return decode_text(read_bytes(path, what, regular), f"{what} {path}".strip())


def decode_text(data: bytes, where: str) -> str:
    """``data`` as UTF-8 text with universal newlines; else one LgcfError line naming ``where``."""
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


def read_json(path: str | os.PathLike, what: str = "", regular: bool = False):
    """A JSON file's value (:func:`read_text`'s errors; invalid JSON, NaN or Infinity, and nesting deeper
    than MAX_NESTING as one LgcfError line)."""
    return parse_json(read_text(path, what, regular), f"{what} {path}".strip())


def parse_json(text: str, where: str):
    """The value of JSON ``text`` (:func:`read_json`'s checks; errors name ``where``)."""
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


_NUMBER = re.compile(r"[ \t]*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)[ \t]*",
                     re.IGNORECASE)


def is_number_text(text: str) -> bool:
    """Whether ``text`` is a decimal number (or nan/inf, refused later as not finite): ASCII digits, no
    underscores, only spaces and tabs around it (control characters that Python counts as white space, such
    as the unit separator U+001F, are not)."""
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
