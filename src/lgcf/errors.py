"""Error types: every user-facing failure is an :class:`LgcfError` with a one-line message."""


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
