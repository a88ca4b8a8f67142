"""``lgcf`` command line: one module per command group, each with ``register(subparsers)``.

Every command's handler is ``func(args) -> int``. Every failure is one line on stderr, with an exit status
(docs/reliability.md):

- 0: success (also when stdout is closed early, e.g. piped into ``head``);
- 2: bad input: ``lgcf: error: ...`` for invalid arguments, an :class:`~lgcf.errors.LgcfError` (bad
  parameters, files or arguments) or an :class:`OSError` (a full disk, a folder without write permission);
- 3: an internal error, any other exception: ``lgcf: internal error: <type>: <message>``;
- 4: ``lgcf design`` found no design that meets the spec (its study written, without ``recommended.toml``;
  the closest designs and their misses on stderr);
- 130: interrupted by SIGINT (Ctrl-C); 143: terminated by SIGTERM (``kill``, ``timeout``, CI).

A command's output files appear as a complete set or not at all, also when interrupted. ``--debug`` adds
the traceback of a failure. A command that compiles kernels (the first run after an install) says so in one
line on stderr before it does (:data:`lgcf.jit.COMPILE_NOTE`); bad input is refused before anything compiles.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
import traceback
import warnings

from ..errors import RECEIVED, LgcfError, Terminated, first_interrupt, raise_if_interrupted

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_SIGINT, EXIT_SIGTERM = 0, 2, 3, 130, 143
EXIT_NO_DESIGN = 4  # lgcf design: no design meets the spec
EPILOG = ("exit status: 0 success, 2 bad input (one line 'lgcf: error: ...'), 3 internal error, "
          "4 no design meets the spec (lgcf design), 130 interrupted (SIGINT), 143 terminated (SIGTERM); "
          "outputs appear as a complete set or not at all "
          "(docs/reliability.md)")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"lgcf: error: {message} (usage: {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    # here: an interrupt while importing is reported by main() like any other
    from .. import __version__
    from . import compare, design, drive, empc, export, info, mpqp, replay, reproduce, simulate, sweep

    parser = _Parser(prog="lgcf", description=__doc__.splitlines()[0], epilog=EPILOG)

    parser.add_argument("--version", action="version", version=f"lgcf {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on a failure, print the traceback before the one-line error")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in (info, simulate, replay, export, compare, reproduce, drive, empc, mpqp, sweep, design):
        module.register(subparsers)
    return parser


class _NoteLines(logging.Handler):
    """The library's notes (logger ``lgcf``, level INFO) as ``lgcf: ...`` lines on the current stderr, from
    this process only (a forked worker inherits the handler and stays quiet)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.pid = os.getpid()

    def emit(self, record) -> None:
        if os.getpid() == self.pid:
            print(f"lgcf: {record.getMessage()}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def _notes_on_stderr():
    """The library's notes on stderr for the block."""
    logger, handler = logging.getLogger("lgcf"), _NoteLines()
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


@contextlib.contextmanager
def _warnings_as_lines(debug: list[bool]):
    """Python warnings for the block: lgcf's own (a :class:`~lgcf.paths.PathWarning`) as one line
    ``lgcf: warning: ...`` on stderr; a library's (numpy's RuntimeWarning of an overflow inside a computation
    whose result is checked) only with ``--debug`` (``debug[0]``), in Python's format."""
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if category.__module__.split(".")[0] == "lgcf":
            print(_one_line(f"lgcf: warning: {message}"), file=sys.stderr, flush=True)
        elif debug[0]:
            previous(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = previous


REDELIVER_S = 0.05  # a swallowed interrupt is raised again this much later


def _on_signal(signum, frame):
    RECEIVED.append(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated()


@contextlib.contextmanager
def _signals_raise():
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`~lgcf.errors.Terminated` in the main thread for the
    block (so clean-up runs), and each is recorded (:data:`lgcf.errors.RECEIVED`): an extension module that
    turns the exception into another one (matplotlib's C++ layer does) still ends the command as interrupted,
    and one swallowed where Python cannot raise it (a finalizer, a ctypes callback such as llvmlite's while
    numba compiles: "Exception ignored") is not reported there but raised again :data:`REDELIVER_S` later,
    until it lands where it stops the command; no output is committed after a recorded signal
    (:func:`lgcf.errors.raise_if_interrupted`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    previous_hook = sys.unraisablehook
    active = threading.Event()
    active.set()

    def redeliver(signum: int) -> None:
        if active.is_set():
            signal.raise_signal(signum)

    def unraisable(report):
        if not isinstance(report.exc_value, KeyboardInterrupt | Terminated):
            previous_hook(report)
            return
        signum = signal.SIGINT if isinstance(report.exc_value, KeyboardInterrupt) else signal.SIGTERM
        timer = threading.Timer(REDELIVER_S, redeliver, (signum,))
        timer.daemon = True
        timer.start()

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        active.clear()
        sys.unraisablehook = previous_hook
        for s, handler in previous.items():
            signal.signal(s, handler)


def _one_line(text: str) -> str:
    return text.replace("\r", " ").replace("\n", " ")


def main(argv: list[str] | None = None) -> int:
    args = None
    RECEIVED.clear()
    debug = [False]  # --debug, once parsed
    try:
        with _signals_raise(), _notes_on_stderr(), _warnings_as_lines(debug):
            args = build_parser().parse_args(argv)
            debug[0] = args.debug
            code = int(args.func(args) or 0)
            raise_if_interrupted()  # the interrupt was swallowed on the way (see _signals_raise)
            return code
    except (Exception, KeyboardInterrupt, Terminated) as exc:  # every failure: one line and an exit status
        code, line = _failure(_signal_cause(exc))
        if getattr(args, "debug", False) and code != EXIT_OK:
            traceback.print_exception(exc, file=sys.stderr)
        if code == EXIT_OK:  # stdout closed early: nothing more can be printed there
            with contextlib.suppress(OSError):
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        else:
            print(line, file=sys.stderr)
        return code
    finally:
        RECEIVED.clear()


def run() -> None:
    """The ``lgcf`` program: :func:`main` on the process's arguments, then exit with its status.

    An interrupted or terminated command leaves at once (``os._exit``, after flushing its output), so that
    nothing of the interpreter's exit changes the status it reported: an interrupt that came inside the
    standard library's ``eval`` of a ``namedtuple`` (matplotlib importing a plugin), which CPython before 3.14
    marks as unhandled, was seen to end the process by SIGINT after :func:`main` had caught it."""
    code = main()
    if code in (EXIT_SIGINT, EXIT_SIGTERM):
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)
    sys.exit(code)


def _signal_cause(exc: BaseException) -> BaseException:
    """``exc``, or the interrupt it stands for when a signal came in first (whatever it was turned into)."""
    if RECEIVED and not isinstance(exc, KeyboardInterrupt | Terminated):
        return first_interrupt()
    return exc


def _failure(exc: BaseException) -> tuple[int, str]:
    """The exit status and the one line for ``exc``."""
    if isinstance(exc, LgcfError):
        return EXIT_BAD_INPUT, _one_line(f"lgcf: error: {exc}")
    if isinstance(exc, BrokenPipeError):
        return EXIT_OK, ""
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc) or type(exc).__name__
        text = f"{exc.filename}: {reason}" if exc.filename is not None else reason
        return EXIT_BAD_INPUT, _one_line(f"lgcf: error: {text}")
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_SIGINT, "lgcf: interrupted (SIGINT)"
    if isinstance(exc, Terminated):
        return EXIT_SIGTERM, "lgcf: terminated (SIGTERM)"
    return EXIT_INTERNAL, _one_line(f"lgcf: internal error: {type(exc).__name__}: {exc} "
                                    "(run with --debug for the traceback)")
