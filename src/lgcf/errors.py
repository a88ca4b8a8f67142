"""Error types: every user-facing failure is an :class:`LgcfError` with a one-line message; the interrupts the
command line was sent (:data:`RECEIVED`), so that no output is committed after one was swallowed on the way."""

import signal


class LgcfError(ValueError):
    """Bad input (parameters, files, arguments) or an impossible request; the CLI prints it and exits 2.

    The message is kept on one line whatever it quotes: control characters (a newline in a file name or a
    ``--fault`` text) are written as their escapes (``\\n``)."""

    def __init__(self, message: object = ""):
        text = str(message)
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in text))


class Terminated(BaseException):
    """SIGTERM, raised in the main thread by the CLI's handler so that clean-up runs (exit status 143).
    A BaseException like KeyboardInterrupt: code that records failures and goes on does not catch it."""


RECEIVED: list[int] = []  # the signals (SIGINT, SIGTERM) the running command was sent, in order (lgcf.cli.main)


def first_interrupt() -> BaseException | None:
    """The exception of the first signal in :data:`RECEIVED` (KeyboardInterrupt or :class:`Terminated`), else None."""
    if not RECEIVED:
        return None
    return KeyboardInterrupt() if RECEIVED[0] == signal.SIGINT else Terminated()


def raise_if_interrupted() -> None:
    """Raise :func:`first_interrupt` if the command was sent a signal: one that a finalizer or a library's
    callback swallowed (reported as "Exception ignored") still stops the command before it commits anything."""
    interrupt = first_interrupt()
    if interrupt is not None:
        raise interrupt
