"""What the CLI tests share: the environment for `harness` subprocesses and the one-line error."""

from __future__ import annotations

import os

from harness.core.paths import REPO_ROOT

# a `harness` subprocess imports this checkout (ahead of any PYTHONPATH already set)
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(REPO_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def one_error_line(capsys, code: int, exit_code: int = 2) -> str:
    """The one `harness: error: ...` line on stderr of a `main()` call that returned `code`."""
    err = capsys.readouterr().err.strip().splitlines()
    assert code == exit_code, err
    assert len(err) == 1, err
    assert err[0].startswith("harness: error: "), err[0]
    return err[0]
