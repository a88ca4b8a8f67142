"""Error types: every user-facing failure is an :class:`LgcfError` with a one-line message."""


class LgcfError(ValueError):
    """Bad input (parameters, files, arguments) or an impossible request; the CLI prints it and exits 2."""


class Terminated(BaseException):
    """SIGTERM, raised in the main thread by the CLI's handler so that clean-up runs (exit status 143).
    A BaseException like KeyboardInterrupt: code that records failures and goes on does not catch it."""
