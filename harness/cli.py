"""`harness` command line: one sub-command per module, errors as one line with exit code 2."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from harness import __version__
from harness.errors import HarnessError, printable

# Each module registers its sub-commands with `register(subparsers)`.
COMMAND_MODULES: tuple[str, ...] = (
    "harness.commands.aircraft",
    "harness.commands.design",
    "harness.commands.link",
    "harness.commands.cards",
    "harness.commands.run",
    "harness.commands.replay",
    "harness.commands.report",
    "harness.commands.reproduce",
    "harness.commands.campaign",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="harness", description=__doc__)
    parser.add_argument("--version", action="version", version=f"harness {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except HarnessError as exc:
        lines = str(exc).split("\n")  # one problem a line (harness validate lists several)
        print("\n".join(f"harness: error: {printable(line)}" if i == 0 else printable(line)
                        for i, line in enumerate(lines)), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
