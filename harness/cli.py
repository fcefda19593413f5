"""`harness` command line: one sub-command per module, errors as one line with exit code 2."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from harness import __version__
from harness.core.errors import HarnessError, printable

# Exit code of a command whose stdout was closed by its reader (`harness validate DIR | head`):
# 128 + SIGPIPE, what a shell shows for a program that SIGPIPE ended; nothing is printed.
EXIT_BROKEN_PIPE = 141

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
    "harness.commands.study",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    import shtab

    parser = _Parser(prog="harness", description=__doc__)
    parser.add_argument("--version", action="version", version=f"harness {__version__}")
    # a static completion script, generated once (a completer run at every TAB would import
    # JSBSim, SciPy and pandas each time): README, Commands
    shtab.add_argument_to(parser, "--print-completion",
                          help="print shtab's completion script for this shell and exit")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a reader gone shows here, not as a traceback at exit
        return code
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except HarnessError as exc:
        lines = str(exc).split("\n")  # one problem a line (harness validate lists several)
        print("\n".join(f"harness: error: {printable(line)}" if i == 0 else printable(line)
                        for i, line in enumerate(lines)), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return 130


def _silence_stdout() -> None:
    """Point stdout at /dev/null: its reader is gone, and the interpreter's flush at exit
    would otherwise print a BrokenPipeError of its own."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (a test's capture)
        pass
    finally:
        os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
