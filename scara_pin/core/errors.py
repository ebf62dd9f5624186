"""The package's one exception type for user-facing errors."""


class ScaraPinError(ValueError):
    """A user-facing error: bad input, an unreachable target, a diverging run.

    The message says what was wrong and what to do instead. The CLI prints it
    on one line and exits with status 2.
    """


class ScaraPinTypeError(ScaraPinError, TypeError):
    """An argument of the wrong type (a string where a number belongs, say): a
    :class:`TypeError` for the library's callers, one line for the CLI's users."""
