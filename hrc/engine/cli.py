"""Subcommands of the engine package: ``hrc run`` (here) and ``hrc compare`` (cli_compare).

    hrc run --env minecraft --goal iron --rule hybrid --discovery ssd --seed 0 --budget 2000000 --out runs/h0
    hrc run --resume runs/h0             # continue from runs/h0/checkpoint/
    hrc run ... --set num_envs=32 --set policy.lr=5e-4     # any HRCConfig field
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields
from pathlib import Path

from hrc.engine import cli_compare


def register(sub) -> None:
    p = sub.add_parser("run", help="run HRC (Algorithm 1) and write a run directory",
                       description="Run HRC on an environment; writes DIR/events.jsonl, curve.csv, summary.json "
                                   "and checkpoint/.")
    p.add_argument("--env", default=None, help="environment spec (default minicraft), e.g. minecraft, tree:b=3,d=3")
    p.add_argument("--goal", default=None, help="final goal name (default: the environment's)")
    p.add_argument("--layout", default=None, help="crafting worlds: full (default) or task")
    p.add_argument("--hidden", default=None, help="subgoals hidden from the agent: a fraction (0.2) or names (stick+coal)")
    p.add_argument("--rule", default=None, help="ranking rule: random, ece, shortest-path, hybrid, oracle-<rule>")
    p.add_argument("--discovery", default=None, help="ssd, ssd-l0, sdi or oracle (the true graph)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--budget", type=int, default=None, help="system probes (training side) before stopping")
    p.add_argument("--out", default=None, help="run directory to create")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument("--config", default=None, help="JSON file with HRCConfig fields")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one HRCConfig field (policy.X for policy settings); value parsed as JSON if it can be")
    p.add_argument("--max-probes", type=int, default=None, help="pause after this many total probes (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_command)
    cli_compare.register(sub)


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def build_config(args) -> "HRCConfig":
    from hrc.engine.config import HRCConfig
    from hrc.policies.config import PolicyConfig

    data: dict = {}
    if args.config:
        path = Path(args.config)
        if not path.is_file():
            raise FileNotFoundError(f"config file {path} not found")
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"config file {path} is not valid JSON: {e}") from None
    for key in ("env", "goal", "rule", "discovery", "seed", "budget"):
        v = getattr(args, key)
        if v is not None:
            data[key] = v
    if args.layout is not None:
        data.setdefault("env_options", {})["layout"] = args.layout
    if getattr(args, "hidden", None) is not None:
        from hrc.graphs.hidden import parse_hidden_arg
        data.setdefault("env_options", {})["hidden"] = parse_hidden_arg(args.hidden)
    policy = dict(data.pop("policy", {}) or {})
    valid = {f.name for f in fields(HRCConfig)}
    valid_policy = {f.name for f in fields(PolicyConfig)}
    for item in args.set:
        if "=" not in item:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        if key.startswith("policy."):
            k = key[len("policy."):]
            if k not in valid_policy:
                raise ValueError(f"unknown policy setting {k!r}; valid: {', '.join(sorted(valid_policy))}")
            policy[k] = _parse_value(value)
        else:
            if key not in valid:
                raise ValueError(f"unknown setting {key!r}; valid: {', '.join(sorted(valid))}")
            data[key] = _parse_value(value)
    data["policy"] = policy
    return HRCConfig.from_dict(data)


def run_command(args) -> int:
    from hrc.engine.engine import HRCEngine
    from hrc.engine.recording import record_run
    from hrc.engine.runs import CHECKPOINT_DIR

    if args.resume:
        directory = Path(args.resume)
        engine = HRCEngine.load(directory / CHECKPOINT_DIR)
        if args.budget is not None:
            if args.budget <= 0:
                raise ValueError(f"budget must be a positive number of system probes, got {args.budget}")
            engine.config.budget = args.budget
        if engine.finished:
            print(f"hrc run: {directory} has already finished ({engine.finish_reason})", file=sys.stderr)
            return 0
        summary = record_run(engine, directory, resume=True, max_probes=args.max_probes, progress=not args.quiet)
    else:
        if not args.out:
            raise ValueError("--out DIR is required (or --resume DIR)")
        config = build_config(args)
        from hrc.engine.runs import RunWriter
        RunWriter(args.out).close()  # refuses an existing run before any work starts
        engine = HRCEngine(config)
        summary = record_run(engine, args.out, resume=True, max_probes=args.max_probes, progress=not args.quiet)
    keys = ("finish_reason", "training_probes_to_success", "final_success", "training_probes", "wall_seconds")
    print(json.dumps({k: summary.get(k) for k in keys}))
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc.engine.cli run ...``: the engine's commands without the other packages' CLIs."""
    parser = argparse.ArgumentParser(prog="hrc")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as e:
        print(f"hrc {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
