"""Progress of the long commands (`harness run`, `sweep`, `campaign`): one tqdm bar on
stderr, drawn only when stderr is a terminal and the user did not pass ``--no-progress``
(a file or a pipe gets no carriage-return bars)."""

from __future__ import annotations

import argparse
import sys

from tqdm import tqdm


def add_option(parser: argparse.ArgumentParser) -> None:
    """The ``--no-progress`` option every long command has."""
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (none is drawn anyway unless stderr is a terminal)")


def bar(total: int, desc: str, enabled: bool = True, unit: str = "run") -> tqdm:
    """A progress bar of `total` steps on stderr; a silent one when disabled or not a TTY."""
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=not (enabled and sys.stderr.isatty()))
