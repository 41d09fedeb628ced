"""The errors a user can cause, and how the CLI prints them.

Every user-facing error is a ``ValueError`` subclass that carries enough to print one line:
``GCodeError`` (file, line, column), ``MachineError`` (file and field), ``DivergenceError``
(time and what to change) and ``OptionError`` (a bad command-line value).
"""

from __future__ import annotations


class UserError(ValueError):
    """Base of the errors the CLI reports as one line instead of a traceback."""

    exit_code = 2


class GCodeError(UserError):
    """A G-code program is invalid or uses an unsupported feature.

    Attributes
    ----------
    file : str or None
        Program file name (None for text parsed without one).
    line : int
        1-based line number.
    column : int
        1-based column of the offending word.
    message : str
        What is wrong, naming the feature.
    """

    def __init__(self, message: str, file: str | None = None, line: int = 0, column: int = 0):
        self.message = message
        self.file = file
        self.line = line
        self.column = column
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return f"{self.file or '<string>'}:{self.line}:{self.column}: error: {self.message}"

    def __reduce__(self):
        return (type(self), (self.message, self.file, self.line, self.column))


class OptionError(UserError):
    """A command-line option has a bad value."""


class DivergenceError(UserError):
    """A simulation left the sane bound (unstable controller tuning); nothing was written."""

    exit_code = 1

    def __init__(self, message: str, time_s: float = float("nan"), step: int = -1):
        self.time_s = time_s
        self.step = step
        super().__init__(message)


def report(exc: UserError) -> str:
    """The one line the CLI prints for a user error."""
    if isinstance(exc, GCodeError):
        return str(exc)
    return f"contourlab: error: {exc}"
