"""``hrc baseline``: train one baseline and write a run directory that ``hrc compare`` reads."""

from __future__ import annotations

import argparse
import json

from hrc.baselines import ALGOS, BaselineConfig, run_baseline


def _probe_count(text: str) -> int:
    try:
        value = int(float(text))  # accept 2e6
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of probes, got {text!r}") from None
    return value


def register(sub) -> None:
    p = sub.add_parser(
        "baseline",
        help="train a baseline (cdhrl, ppo, dqn-her, hac) and write curve.csv / summary.json",
        description="Train a baseline on the same footing as `hrc run`: same env specs, seeds and "
                    "system-probe budget, same run-directory files.",
    )
    # No argparse `choices`: an unknown algo gets our own message naming the valid ones.
    p.add_argument("--algo", required=True, help=f"one of: {', '.join(ALGOS)}")
    p.add_argument("--env", default="minicraft", help="env spec (see `hrc envs`), default minicraft")
    p.add_argument("--goal", default=None, help="final-goal subgoal name (default: the env's goal)")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    p.add_argument("--budget", type=_probe_count, default=2_000_000,
                   help="training budget in system probes (default 2e6)")
    p.add_argument("--eval-every", type=_probe_count, default=None,
                   help="evaluate the final goal every N probes (default: budget/50, at least 1000)")
    p.add_argument("--eval-episodes", type=int, default=20, help="K episodes per evaluation (default 20)")
    p.add_argument("--stop-at-success", type=float, default=None,
                   help="stop once an evaluation reaches this success ratio")
    p.add_argument("--out", required=True, help="run directory to write")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_handle)


#: Default evaluations per run when --eval-every is not given, and the smallest spacing.
DEFAULT_EVALUATIONS = 50
MIN_EVAL_EVERY = 1_000


def _handle(args) -> int:
    eval_every = args.eval_every or max(MIN_EVAL_EVERY, args.budget // DEFAULT_EVALUATIONS)
    config = BaselineConfig(algo=args.algo, env=args.env, goal=args.goal, seed=args.seed,
                            budget=args.budget, eval_every=eval_every, eval_episodes=args.eval_episodes,
                            stop_at_success=args.stop_at_success)
    config.validate()
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        progress = tqdm(total=config.budget, unit="probe", unit_scale=True, desc=f"{config.algo}")
    try:
        summary = run_baseline(config, args.out, progress)
    finally:
        if progress is not None:
            progress.close()
    keys = ("algo", "env", "goal", "seed", "probes_to_success_0.5", "final_success",
            "training_probes", "wall_seconds")
    print(json.dumps({k: summary.get(k) for k in keys}))
    print(f"wrote {args.out}/ (curve.csv, summary.json, events.jsonl)")
    return 0
