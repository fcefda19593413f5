"""`harness` command line: one sub-command per module, errors as one line with exit code 2."""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
import threading
from collections.abc import Sequence
from typing import NoReturn

from harness import __version__
from harness.core.errors import HarnessError, printable

# Exit code of a command whose stdout was closed by its reader (`harness validate DIR | head`):
# 128 + SIGPIPE, what a shell shows for a program that SIGPIPE ended; nothing is printed.
EXIT_BROKEN_PIPE = 141

# Each module registers its sub-commands with `register(subparsers)`; the verbs it registers
# are listed here so that `harness VERB` imports that module only (a `harness ground` that the
# runner starts for every run need not import the whole command line: tests/test_cli_conventions
# checks the lists against what the modules register).
COMMAND_MODULES: dict[str, tuple[str, ...]] = {
    "harness.commands.aircraft": ("trim", "linearize", "generate-model"),
    "harness.commands.design": ("design",),
    "harness.commands.link": ("ground", "bench"),
    "harness.commands.cards": ("card-schema", "validate"),
    "harness.commands.run": ("run",),
    "harness.commands.replay": ("replay",),
    "harness.commands.report": ("report", "check", "golden-update", "compare"),
    "harness.commands.reproduce": ("reproduce",),
    "harness.commands.campaign": ("sweep", "campaign", "campaign-schema"),
    "harness.commands.study": ("study", "readings"),
    "harness.commands.readings": ("damage-readings",),
    "harness.commands.identify": ("identify",),
}
VERB_MODULE: dict[str, str] = {verb: module for module, verbs in COMMAND_MODULES.items()
                               for verb in verbs}


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(modules: Sequence[str] = tuple(COMMAND_MODULES)) -> argparse.ArgumentParser:
    """The command line with the sub-commands of `modules` (default: all)."""
    import shtab

    parser = _Parser(prog="harness", description=__doc__)
    parser.add_argument("--version", action="version", version=f"harness {__version__}")
    # a static completion script, generated once (a completer run at every TAB would import
    # JSBSim, SciPy and pandas each time): README, Commands
    shtab.add_argument_to(parser, "--print-completion",
                          help="print shtab's completion script for this shell and exit")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    verb_module = VERB_MODULE.get(argv[0]) if argv else None
    parser = build_parser((verb_module,) if verb_module else tuple(COMMAND_MODULES))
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


def exit_process(code: int) -> NoReturn:
    """End the process with `code` after Python's own shutdown (non-daemon threads joined,
    atexit handlers run: sockets closed; stdout and stderr flushed) but without the C++
    static destructors of the native libraries loaded: with a native thread still alive,
    one of them now and then aborted a finished `harness replay` at interpreter exit
    ("terminate called without an active exception", SIGABRT, about 1 in 50-100 exits;
    tests/test_clean_exit.py). Under a profiler or tracer (`python -m cProfile -m harness`,
    coverage, a debugger) it exits through `sys.exit`, so they can write what they
    recorded."""
    if sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    threading._shutdown()  # what Py_Finalize does first: join the non-daemon threads
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader gone: main() already said so
            pass
    os._exit(code)


if __name__ == "__main__":
    exit_process(main())
