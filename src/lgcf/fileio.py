"""Atomic file writing: every file lgcf writes appears whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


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
    from .errors import LgcfError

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

    from .errors import LgcfError

    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise LgcfError(f"{f'{what} {path}'.strip()}: not valid TOML ({exc})") from None
