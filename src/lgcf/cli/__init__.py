"""``lgcf`` command line: one module per command group, each with ``register(subparsers)``.

Every command's handler is ``func(args) -> int``. An :class:`~lgcf.errors.LgcfError` (bad parameters,
files or arguments) is printed as one line ``lgcf: error: ...`` and exits with status 2, never a traceback.
An unexpected :class:`OSError` (a disk full, a folder without write permission) gets the same treatment,
``lgcf: error: <file>: <reason>``, as a last line of defence.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import LgcfError
from . import drive, empc, info, mpqp, reproduce, simulate, sweep

COMMANDS = (info, simulate, reproduce, drive, empc, mpqp, sweep)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2)."""

    def error(self, message):
        self.exit(2, f"lgcf: error: {message} (usage: {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="lgcf", description=__doc__.splitlines()[0])
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"lgcf {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMANDS:
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except LgcfError as exc:
        print(f"lgcf: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        text = f"{exc.filename}: {reason}" if exc.filename is not None else reason
        print(f"lgcf: error: {text}".replace("\n", " "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lgcf: interrupted", file=sys.stderr)
        return 130
