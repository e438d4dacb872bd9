"""Subcommands of the engine package: ``hrc run`` (here) and ``hrc compare`` (cli_compare).

    hrc run --env minecraft --goal iron --rule hybrid --discovery ssd --seed 0 --budget 2000000 --out runs/h0
    hrc run --resume runs/h0             # continue from runs/h0/checkpoint/
    hrc run ... --set num_envs=32 --set ranking.rollouts=64 --set policy.lr=5e-4     # any HRCConfig field
"""

from __future__ import annotations

import json
import signal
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
    p.add_argument("--layout", default=None, help="2D-Minecraft: full (default), task or reference (the published map)")
    p.add_argument("--hidden", default=None, help="subgoals hidden from the agent: a fraction (0.2) or names (stick+coal)")
    p.add_argument("--rule", default=None, help="ranking rule: random, ece, shortest-path, hybrid, oracle-<rule>")
    p.add_argument("--discovery", default=None, help="ssd, ssd-l0, sdi or oracle (the true graph)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--budget", type=int, default=None, help="system probes (training side) before stopping")
    p.add_argument("--out", default=None, help="run directory to create")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument("--config", default=None, help="JSON file with HRCConfig fields")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one HRCConfig field (ranking.X, recovery.X, policy.X for a group's settings); "
                        "value parsed as JSON if it can be")
    p.add_argument("--max-probes", type=int, default=None, help="pause after this many total probes (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_command)
    cli_compare.register(sub)


def _parse_value(text: str, key: str = "--set"):
    """JSON if it parses (``64``, ``true``, ``[256, 256]``), else the text itself; types are checked later.

    Nesting is bounded as in every JSON file read (hrc.limits.MAX_JSON_DEPTH): a value nested
    deeper is refused here, never a RecursionError further on."""
    from hrc.limits import MAX_JSON_DEPTH, json_depth

    too_deep = False
    try:
        value = json.loads(text)
        too_deep = json_depth(value) > MAX_JSON_DEPTH
    except RecursionError:
        too_deep = True
    except json.JSONDecodeError:
        return text
    if too_deep:
        raise ValueError(f"--set {key}: the value is nested more than {MAX_JSON_DEPTH} levels deep (the limit)")
    return value


def build_config(args) -> "HRCConfig":
    from hrc.engine.config import GROUPS, HRCConfig
    from hrc.engine.migration import MOVED

    from hrc.graphs.io import read_text_file
    from hrc.limits import MAX_CONFIG_FILE_BYTES, loads_json

    data: dict = {}
    if args.config:
        path = Path(args.config)
        label = f"--config file {str(path)!r}"
        text = read_text_file(path, "--config", MAX_CONFIG_FILE_BYTES)
        data = loads_json(text, label)
        if not isinstance(data, dict):
            raise ValueError(f"{label} must hold a JSON object of HRCConfig settings, got a {type(data).__name__}")
        for group in GROUPS:
            if not isinstance(data.get(group, {}) or {}, dict):
                raise ValueError(f"{label}: {group!r} must be an object of {group} settings")
    for key in ("env", "goal", "rule", "discovery", "seed", "budget"):
        v = getattr(args, key)
        if v is not None:
            data[key] = v
    if args.layout is not None:
        data.setdefault("env_options", {})["layout"] = args.layout
    if getattr(args, "hidden", None) is not None:
        from hrc.graphs.hidden import parse_hidden_arg
        data.setdefault("env_options", {})["hidden"] = parse_hidden_arg(args.hidden)
    groups = {g: dict(data.pop(g, {}) or {}) for g in GROUPS}
    valid = {f.name for f in fields(HRCConfig)}
    valid_in = {g: {f.name for f in fields(cls)} for g, cls in GROUPS.items()}

    def unknown(key: str, names: set[str], what: str = "setting") -> ValueError:
        if key in MOVED:
            return ValueError(f"unknown {what} {key!r}: this engine names it {MOVED[key]}")
        return ValueError(f"unknown {what} {key!r}; valid: {', '.join(sorted(names))}")

    for item in args.set:
        if "=" not in item:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        group, _, k = key.partition(".")
        if group in GROUPS and k:
            if k not in valid_in[group]:
                raise unknown(key, valid_in[group], f"{group} setting")
            groups[group][k] = _parse_value(value, key)
        elif key in GROUPS:
            # --set policy={"lr": 5e-4}: its settings join the group's, each checked by name
            parsed = _parse_value(value, key)
            if not isinstance(parsed, dict):
                raise ValueError(f"--set {key} must be an object of {key} settings, got {value!r}")
            bad = sorted(str(k) for k in parsed if k not in valid_in[key])
            if bad:
                raise ValueError(f"unknown {key} setting(s) {bad}; valid: {', '.join(sorted(valid_in[key]))}")
            groups[key].update(parsed)
        else:
            if key not in valid:
                raise unknown(key, valid)
            data[key] = _parse_value(value, key)
    data.update(groups)
    return HRCConfig.from_dict(data)


RESUME_FIXED = ("env", "goal", "layout", "hidden", "rule", "discovery", "seed", "config")
"""Options a resumed run cannot change: it continues with its checkpoint's configuration."""


def _check_probe_options(args) -> None:
    from hrc.limits import MAX_PROBES, check_count

    if args.max_probes is not None:
        check_count(args.max_probes, "--max-probes", MAX_PROBES)
    if args.budget is not None:
        check_count(args.budget, "--budget", MAX_PROBES)


def run_command(args) -> int:
    _check_probe_options(args)
    from hrc.engine.engine import HRCEngine
    from hrc.engine.recording import RunInterrupted, record_run
    from hrc.engine.runs import FolderLock, check_new_run_dir

    try:
        if args.resume:
            directory = Path(args.resume)
            _check_resume_options(args, directory)
            if args.budget is not None and args.budget <= 0:
                raise ValueError(f"--budget must be a positive number of system probes, got {args.budget}")
            if not directory.is_dir():
                raise FileNotFoundError(f"--resume {directory}: no such run folder")
            # Lock before reading: a checkpoint being written by another process is never half-read.
            with FolderLock(directory):
                engine = HRCEngine.load(directory)  # validates everything; nothing written yet
                if args.budget is not None:
                    engine.config.budget = args.budget
                if engine.finished:
                    print(f"hrc run: {directory} has already finished ({engine.state.finish_reason})", file=sys.stderr)
                    return 0
                summary = record_run(engine, directory, resume=True, max_probes=args.max_probes,
                                     progress=not args.quiet)
        else:
            if not args.out:
                raise ValueError("--out DIR is required (or --resume DIR)")
            directory = Path(args.out)
            check_new_run_dir(directory)   # refuse an existing run before any work starts
            config = build_config(args)
            engine = HRCEngine(config)     # validates the config, the world and the goal: nothing written yet
            summary = record_run(engine, directory, resume=False, max_probes=args.max_probes,
                                 progress=not args.quiet)
    except RunInterrupted as e:
        print(f"hrc run: stopped by {signal.Signals(e.signum).name} at a phase boundary; the checkpoint is saved. "
              f"Continue exactly where it stopped with: hrc run --resume {e.directory}", file=sys.stderr)
        return 128 + e.signum
    keys = ("finish_reason", "training_probes_to_success", "final_success", "training_probes", "wall_seconds")
    print(json.dumps({k: summary.get(k) for k in keys}))
    return 0


def _check_resume_options(args, directory: Path) -> None:
    """A resumed run continues in its own folder with its own configuration: refuse options it would ignore."""
    if args.out and Path(args.out).resolve() != directory.resolve():
        raise ValueError(f"--out {args.out} cannot be combined with --resume {directory}: a resumed run continues "
                         f"in its own folder (copy the folder first to continue it elsewhere)")
    given = [f"--{k}" for k in RESUME_FIXED if getattr(args, k, None) is not None] + (["--set"] if args.set else [])
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --resume {directory}: a resumed run "
                         "continues with its checkpoint's configuration (only --budget and --max-probes may change)")


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc.engine.cli run ...``: the engine's commands without the other packages' CLIs."""
    from hrc.cli import OneLineParser, guarded, split_debug

    argv, debug = split_debug(list(sys.argv[1:] if argv is None else argv))
    parser = OneLineParser(prog="hrc")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    register(sub)
    args = parser.parse_args(argv)
    return guarded(args.command, lambda: args.func(args), debug)  # the one CLI error boundary


if __name__ == "__main__":
    sys.exit(main())
