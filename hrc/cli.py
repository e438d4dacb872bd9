"""The ``hrc`` command line. Each package contributes its subcommands through a
``register(subparsers)`` function in its own ``cli`` module, so this file only routes."""

from __future__ import annotations

import argparse
import importlib
import sys

from hrc.graphs import GraphError

SUBCOMMAND_MODULES = (
    "hrc.envs.cli",        # envs, graph
    "hrc.discovery.cli",   # discover
    "hrc.engine.cli",      # run, compare
    "hrc.cost.cli",        # cost
    "hrc.sweep.cli",       # sweep
    "hrc.baselines.cli",   # baseline
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hrc",
        description="HRC Explorer: hierarchical RL with targeted causal interventions.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (GraphError, ValueError, FileNotFoundError) as e:
        # Bad input is the user's to fix: one clear line, no traceback.
        print(f"hrc {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hrc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
