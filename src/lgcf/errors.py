"""Error types: every user-facing failure is an :class:`LgcfError` with a one-line message."""


class LgcfError(ValueError):
    """Bad input (parameters, files, arguments) or an impossible request; the CLI prints it and exits 2."""
