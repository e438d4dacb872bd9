"""Event streams of a few fixed runs, hashed: a refactor of the engine that keeps its defaults must
keep every hash (``--reference`` an earlier JSON of this script: each case is compared with it).

    .venv/bin/python benchmarks/bench_streams.py [--reference benchmarks/results/streams.json] [--cases tree,iron]
    .venv/bin/python benchmarks/bench_streams.py --check      # compare with results/streams.json, write nothing

Each case is one run to its end (the budgets keep the whole set to a few CPU minutes); the hash is
the SHA-256 of its events as JSON with the timing fields (``wall``, ``fit_seconds``) removed, so the
same code gives the same hash on any machine with the same library versions. What is hashed is the
events alone (choices, samplings, graphs, training results, evaluations, the end): no event carries
the configuration, so renaming or regrouping settings leaves a hash as it was, and a changed hash
always means a changed decision or count. ``--check`` exits 1 naming the cases whose hash differs
from the reference's. The cases cover the
event kinds and the loop's branches: a tree, Mini-Craft, Mini-Craft with a hidden EV (recoveries,
episode memory), the distractors8 recipe book (recoveries, set-asides), a generated world under
``reachable_training=on-demand`` and 2D-Minecraft iron (a budget-capped part).

Writes benchmarks/results/streams.json (hashes, event counts and kinds per case, with provenance:
commit, command, code version, load) and prints them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrc import provenance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "streams.json"
TIMINGS = ("wall", "fit_seconds")
CASES = {
    "tree": dict(env="tree:b=2,d=4,noise=0.1,seed=0", rule="hybrid", discovery="ssd", seed=0, budget=200_000),
    "minicraft": dict(env="minicraft", rule="hybrid", discovery="ssd", seed=0, budget=300_000),
    "minicraft-hidden-stone": dict(env="minicraft:hidden=stone", rule="hybrid", discovery="ssd", seed=0,
                                   budget=300_000),
    "distractors8": dict(env="recipes:hrc/data/hard/distractors8.json", rule="hybrid", discovery="ssd", seed=0,
                         budget=250_000),
    "generated5-on-demand": dict(env="generated:seed=5", rule="hybrid", discovery="ssd", seed=0, budget=200_000,
                                 reachable_training="on-demand"),
    "iron": dict(env="minecraft", goal="iron", rule="hybrid", discovery="ssd", seed=0, budget=150_000),
}


def stream_hash(config: dict) -> dict:
    from hrc.engine import HRCConfig, HRCEngine
    t = time.time()
    eng = HRCEngine(HRCConfig(**config))
    eng.run("end")
    events = [{k: v for k, v in e.to_dict().items() if k not in TIMINGS} for e in eng.events]
    digest = hashlib.sha256(json.dumps(events, sort_keys=True, default=str).encode()).hexdigest()[:16]
    return {"hash": digest, "events": len(events), "kinds": sorted({e["kind"] for e in events}),
            "seconds": round(time.time() - t, 1), "config": config}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default=",".join(CASES), help="comma list of case names")
    ap.add_argument("--reference", default=None, help="an earlier JSON of this script to compare with")
    ap.add_argument("--results", default=str(RESULTS))
    ap.add_argument("--check", action="store_true",
                    help="compare with --reference (default: the results file) and write nothing; exit 1 on a difference")
    args = ap.parse_args()
    if args.check and args.reference is None:
        args.reference = args.results
    names = [c for c in args.cases.split(",") if c]
    unknown = [c for c in names if c not in CASES]
    if unknown:
        ap.error(f"unknown cases {unknown}; known: {', '.join(CASES)}")
    record = provenance.start()
    reference = json.loads(Path(args.reference).read_text()) if args.reference else None
    cases = {}
    for name in names:
        cases[name] = stream_hash(CASES[name])
        if reference is not None and name in reference.get("cases", {}):
            ref = reference["cases"][name]
            cases[name]["reference"] = {"hash": ref["hash"],
                                        "code_version": reference["provenance"].get("code_version"),
                                        "same": ref["hash"] == cases[name]["hash"]}
        c = cases[name]
        print(f"{name:>24}: {c['hash']} ({c['events']} events, {c['seconds']} s)"
              + (f"  reference {'same' if c['reference']['same'] else 'DIFFERENT'}" if "reference" in c else ""),
              flush=True)
    if args.check:
        differ = [n for n, c in cases.items() if not c.get("reference", {}).get("same")]
        print("every hash is the reference's" if not differ else f"DIFFERENT from the reference: {', '.join(differ)}")
        return 1 if differ else 0
    out = {"cases": cases, "provenance": provenance.finish(record)}
    Path(args.results).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.results}; {provenance.describe(out['provenance'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
