"""User-facing errors: one clear line, exit code 2, no traceback."""

from __future__ import annotations

import json
from pathlib import Path


class HarnessError(Exception):
    """An error a user can cause (bad input, missing file, no trim, dead link).

    The CLI prints ``harness: error: <message>`` on one line and exits with `exit_code`.
    """

    exit_code: int = 2

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def read_json_file(path: str | Path, what: str):
    """The JSON in file `path`; a missing/unreadable file or bad JSON is a one-line
    HarnessError naming `what` (e.g. "design") and the file."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise HarnessError(f"cannot read {what} {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise HarnessError(f"{what} {path} is not JSON ({exc.msg}, line {exc.lineno})") from None
