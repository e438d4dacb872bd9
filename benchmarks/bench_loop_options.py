"""A loop option against the default, paired by seed (a named option becomes a default
only if it wins the targeting benchmark).

    .venv/bin/python benchmarks/bench_loop_options.py --set reachable_training=on-demand \
        --worlds "recipes:hrc/data/hard/distractors8.json" --rules hybrid --seeds 0-7 \
        --baseline benchmarks/results/targeting_suite8_runs --out benchmarks/results/on_demand_runs \
        --results benchmarks/results/loop_option_on_demand.json [--workers 1] [--report-only]

Runs ``hrc sweep`` with the option (``--set``, resumable: finished runs of the same configuration
and code version are kept, run folders of other code are run again) into ``--out``,
then reads that table and the baseline sweep's (``--baseline``: a folder ``hrc sweep`` or
``bench_targeting.py`` wrote with the defaults, the same budget and seeds) and reports, per world
and rule, the mean training probes to success 0.5 with and without the option, their paired ratio
with a 95 % bootstrap interval over seeds, the ratio against the baseline's ``random`` runs when
there are some, interventions off the goal's ancestry and final success. A run that never reached
0.5 counts at the budget (said so in the JSON). Writes ``--results`` (with ``provenance`` and
every run's configuration and code version, ``runs_provenance``) and prints it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_targeting import paired_ratio  # noqa: E402
from hrc.sweep import SweepSpec, read_sweep, run_sweep  # noqa: E402
from hrc import provenance  # noqa: E402
from hrc.cli_lists import seed_list  # noqa: E402

SEED = 0  # the bootstrap's generator


def at_budget(df, budget: int) -> dict[int, float]:
    """Training probes to success 0.5 per seed, a run that never reached it at the budget."""
    return {int(s): (float(p) if not math.isnan(p) else float(budget))
            for s, p in zip(df["seed"], df["probes_to_success"])}


def compare(option, baseline, worlds, rules, budget: int) -> dict:
    rng = np.random.default_rng(SEED)
    out = {}
    for world in worlds:
        for rule in rules:
            mine = option[(option["world"] == world) & (option["rule"] == rule)]
            base = baseline[(baseline["world"] == world) & (baseline["rule"] == rule)]
            rand = baseline[(baseline["world"] == world) & (baseline["rule"] == "random")]
            a, b, r = at_budget(mine, budget), at_budget(base, budget), at_budget(rand, budget)
            seeds = sorted(set(a) & set(b))
            row = {"seeds": seeds, "with_option": [a[s] for s in seeds], "default": [b[s] for s in seeds],
                   "unfinished_with_option": sorted(int(s) for s in mine.loc[~mine["reached"], "seed"]),
                   "unfinished_default": sorted(int(s) for s in base.loc[~base["reached"], "seed"]),
                   "off_ancestry_with_option": int(mine["off_ancestry"].sum()),
                   "off_ancestry_default": int(base.loc[base["seed"].isin(seeds), "off_ancestry"].sum()),
                   "min_final_success_with_option": float(mine["final_success"].min()) if len(mine) else None}
            if seeds:
                x, y = np.array(row["with_option"]), np.array(row["default"])
                row.update(mean_with_option=float(x.mean()), mean_default=float(y.mean()),
                           option_over_default=paired_ratio(x, y, rng))
                both = sorted(set(a) & set(r))
                if both:
                    row["option_over_random"] = paired_ratio(np.array([a[s] for s in both]),
                                                             np.array([r[s] for s in both]), rng)
                    row["default_over_random"] = paired_ratio(np.array([b[s] for s in both]),
                                                              np.array([r[s] for s in both]), rng)
            out[f"{world} | {rule}"] = row
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", required=True)
    p.add_argument("--worlds", required=True, help="';'-separated world specs")
    p.add_argument("--rules", default="hybrid")
    p.add_argument("--seeds", default="0-7")
    p.add_argument("--budget", type=int, default=2_000_000)
    p.add_argument("--baseline", required=True, help="sweep folder run with the defaults")
    p.add_argument("--out", required=True, help="sweep folder for the runs with the option")
    p.add_argument("--results", required=True, help="JSON path")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--report-only", action="store_true", help="read the folders, run nothing")
    a = p.parse_args()
    worlds = [w for w in a.worlds.split(";") if w]
    rules = [r for r in a.rules.split(",") if r]
    seeds = seed_list(a.seeds)
    record, t0 = provenance.start(), time.time()
    if not a.report_only:
        # stale="rerun": a run folder of other code is run again (hrc.sweep.runner's reuse rule)
        run_sweep(SweepSpec(worlds=worlds, rules=rules, seeds=seeds, budget=a.budget, settings=tuple(a.set)),
                  a.out, workers=a.workers, stale="rerun")
    option, baseline = read_sweep(a.out), read_sweep(a.baseline)
    folders = {f"{name}/{r}": d for name, t in (("option", option), ("baseline", baseline))
               for r, d, w in zip(t["run"], t["run_dir"], t["world"]) if w in worlds}
    result = {"provenance": None, "settings": a.set, "worlds": worlds, "rules": rules, "seeds": list(seeds),
              "budget": a.budget, "baseline": a.baseline, "out": a.out,
              "note": "probes = training probes to the first evaluation with success >= 0.5; a run that never "
                      "reached it counts at the budget",
              "per_world_rule": compare(option, baseline, worlds, rules, a.budget),
              "runs_provenance": provenance.records_for_folders(folders),
              "wall_seconds_this_call": time.time() - t0}
    result["provenance"] = provenance.finish(record)
    Path(a.results).write_text(json.dumps(result, indent=1) + "\n")
    for key, row in result["per_world_rule"].items():
        if "mean_with_option" not in row:
            print(f"{key}: no paired seeds yet")
            continue
        r = row["option_over_default"]
        ci = f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]" if r["ci95"] else ""
        print(f"{key}: with {' '.join(a.set)} {row['mean_with_option']:,.0f} vs default {row['mean_default']:,.0f} "
              f"= {r['ratio']:.2f} {ci} ({r['pairs']} pairs); off the ancestry {row['off_ancestry_with_option']} "
              f"vs {row['off_ancestry_default']}")
        for k in ("option_over_random", "default_over_random"):
            if k in row:
                q = row[k]
                print(f"  {k}: {q['ratio']:.2f} [{q['ci95'][0]:.2f}, {q['ci95'][1]:.2f}]" if q["ci95"] else
                      f"  {k}: {q['ratio']:.2f}")
    print(f"wrote {a.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
