"""Benchmark of the blind phase on generated crafting worlds: a loop variant against the published
rules, on the development family (to choose) or the evaluation family (to report, run once).

Worlds are ``generated:seed=K`` (hrc.envs.generated): ``--family dev`` takes development seeds
0..N-1, ``--family eval`` the first N specs of ``EVALUATION_FAMILY`` (seeds 1000-1039). Methods
and settings are chosen on ``dev`` only; ``eval`` is run once per landing for the report.

Each variant is one ``hrc sweep`` (rules hybrid, random and oracle-hybrid; ``--set`` gives the
variant's settings to every rule alike, so oracle-hybrid stays hybrid on the true graph and random
runs the same loop). A sweep folder is resumable: run the same command again.

Reported per variant (paired by world and seed):

* the geometric mean of hybrid/random training probes to success 0.5 (a run that never got
  there counts at the budget, a lower bound, and is listed), with a bootstrap interval over the
  (world, seed) pairs;
* on the worlds where oracle-hybrid ≤ 0.8 × random (targeting can matter there): the share of the
  random → oracle-hybrid gap that hybrid closes, sum over pairs of (random − hybrid) / sum of
  (random − oracle), and hybrid's interventions off the goal's ancestry against random's;
* the blind phase (hrc.engine.blind_phase): the share of probes and of choices before the goal
  first appeared in D, and the training probes spent on subgoals off the ancestry before/after.

``--from-sweeps NAME=DIR ...`` summarises sweep folders already filled (by this script or by
``hrc sweep``) without running anything; the JSON then lists each run's recorded code version,
so a reader sees which code made each figure.

Usage:
  python benchmarks/bench_pregoal.py --family dev --worlds 4 --seeds 0 --name base
  python benchmarks/bench_pregoal.py --family dev --worlds 4 --seeds 0 --name on-demand --set reachable_training=on-demand
  python benchmarks/bench_pregoal.py --family dev --worlds 4 --name blind --rules hybrid --set ranking.blind_samplings=1
  python benchmarks/bench_pregoal.py --from-sweeps base=DIR1 on-demand=DIR2 "hybrid-only=DIR3+DIR2" --results ...
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrc import provenance  # noqa: E402
from hrc.cli_lists import seed_list  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
RULES = ("hybrid", "random", "oracle-hybrid")
BOOTSTRAP = 10_000
BLIND_COLUMNS = ("probes_until_goal_seen", "training_probes", "choices", "choices_until_goal_seen",
                 "off_ancestry_before_goal_seen", "off_ancestry_after_goal_seen",
                 "training_probes_off_ancestry_before", "training_probes_off_ancestry_after")
"""The sweep table's blind-phase columns (hrc.engine.blind_phase), empty in borrowed rows."""
TARGETING_MATTERS = 0.8          # oracle-hybrid ≤ 0.8 × random: the worlds where targeting can matter


def family_worlds(family: str, n: int) -> list[str]:
    from hrc.envs.generated import DEVELOPMENT_SEEDS, EVALUATION_FAMILY
    if family == "dev":
        return [f"generated:seed={s}" for s in list(DEVELOPMENT_SEEDS)[:n]]
    if family == "eval":
        return list(EVALUATION_FAMILY)[:n]
    raise ValueError(f"unknown family {family!r}; valid: dev, eval")


def geometric_mean(log_ratios, rng: np.random.Generator) -> dict:
    """exp(mean log ratio) over pairs, with a 95 % bootstrap interval over the pairs (None below 2)."""
    x = np.asarray(log_ratios, dtype=float)
    out = {"geometric_mean": float(np.exp(x.mean())) if len(x) else None, "pairs": int(len(x)), "ci95": None}
    if len(x) >= 2:
        idx = rng.integers(0, len(x), (BOOTSTRAP, len(x)))
        means = np.exp(x[idx].mean(1))
        out["ci95"] = [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]
    return out


def world_traits(world: str) -> dict | None:
    """What a crafting world's structure says, for slicing the family (never used by a run): the
    size of the goal's ancestry, whether an OR is on it, and how many distractors need an ancestor.
    None for a world that is not a recipe book (its pairs join only the targeting slices)."""
    from hrc.envs.generated import world_roles
    from hrc.envs.specs import book_for, parse_env_spec
    from hrc.graphs import OR
    try:
        spec = parse_env_spec(world)
        if spec.kind not in ("generated", "recipes", "minecraft", "minicraft"):
            return None
        book = book_for(spec)
    except (ValueError, OSError):
        return None
    roles = world_roles(book)
    g = book.subgoal_graph()
    return {"ancestry": len(roles["ancestry"]),
            "or_on_ancestry": any(g.types[g.names.index(n)] == OR for n in roles["ancestry"] if n in g.names),
            "needs_ancestor": len(roles["needs_ancestor"])}


def slices(per_pair: list[dict], rng: np.random.Generator) -> dict:
    """hybrid / random on slices of the family: where targeting can matter or not, an OR on the goal's
    ancestry or not, a small or large ancestry (split at the family's median), distractors that need
    an ancestor or none. A slice is significantly worse when its whole interval lies above 1."""
    if not per_pair:
        return {}
    traits = {p["world"]: world_traits(p["world"]) for p in per_pair}
    known = [t for t in traits.values() if t is not None]
    tests = {
        "targeting matters (oracle ≤ 0.8 × random)": lambda p, t: p.get("targeting_matters", False),
        "targeting cannot matter": lambda p, t: not p.get("targeting_matters", False),
    }
    if known:
        median = float(np.median([t["ancestry"] for t in known]))
        tests.update({
            "an OR on the ancestry": lambda p, t: t is not None and t["or_on_ancestry"],
            "AND-only ancestry": lambda p, t: t is not None and not t["or_on_ancestry"],
            f"ancestry ≤ {median:g} items": lambda p, t: t is not None and t["ancestry"] <= median,
            f"ancestry > {median:g} items": lambda p, t: t is not None and t["ancestry"] > median,
            "distractors need an ancestor": lambda p, t: t is not None and t["needs_ancestor"] > 0,
            "no distractor needs an ancestor": lambda p, t: t is not None and t["needs_ancestor"] == 0,
        })
    out = {}
    for name, keep in tests.items():
        part = [p for p in per_pair if keep(p, traits[p["world"]])]
        geo = geometric_mean([math.log(p["hybrid"] / p["random"]) for p in part], rng)
        geo["significantly_worse"] = bool(geo["ci95"] and geo["ci95"][0] > 1)
        out[name] = geo
    return out


def versus(variants: dict, reference: str, rng: np.random.Generator) -> dict:
    """Each variant's hybrid against the reference variant's (the published loop's) hybrid and random,
    paired by (world, seed): whether the variant beats the loop it would replace, not only its own
    random runs (a variant can lower hybrid / random by slowing random down)."""
    out = {}
    ref = variants.get(reference, {}).get("probes", {})
    for name, v in variants.items():
        if name == reference:
            continue
        mine = v.get("probes", {}).get("hybrid", {})
        for rule in ("hybrid", "random"):
            theirs = ref.get(rule, {})
            common = sorted(set(mine) & set(theirs))
            if common:
                out[f"{name} hybrid / {reference} {rule}"] = geometric_mean(
                    [math.log(mine[k] / theirs[k]) for k in common], rng)
    return out


def _probes(row, budget: int) -> tuple[float, bool]:
    p = row["probes_to_success"]
    reached = bool(row["reached"])
    return (float(p) if reached else float(budget)), reached


def summarize(table, budget: int, rng: np.random.Generator) -> dict:
    """The figures of one variant's sweep table (a DataFrame from hrc.sweep.read_sweep)."""
    by = {(r["world"], int(r["seed"]), r["rule"]): r for _, r in table.iterrows()}
    pairs = sorted({(w, s) for (w, s, rule) in by if rule == "hybrid" and (w, s, "random") in by})
    log_ratio, unfinished = [], []
    gap = {"hybrid_saved": 0.0, "oracle_saved": 0.0, "pairs": 0, "off_hybrid": 0, "off_random": 0}
    per_pair = []
    for w, s in pairs:
        h, r = by[(w, s, "hybrid")], by[(w, s, "random")]
        ph, okh = _probes(h, budget)
        pr, okr = _probes(r, budget)
        unfinished += [f"{w} {rule} seed {s}" for rule, ok in (("hybrid", okh), ("random", okr)) if not ok]
        log_ratio.append(math.log(ph / pr))
        o = by.get((w, s, "oracle-hybrid"))
        po = _probes(o, budget)[0] if o is not None else None
        entry = {"world": w, "seed": s, "hybrid": ph, "random": pr, "oracle_hybrid": po,
                 "hybrid_over_random": ph / pr, "off_ancestry": {"hybrid": int(h["off_ancestry"]),
                                                                 "random": int(r["off_ancestry"])}}
        if o is not None and po <= TARGETING_MATTERS * pr:
            gap["hybrid_saved"] += pr - ph
            gap["oracle_saved"] += pr - po
            gap["pairs"] += 1
            gap["off_hybrid"] += int(h["off_ancestry"])
            gap["off_random"] += int(r["off_ancestry"])
            entry["targeting_matters"] = True
        per_pair.append(entry)
    geo = geometric_mean(log_ratio, rng)
    probes = {}
    for (w, sd, rule), row in by.items():
        probes.setdefault(rule, {})[f"{w}|{sd}"] = _probes(row, budget)[0]
    closes = gap["hybrid_saved"] / gap["oracle_saved"] if gap["oracle_saved"] > 0 else None
    blind = {}
    for rule, part in table.groupby("rule"):
        known = part[part["probes_until_goal_seen"].notna() & part["training_probes"].notna()]
        choices = part["choices"].sum()
        blind[rule] = {
            "probes_share_before_goal_seen": float(known["probes_until_goal_seen"].sum()
                                                   / known["training_probes"].sum()) if len(known) else None,
            "choices_share_before_goal_seen": float(part["choices_until_goal_seen"].sum() / choices)
            if choices else None,
            "off_ancestry_before_goal_seen": int(part["off_ancestry_before_goal_seen"].fillna(0).sum()),
            "off_ancestry_after_goal_seen": int(part["off_ancestry_after_goal_seen"].fillna(0).sum()),
            "training_probes_off_ancestry_before": int(part["training_probes_off_ancestry_before"].fillna(0).sum()),
            "training_probes_off_ancestry_after": int(part["training_probes_off_ancestry_after"].fillna(0).sum()),
            "mean_probes_to_success": float(np.mean([_probes(r, budget)[0] for _, r in part.iterrows()])),
            "runs": int(len(part)),
        }
    return {"hybrid_over_random": geo, "unfinished": unfinished, "probes": probes,
            "slices": slices(per_pair, rng),
            "gap_closed": {"share": closes, "pairs": gap["pairs"],
                           "off_ancestry_hybrid_over_random": gap["off_hybrid"] / gap["off_random"]
                           if gap["off_random"] else None},
            "blind_phase": blind, "per_pair": per_pair}


def borrowed_rows(ref: str):
    """``PATH:VARIANT``: the per-pair runs of a variant in an earlier results JSON of this script, as sweep
    rows (world, seed, rule, probes to success, reached, off-ancestry interventions), so a variant that
    changes only hybrid can be paired with runs whose folders are gone. The JSON's own provenance says
    which code made them; the blind-phase columns are left empty (they are not kept per run there)."""
    import pandas as pd

    path, _, name = ref.rpartition(":")
    old = json.loads(Path(path).read_text())
    variant = old["variants"][name]
    budget = old["budget"]
    rows = []
    for p in variant["per_pair"]:
        for rule, key in (("hybrid", "hybrid"), ("random", "random"), ("oracle-hybrid", "oracle_hybrid")):
            probes = p.get(key)
            if probes is None:
                continue
            reached = probes < budget
            rows.append({"world": p["world"], "seed": int(p["seed"]), "rule": rule,
                         "probes_to_success": probes if reached else None, "reached": reached,
                         "off_ancestry": p["off_ancestry"].get(rule, 0),
                         "run": f"{path}:{name}/{p['world']}/{rule}/seed{p['seed']}", "run_dir": None,
                         **{c: float("nan") for c in BLIND_COLUMNS}})
    return pd.DataFrame(rows)


def read_variant(folders: str):
    """The sweep table of ``DIR`` or of ``DIR+DIR...`` (a part ``json:PATH:VARIANT`` borrows an earlier
    JSON's runs, :func:`borrowed_rows`): a later part adds only the (world, seed, rule) rows the earlier ones lack (a variant that changes only hybrid borrows the other rules' runs from the
    sweep of the loop it shares with them)."""
    import pandas as pd
    from hrc.sweep import read_sweep

    tables = [borrowed_rows(d[len("json:"):]) if d.startswith("json:") else read_sweep(Path(d))
              for d in folders.split("+")]
    out = tables[0]
    for t in tables[1:]:
        have = set(zip(out["world"], out["seed"], out["rule"]))
        extra = t[[k not in have for k in zip(t["world"], t["seed"], t["rule"])]]
        out = pd.concat([out, extra], ignore_index=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", default="dev", choices=("dev", "eval"))
    ap.add_argument("--worlds", type=int, default=None, help="how many worlds (default: dev 8, eval all 40)")
    ap.add_argument("--offset", type=int, default=0,
                    help="skip the family's first K worlds (a later call fills the family further in its order)")
    ap.add_argument("--seeds", type=seed_list, default=(0,), help="run seeds (default 0)")
    ap.add_argument("--budget", type=int, default=1_500_000)
    ap.add_argument("--name", default="base", help="the variant's name in the JSON")
    ap.add_argument("--set", action="append", default=[], help="an HRCConfig field for every rule (KEY=VALUE)")
    ap.add_argument("--rules", default=",".join(RULES),
                    help="rules to run (default all three); a variant that changes only hybrid runs hybrid alone "
                         "and borrows the others with --from-sweeps NAME=DIR+BASEDIR")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default=None, help="sweep folder (default benchmarks/results/pregoal_<family>_<name>_runs)")
    ap.add_argument("--from-sweeps", nargs="*", default=None, metavar="NAME=DIR[+DIR...]",
                    help="summarise these filled sweep folders instead of running (DIR+DIR: rows of the first, "
                         "then the rows the first lacks from the next)")
    ap.add_argument("--label", action="append", default=[], metavar="NAME=TEXT",
                    help="with --from-sweeps: what each variant's sweeps ran (its settings), shown in the table")
    ap.add_argument("--reference", default="base", help="the variant every other one is compared with "
                    "(its hybrid and random runs, paired by world and seed)")
    ap.add_argument("--results", default=None, help="JSON to write (default benchmarks/results/pregoal_<family>.json)")
    args = ap.parse_args()

    record = provenance.start()
    rng = np.random.default_rng(0)
    results_path = Path(args.results or RESULTS / f"pregoal_{args.family}.json")
    old = json.loads(results_path.read_text()) if results_path.exists() else {}
    variants = dict(old.get("variants", {}))
    if args.from_sweeps is not None:
        folders = dict(item.split("=", 1) for item in args.from_sweeps)
    else:
        from hrc.sweep import SweepSpec, run_sweep
        count = args.worlds or (8 if args.family == "dev" else 40)
        worlds = family_worlds(args.family, args.offset + count)[args.offset:]
        out = Path(args.out or RESULTS / f"pregoal_{args.family}_{args.name}_runs")
        rules = tuple(r for r in args.rules.split(",") if r)
        unknown = sorted(set(rules) - set(RULES))
        if unknown or not rules:
            raise SystemExit(f"--rules: unknown rule(s) {', '.join(unknown) or '(none given)'}; valid: {', '.join(RULES)}")
        spec = SweepSpec(worlds=tuple(worlds), rules=rules, seeds=tuple(args.seeds), budget=args.budget,
                         settings=tuple(args.set))
        run_sweep(spec, out, workers=args.workers, stale="rerun")
        folders = {args.name: str(out)}
    for name, folder in folders.items():
        table = read_variant(str(folder))
        summary = summarize(table, args.budget, rng)
        summary["folder"] = str(folder)
        summary["settings"] = list(args.set) if args.from_sweeps is None else None
        summary["label"] = dict(item.split("=", 1) for item in args.label).get(name)
        summary["runs_provenance"] = provenance.records_for_folders(
            {r: d for r, d in zip(table["run"], table["run_dir"]) if d is not None})
        borrowed = [part[len("json:"):] for part in str(folder).split("+") if part.startswith("json:")]
        if borrowed:   # whose runs they are: the earlier JSON's own record of its code and command
            summary["borrowed"] = {ref: {k: json.loads(Path(ref.rpartition(":")[0]).read_text())["provenance"].get(k)
                                         for k in ("commit", "command", "code_version", "started_at")}
                                   for ref in borrowed}
        variants[name] = summary
        geo = summary["hybrid_over_random"]
        print(f"{name}: hybrid/random geometric mean {geo['geometric_mean']} "
              f"(95 % {geo['ci95']}) over {geo['pairs']} pairs; gap closed {summary['gap_closed']}")
        for slice_name, g in summary["slices"].items():
            print(f"  slice {slice_name}: {g['geometric_mean']} ({g['ci95']}) over {g['pairs']} pairs"
                  + ("  SIGNIFICANTLY WORSE" if g["significantly_worse"] else ""))
        for rule, b in sorted(summary["blind_phase"].items()):
            print(f"  {rule:>14}: mean probes {b['mean_probes_to_success']:,.0f}; blind share of probes "
                  f"{b['probes_share_before_goal_seen']}, of choices {b['choices_share_before_goal_seen']}; "
                  f"off-ancestry training before/after {b['training_probes_off_ancestry_before']:,}/"
                  f"{b['training_probes_off_ancestry_after']:,}")
    result = {"family": args.family, "budget": args.budget, "variants": variants, "versus": versus(variants, args.reference, rng),
              "provenance": provenance.finish(record)}
    for name, g in result["versus"].items():
        print(f"{name}: {g['geometric_mean']} ({g['ci95']}) over {g['pairs']} pairs")
    results_path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {results_path}; {provenance.describe(result['provenance'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
