"""A compact trace of one engine run (for diagnosing where a hidden-EV run loses).

    .venv/bin/python benchmarks/trace_hidden.py --env minicraft --hidden stone --seed 0 --budget 100000 [--set k=v ...]

Prints one line per event: discovered edges and reachable set, training ratios, sampling
stats (reached_all, transitions), recoveries, evaluations, the finish reason; then the
probes to goal success 0.5 and the load average before/after.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hrc.engine import HRCConfig, HRCEngine  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--env", default="minicraft")
    ap.add_argument("--goal")
    ap.add_argument("--hidden")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=int, default=100_000)
    ap.add_argument("--set", action="append", default=[], help="HRCConfig field=value (ints/floats/strings; ranking.X, recovery.X, "
                                                                    "policy.X in groups)")
    ap.add_argument("--quiet", action="store_true", help="only the summary line")
    a = ap.parse_args()
    opts = {}
    if a.hidden:
        try:
            opts["hidden"] = float(a.hidden)
        except ValueError:
            opts["hidden"] = a.hidden.split("+")
    settings: dict = {}
    for kv in a.set:
        k, v = kv.split("=", 1)
        try:
            v = json.loads(v)
        except json.JSONDecodeError:
            pass
        group, _, name = k.rpartition(".")   # ranking.X, recovery.X, policy.X: into the group's object
        (settings.setdefault(group, {}) if group else settings)[name] = v
    load0 = os.getloadavg()
    eng = HRCEngine(HRCConfig.from_dict({**settings, "env": a.env, "goal": a.goal, "env_options": opts,
                                         "seed": a.seed, "budget": a.budget, "rule": "hybrid", "discovery": "ssd"}))
    first05 = None
    while not eng.finished:
        d = eng.step().to_dict()
        k, p = d["kind"], d["probes"]
        if k == "Evaluated" and d["success"] >= 0.5 and first05 is None:
            first05 = sum(v for k2, v in d["probes_by_phase"].items() if k2 != "evaluation")  # system probes
        if a.quiet:
            continue
        if k == "GraphUpdated":
            print(p, "GRAPH", [f"{s}>{t}" for s, t in d["edges"]], "reach", d["reachable"], "shd_m",
                  d["shd_marginalised"].get("shd"))
        elif k == "SubgoalsTrained":
            print(p, "TRAIN", [(r["subgoal"], r["attempts"], round(r["success"], 2)) for r in d["results"]],
                  "CS", d["controllable"])
        elif k == "InterventionSampled":
            print(p, "SAMPLE", d["intervention_set"], "reached_all", d["reached_all"], "/", d["trajectories"],
                  "trans", d["transitions"])
        elif k == "InterventionChosen":
            print(p, "CHOSE", d["chosen"])
        elif k == "RecoveryStarted":
            print(p, "RECOVER", d["subgoals"], "held", d["held"], "trans", d["transitions"])
        elif k == "Evaluated":
            print(p, "EVAL", round(d["success"], 2))
        elif k == "Finished":
            print(p, "FINISHED", d["reason"])
    print(json.dumps({"env": a.env, "hidden": a.hidden, "seed": a.seed, "budget": a.budget, "set": a.set,
                      "finish": eng.state.finish_reason, "probes": sum(eng.state.probes[k] for k in ("sampling", "exploration", "training")),
                      "probes_to_0.5": first05, "success": round(eng.state.success, 3), "wall": round(eng.wall, 1),
                      "load_before": [round(x, 2) for x in load0], "load_after": [round(x, 2) for x in os.getloadavg()]}))


if __name__ == "__main__":
    main()
