"""User-facing errors: one clear line, exit code 2, no traceback."""

from __future__ import annotations


class HarnessError(Exception):
    """An error a user can cause (bad input, missing file, no trim, dead link).

    The CLI prints ``harness: error: <message>`` on one line and exits with `exit_code`.
    """

    exit_code: int = 2

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.exit_code = exit_code



def printable(text: str) -> str:
    """`text` with every non-printable character escaped (``\\x1e``, ``\\u2028``): what the
    user typed cannot break an error line or the terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class LawFault(HarnessError):
    """A hosted control law broke its contract in a frame (raised, wrong shape, non-finite
    output); the run ends with the verdict ``law-fault`` and `harness run` exits 1."""

    def __init__(self, message: str) -> None:
        super().__init__(message, exit_code=1)
