"""A short HRC run on Crafter, goal collect_stone: probes, wall time, and whether success 0.5 was reached.

    .venv/bin/python benchmarks/bench_crafter_run.py                      # budget 300,000 probes (6 min)
    .venv/bin/python benchmarks/bench_crafter_run.py --budget 1000000 --name crafter_run_1m

``hrc run`` (rule hybrid, discovery SSD, seed 0) on ``crafter:goal=collect_stone`` with 64 × 64 worlds,
creatures on, 250-step episodes and 8 shared maps; the engine's defaults otherwise, except 16 worlds
stepped together and a level-0 replay of 100,000 transitions (the observation has 1252 floats with
the episode memory; the default 200,000 would hold 2 GB on a shared machine). The run folder goes to
a temporary directory (``--out`` keeps it); the figures, the learning curve and the graph the run
ended with go to benchmarks/results/crafter_run.json (``--name``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

RESULTS = ROOT / "benchmarks" / "results"
SPEC = "crafter:goal=collect_stone,size=64,worlds=8"
SEED = 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=300_000, help="training probes before stopping")
    ap.add_argument("--out", default=None, help="keep the run folder here (default: a temporary directory)")
    ap.add_argument("--name", default="crafter_run", help="results file benchmarks/results/NAME.json")
    args = ap.parse_args(argv)
    from hrc import provenance
    from hrc.cli import main as hrc_main
    from hrc.engine.metrics import SUCCESS_THRESHOLD

    record = provenance.start(argv)
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="crafter_run_")) / "run"
    command = ["run", "--env", SPEC, "--rule", "hybrid", "--discovery", "ssd", "--seed", str(SEED),
               "--budget", str(args.budget), "--set", "num_envs=16",
               "--set", "policy.replay_capacity=100000", "--quiet", "--out", str(folder)]
    t0 = time.perf_counter()
    rc = hrc_main(command)
    wall = time.perf_counter() - t0
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    with open(folder / "curve.csv", newline="", encoding="utf-8") as fh:
        curve = [{k: float(v) for k, v in row.items() if v not in ("", None) and _number(v)}
                 for row in csv.DictReader(fh)]
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text(encoding="utf-8").splitlines()]
    graphs = [e for e in events if e.get("kind") == "GraphUpdated"]
    reached = [r for r in curve if r.get("success", 0.0) >= SUCCESS_THRESHOLD]
    out = {"command": "hrc " + " ".join(command[:-1] + ["DIR"]), "exit_code": rc, "wall_seconds": wall,
           "budget": args.budget, "success_threshold": SUCCESS_THRESHOLD,
           "reached_success_threshold": bool(reached),
           "training_probes_to_threshold": reached[0].get("training_probes") if reached else None,
           "final_success": curve[-1].get("success") if curve else None,
           "finish_reason": summary.get("finish_reason"), "summary": summary, "curve": curve,
           "last_graph_event": graphs[-1] if graphs else None,
           "event_kinds": {k: sum(1 for e in events if e.get("kind") == k)
                           for k in sorted({e.get("kind") for e in events})},
           "provenance": provenance.finish(record)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{args.name}.json"
    path.write_text(json.dumps(out, indent=1, default=str) + "\n", encoding="utf-8")
    print(f"exit {rc}; {wall:.0f} s; success >= {SUCCESS_THRESHOLD}: {bool(reached)}; final success "
          f"{out['final_success']}; wrote {path.relative_to(ROOT)}")
    return 0


def _number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


if __name__ == "__main__":
    sys.exit(main())
