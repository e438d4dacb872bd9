"""Record a run with the engine's public API into a run directory (events.jsonl, curve.csv, summary.json).

    .venv/bin/python -m app.record_demo --env minicraft --rule hybrid --seed 0 --out assets/runs/minicraft-hybrid

This is how the shipped demo runs under ``assets/runs/`` were made; it writes through
:class:`hrc.engine.recording.HRCRunWriter`, as ``hrc run`` does, so the files have one layout. No checkpoint is written: the app only replays a recorded run, and the folder stays small.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPLAY_TRAJECTORIES = 3
"""Trajectories kept per sampling event for the replay slider (keeps the folder well under 2 MB)."""
STALL_EVENTS = 8
"""Stop recording when this many events in a row add no training probes (an engine that only
re-evaluates would otherwise fill the timeline); the summary says so."""


def record(env: str, rule: str, seed: int, budget: int, out: Path, goal: str | None = None,
           discovery: str = "ssd", verbose: bool = True, should_stop=None) -> dict:
    """Run the engine to its end and write the run folder; ``should_stop()`` ends it early."""
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.engine.recording import HRCRunWriter

    cfg = HRCConfig(env=env, rule=rule, seed=seed, budget=budget, goal=goal, discovery=discovery,
                    n_replay=REPLAY_TRAJECTORIES)
    engine = HRCEngine(cfg)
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
        return writer.summary(engine, stopped)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="minicraft")
    p.add_argument("--goal", default=None)
    p.add_argument("--rule", default="hybrid")
    p.add_argument("--discovery", default="ssd")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=int, default=500_000)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    s = record(a.env, a.rule, a.seed, a.budget, a.out, a.goal, a.discovery)
    print({k: v for k, v in s.items() if k not in ("config", "true_graph")})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
