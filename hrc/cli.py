"""The ``hrc`` command line. Each package contributes its subcommands through a
``register(subparsers)`` function in its own ``cli`` module, so this file only routes.

It is also the CLI's one error boundary (:func:`guarded`):

* an expected failure (bad input: ``ValueError`` and the package's error types, which
  subclass it; a missing, unreadable or unwritable file or a full disk: ``OSError``) is
  one line, ``hrc COMMAND: error: ...`` naming the file or option, and exit code 2;
* anything else is a defect of ours: one line saying so, pointing to ``--debug``, exit 1;
* ``--debug`` (anywhere on the line, or ``HRC_DEBUG=1``) shows the full traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Callable

SUBCOMMAND_MODULES = (
    "hrc.envs.cli",        # envs, graph
    "hrc.discovery.cli",   # discover
    "hrc.engine.cli",      # run, compare
    "hrc.cost.cli",        # cost
    "hrc.sweep.cli",       # sweep
    "hrc.baselines.cli",   # baseline
)
EXIT_BAD_INPUT = 2
EXIT_DEFECT = 1
EXIT_INTERRUPTED = 130
DEBUG_FLAG = "--debug"


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse prints the usage block first), exit 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="hrc",
        description="HRC Explorer: hierarchical RL with targeted causal interventions.",
    )
    parser.add_argument(DEBUG_FLAG, action="store_true",
                        help="on an unexpected error show the full traceback (also accepted after the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def one_line(text: str) -> str:
    """Messages are single lines: newlines (e.g. from a library's message) become spaces."""
    return " ".join(str(text).split())


def describe_os_error(e: OSError) -> str:
    """``[Errno 2] No such file or directory: 'x'`` as "cannot use 'x': no such file or directory"."""
    reason = (e.strerror or str(e) or type(e).__name__).rstrip(".")
    reason = reason[:1].lower() + reason[1:]
    if e.filename is None:
        return reason
    target = f"{e.filename!s}" + (f" -> {e.filename2!s}" if e.filename2 else "")
    return f"{target!r}: {reason}"


def guarded(command: str, func: Callable[[], int | None], debug: bool = False) -> int:
    """Run one command behind the error boundary; returns the exit code."""
    try:
        return int(func() or 0)
    except KeyboardInterrupt:
        print(f"hrc {command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ValueError as e:  # GraphError, RunError and every validation error subclass it
        if debug:
            raise
        print(f"hrc {command}: error: {one_line(e) or type(e).__name__}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # missing/unreadable/unwritable files, a full disk
        if debug:
            raise
        print(f"hrc {command}: error: {one_line(describe_os_error(e))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:
        if debug:
            raise
        print(f"hrc {command}: unexpected error ({type(e).__name__}: {one_line(e)[:300]}); this is a defect "
              f"of hrc, not of the input; run again with {DEBUG_FLAG} for the traceback", file=sys.stderr)
        return EXIT_DEFECT


def split_debug(argv: list[str]) -> tuple[list[str], bool]:
    """Remove ``--debug`` wherever it stands (before or after the command)."""
    debug = os.environ.get("HRC_DEBUG", "") not in ("", "0")
    rest = [a for a in argv if a != DEBUG_FLAG]
    return rest, debug or len(rest) != len(argv)


def main(argv: list[str] | None = None) -> int:
    argv, debug = split_debug(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    args = parser.parse_args(argv)
    return guarded(args.command, lambda: args.func(args), debug)


if __name__ == "__main__":
    sys.exit(main())
