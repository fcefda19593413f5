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

