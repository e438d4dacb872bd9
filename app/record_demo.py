"""Record a run with the engine's public API into a run directory (events.jsonl, curve.csv, summary.json).

    .venv/bin/python -m app.record_demo --env minicraft --rule hybrid --seed 0 --out assets/runs/minicraft-hybrid
    .venv/bin/python -m app.record_demo --shipped [NAME ...]     # re-record the shipped runs (all, or those named)

This is how the shipped demo runs under ``assets/runs/`` are made (:data:`SHIPPED`, today's defaults
for everything not listed there); it writes through :class:`hrc.engine.recording.HRCRunWriter`, as
``hrc run`` does, so the files have one layout. No checkpoint is written: the app only replays a
recorded run, and the folder stays small.

How the hybrid vs random pairs are chosen (stated here so nobody picks them by their outcome): a pair
is rule hybrid and rule random on the same world and seed, on worlds where the choice of intervention
can matter, i.e. some choice has several candidates of which only some are on the goal's ancestry:
2D-Minecraft iron (the app's default; silver ore and the diamond branch are off iron's ancestry), a
tree with branching 3 (two of every three siblings are off the goal's ancestry) and a 20-node
semi-ER world. Seed 0 for each; the tree records in seconds, so seeds 1 and 2 are shipped too. Every
pair is shipped as it came out: where the two rules made the same choices (a blind phase decides them
alike), the app's Compare says so.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPLAY_TRAJECTORIES = 3
"""Trajectories kept per sampling event for the replay slider (keeps the folder well under 2 MB)."""
FRAME_FILE = "world.png"
"""The world's own picture at the run's start, kept beside a run whose replay has no grid to draw
(Crafter's replay keeps actions and achievements only); the Explore world panel shows it."""
FRAME_WORLDS = ("crafter",)
STALL_EVENTS = 8
"""Stop recording when this many events in a row add no training probes (an engine that only
re-evaluates would otherwise fill the timeline); the summary says so."""


def record(env: str, rule: str, seed: int, budget: int, out: Path, goal: str | None = None,
           discovery: str = "ssd", verbose: bool = True, should_stop=None, settings: dict | None = None) -> dict:
    """Run the engine to its end and write the run folder; ``should_stop()`` ends it early.

    ``settings`` are further engine settings (HRCConfig fields, ``policy`` as a dict of its own),
    for a world whose benchmark command sets them (Crafter's ``num_envs`` and replay capacity)."""
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.engine.recording import HRCRunWriter

    cfg = HRCConfig.from_dict(dict(settings or {}, env=env, rule=rule, seed=seed, budget=budget, goal=goal,
                                   discovery=discovery, n_replay=REPLAY_TRAJECTORIES))
    engine = HRCEngine(cfg)
    frame = engine.render() if env.startswith(FRAME_WORLDS) else None
    stalled, last_training, stopped = 0, -1, None
    with HRCRunWriter(out) as writer:
        while not engine.finished:
            d = writer.event(engine.step())
            training = d["probes_by_phase"]["training"] + d["probes_by_phase"]["sampling"]
            stalled = stalled + 1 if training == last_training else 0
            last_training = training
            if stalled >= STALL_EVENTS:
                stopped = f"recording stopped after {STALL_EVENTS} events without new training probes"
                break
            if verbose:
                print(f"{d['kind']:<20} it {d['iteration']:>3}  probes {d['probes']:>9,}", file=sys.stderr)
            if should_stop is not None and should_stop():
                stopped = "stopped by the user"
                break
        summary = writer.summary(engine, stopped)
    if frame is not None:
        save_frame(frame, Path(out) / FRAME_FILE)
    return summary


def save_frame(frame, path: Path) -> None:
    """Write an RGB frame as a PNG, scaled up 4× by whole pixels (Crafter draws 64 × 64)."""
    import numpy as np
    from PIL import Image

    img = np.asarray(frame, dtype=np.uint8).repeat(4, axis=0).repeat(4, axis=1)
    Image.fromarray(img).save(path, optimize=True)


SHIPPED: dict[str, dict] = {
    "minecraft-iron-hybrid": dict(env="minecraft", goal="iron", rule="hybrid", seed=0, budget=2_000_000),
    "minecraft-iron-random": dict(env="minecraft", goal="iron", rule="random", seed=0, budget=2_000_000),
    "minicraft-hybrid": dict(env="minicraft", rule="hybrid", seed=0, budget=500_000),
    "semi-er20-hybrid": dict(env="semi-er:n=20,c=0.5", rule="hybrid", seed=0, budget=800_000),
    "semi-er20-random": dict(env="semi-er:n=20,c=0.5", rule="random", seed=0, budget=800_000),
    **{f"tree-{rule}{'' if seed == 0 else f'-s{seed}'}": dict(env="tree:b=3,d=3", rule=rule, seed=seed,
                                                           budget=800_000)
       for seed in (0, 1, 2) for rule in ("hybrid", "random")},
    # The command of benchmarks/results/crafter_run.json (needs the crafter extra): minutes on 2 cores.
    "crafter-stone-hybrid": dict(env="crafter:goal=collect_stone,size=64,worlds=8", rule="hybrid", seed=0,
                                 budget=300_000,
                                 settings={"num_envs": 16, "policy": {"replay_capacity": 100_000}}),
}
"""The shipped runs under ``assets/runs/``: folder name → what :func:`record` is given (the rule of the
pairs is in the module docstring)."""


def record_shipped(names: list[str], root: Path) -> dict[str, float]:
    """Record the named shipped runs (all when empty) one after another into ``root``/NAME; returns the
    wall seconds each took."""
    import time

    unknown = sorted(set(names) - set(SHIPPED))
    if unknown:
        raise SystemExit(f"unknown shipped run(s) {', '.join(unknown)}; valid: {', '.join(SHIPPED)}")
    took = {}
    for name in names or list(SHIPPED):
        t0 = time.perf_counter()
        record(out=root / name, verbose=False, **SHIPPED[name])
        took[name] = round(time.perf_counter() - t0, 1)
        print(f"{name}: {took[name]} s", file=sys.stderr)
    return took


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shipped", nargs="*", metavar="NAME",
                   help="re-record the shipped runs (all, or the names given) under --root, one at a time")
    p.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1] / "assets" / "runs",
                   help="where --shipped writes (default: assets/runs)")
    p.add_argument("--env", default="minicraft")
    p.add_argument("--goal", default=None)
    p.add_argument("--rule", default="hybrid")
    p.add_argument("--discovery", default="ssd")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=int, default=500_000)
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    if a.shipped is not None:
        record_shipped(a.shipped, a.root)
        return 0
    if a.out is None:
        p.error("--out is required (or --shipped)")
    s = record(a.env, a.rule, a.seed, a.budget, a.out, a.goal, a.discovery)
    print({k: v for k, v in s.items() if k not in ("config", "true_graph")})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
