"""Record a run with the engine's public API into a run directory (events.jsonl, curve.csv, summary.json).

    .venv/bin/python -m app.record_demo --env minicraft --rule hybrid --seed 0 --out assets/runs/minicraft-hybrid

This is how the shipped demo runs under ``assets/runs/`` were made (``hrc run`` writes the same
files). No checkpoint is written: the app only replays a recorded run, and the folder stays small.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPLAY_TRAJECTORIES = 3
"""Trajectories kept per sampling event for the replay slider (keeps the folder well under 2 MB)."""
STALL_EVENTS = 8
"""Stop recording when this many events in a row add no training probes (an engine that only
re-evaluates would otherwise fill the timeline); the summary says so."""


def record(env: str, rule: str, seed: int, budget: int, out: Path, goal: str | None = None,
           discovery: str = "ssd", verbose: bool = True, should_stop=None) -> dict:
    """Run the engine to its end and write the run folder; ``should_stop()`` ends it early."""
    from dataclasses import asdict

    from hrc.engine import HRCConfig, HRCEngine
    from hrc.engine.runs import RunWriter, curve_summary

    cfg = HRCConfig(env=env, rule=rule, seed=seed, budget=budget, goal=goal, discovery=discovery,
                    n_replay=REPLAY_TRAJECTORIES)
    engine = HRCEngine(cfg)
    t0 = time.perf_counter()
    stalled, last_training, stopped = 0, -1, None
    with RunWriter(out) as writer:
        while not engine.finished:
            ev = engine.step()
            d = writer.event(ev)
            training = d["probes_by_phase"]["training"] + d["probes_by_phase"]["sampling"]
            stalled = stalled + 1 if training == last_training else 0
            last_training = training
            if stalled >= STALL_EVENTS:
                stopped = f"recording stopped after {STALL_EVENTS} events without new training probes"
                break
            if d["kind"] == "Evaluated":
                writer.curve_point(d["probes"], d["training_probes"], d["success"])
            if verbose:
                print(f"{d['kind']:<20} it {d['iteration']:>3}  probes {d['probes']:>9,}", file=sys.stderr)
            if should_stop is not None and should_stop():
                stopped = "stopped by the user"
                break
        import pandas as pd
        curve = pd.read_csv(out / "curve.csv")
        summary = {"name": out.name, "config": asdict(cfg), "finish_reason": engine.finish_reason or stopped,
                   "wall_seconds": round(time.perf_counter() - t0, 1), "events": len(engine.events),
                   "true_graph": engine.true_graph.to_dict(), **curve_summary(curve)}
        writer.write_summary(summary)
    return summary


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
