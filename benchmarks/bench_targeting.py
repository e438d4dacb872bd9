"""Benchmark of targeted interventions, the evidence for the rules: rules × worlds × ≥ 8 seeds.

Built on ``hrc sweep`` (:mod:`hrc.sweep`): every run is a standard run directory under
--out (default benchmarks/results/targeting_runs/, git-ignored), so a killed benchmark is
resumed by running the same command again (finished runs are skipped, unfinished ones
continue from their checkpoints). A run folder made by another code version of hrc is run
again from scratch (``run_sweep(stale="rerun")``; a configuration that differs is refused, as
``hrc sweep`` does), so the figures are always this code's.

Worlds (the default, ``--worlds all``):

* ``minecraft``: 2D-Minecraft iron (layouts full and reference) and diamond (full);
* ``synthetic``: a tree b = 3, d = 4, and semi-ER n = 30, c = 0.5 with a deep goal;
* ``suite``: every world file in hrc/data/hard/ (globbed at run time; recipe books run as
  ``recipes:PATH``, graph files as ``graph:PATH``).

Rules (SSD discovery): hybrid, random and oracle-hybrid on every world; ece and
shortest-path as well on the synthetic worlds and the suite (every world that is not
2D-Minecraft).

Reported per world and rule, paired by seed: training probes to success 0.5 (mean and 95 %
bootstrap interval, with unfinished seeds listed and counted at the budget, a lower bound;
the mean over reached seeds beside it), the hybrid/random ratio of means with its paired
bootstrap interval, the fraction of choices with a non-zero-ECE candidate (all; once the goal
was in D; of those, the ones with a candidate on the goal's true ancestry) and with a single
candidate, oracle-hybrid's interventions off the goal's ancestry, final success, time per
run. JSON to benchmarks/results/targeting.json (``--smoke``: targeting_smoke.json), an SVG
plot beside it; ``provenance`` (commit, command, cores, load at start and end, versions, code
version) and ``runs_provenance`` (every run's full configuration and code version).

Usage:
  python benchmarks/bench_targeting.py                       # the full benchmark (hours; see docs)
  python benchmarks/bench_targeting.py --smoke               # tree b=2,d=3 and Mini-Craft, 2 seeds, small budget
  python benchmarks/bench_targeting.py --worlds suite --rules hybrid,random --seeds 0-3 --budget 500000
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrc.sweep import SweepSpec, read_sweep, run_sweep  # noqa: E402
from hrc.cli_lists import seed_list  # noqa: E402
from hrc import provenance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
HARD_DIR = ROOT / "hrc" / "data" / "hard"
BASE_RULES = ("hybrid", "random", "oracle-hybrid")
ALL_RULES = BASE_RULES + ("ece", "shortest-path")
MINECRAFT_WORLDS = ("minecraft:goal=iron", "minecraft:goal=iron,layout=reference", "minecraft:goal=diamond")
TREE_WORLD = "tree:b=3,d=4"
SEMI_ER = "semi-er:n=30,c=0.5"
SEMI_ER_GRAPH_SEEDS = range(10)
SMOKE_WORLDS = ("tree:b=2,d=3", "minicraft")
SMOKE_SEEDS = (0, 1)
SMOKE_BUDGET = 60_000
DEFAULT_BUDGET = 2_000_000
BOOTSTRAP = 10_000
TARGET_RATIO = 0.75               # hybrid ≤ 0.75 × random on semi-ER and the distractors world
TARGET_SUITE_SUCCESS = 0.9


# ----------------------------------------------------------------------------- worlds
def suite_worlds(folder: Path = HARD_DIR) -> list[str]:
    """Every world file of the hard suite as a spec: a recipe book → recipes:PATH, a graph
    file (node-link JSON, GraphML) → graph:PATH. Paths are relative to the repository root
    (the benchmark runs from there), so world names do not depend on where it lives."""
    out = []
    for path in sorted(folder.glob("*")):
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        if path.suffix == ".graphml":
            out.append(f"graph:{rel}")
        elif path.suffix == ".json":
            try:
                data = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            is_book = isinstance(data, dict) and data.get("format") == "hrc-recipe-book"
            out.append(f"{'recipes' if is_book else 'graph'}:{rel}")
    return out


def deep_semi_er_world() -> tuple[str, dict]:
    """semi-ER n=30, c=0.5 with a deep goal. Decision: over graph seeds 0-9, the node with the
    longest chain of ancestors above it (ties: more ancestors, then the lower graph seed and
    the higher node index); the spec pins both."""
    from hrc.envs import ground_truth_graph
    best = None
    for gs in SEMI_ER_GRAPH_SEEDS:
        g = ground_truth_graph(f"{SEMI_ER},seed={gs}")
        depth: dict[int, int] = {}
        for v in g.topological_order:
            depth[v] = 1 + max((depth[p] for p in g.parents[v]), default=0)
        for v in range(g.n):
            key = (depth[v], len(g.ancestors(v)), -gs, v)
            if best is None or key > best[0]:
                best = (key, gs, g.names[v])
    (d, anc, _, _), gs, name = best
    return f"{SEMI_ER},seed={gs},goal={name}", {"graph_seed": gs, "goal": name, "depth": d, "ancestors": anc}


def world_groups(names: list[str]) -> tuple[list[str], dict]:
    """Expand group names (all, minecraft, synthetic, suite) and keep explicit specs."""
    worlds: list[str] = []
    notes: dict = {}
    for name in names:
        if name in ("all", "minecraft"):
            worlds += MINECRAFT_WORLDS
        if name in ("all", "synthetic"):
            spec, info = deep_semi_er_world()
            worlds += [TREE_WORLD, spec]
            notes["semi_er_deep_goal"] = info
        if name in ("all", "suite"):
            suite = suite_worlds()
            if not suite:
                notes["suite"] = f"no world files in {HARD_DIR} (the hard suite is not there yet)"
            worlds += suite
        if name not in ("all", "minecraft", "synthetic", "suite"):
            worlds.append(name)
    return list(dict.fromkeys(worlds)), notes


def rules_for(world: str, wanted: tuple[str, ...] | None) -> tuple[str, ...]:
    """BASE rules on 2D-Minecraft, every rule elsewhere; ``wanted`` restricts."""
    rules = BASE_RULES if world.split(":")[0] == "minecraft" else ALL_RULES
    return tuple(r for r in rules if wanted is None or r in wanted)


# ----------------------------------------------------------------------------- statistics
def bootstrap_mean(x: np.ndarray, rng: np.random.Generator) -> list[float] | None:
    if len(x) < 2:
        return None
    idx = rng.integers(0, len(x), (BOOTSTRAP, len(x)))
    means = x[idx].mean(1)
    return [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]


def paired_ratio(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> dict:
    """mean(a) / mean(b) over the same seeds, with a paired bootstrap interval (seeds resampled)."""
    out = {"ratio": float(a.mean() / b.mean()), "pairs": int(len(a)), "ci95": None}
    if len(a) >= 2:
        idx = rng.integers(0, len(a), (BOOTSTRAP, len(a)))
        r = a[idx].mean(1) / b[idx].mean(1)
        out["ci95"] = [float(np.percentile(r, 2.5)), float(np.percentile(r, 97.5))]
    return out


def _pooled(part, column: str) -> float | None:
    """Fraction over all choices of the runs (column × choices summed / choices summed)."""
    ok = part[part[column].notna() & (part["choices"] > 0)]
    total = ok["choices"].sum()
    return float((ok[column] * ok["choices"]).sum() / total) if total else None


def _pooled_goal_seen(part) -> float | None:
    """Fraction of the choices made once the goal had turned on in D (ECE defined) that had a candidate
    with non-zero ECE, pooled over the runs (the target's "where random play turns the goal on")."""
    ok = part[part["nonzero_ece_fraction_goal_seen"].notna() & (part["goal_seen_choices"] > 0)]
    total = ok["goal_seen_choices"].sum()
    return float((ok["nonzero_ece_fraction_goal_seen"] * ok["goal_seen_choices"]).sum() / total) if total else None


def _pooled_ancestor(part) -> float | None:
    """Fraction of the goal-seen choices with some candidate on the goal's true ancestry (where a
    non-zero ECE is possible at all) that had a candidate with non-zero ECE, pooled over the runs."""
    if "ancestor_choices" not in part:
        return None
    ok = part[part["nonzero_ece_fraction_ancestor"].notna() & (part["ancestor_choices"] > 0)]
    total = ok["ancestor_choices"].sum()
    return float((ok["nonzero_ece_fraction_ancestor"] * ok["ancestor_choices"]).sum() / total) if total else None


def _cpu(r) -> dict:
    """CPU seconds per run and per 1,000 training probes, over the runs whose CPU is known
    (ended in one call; see hrc.sweep.table)."""
    known = r[r["cpu_seconds"].notna()]
    if known.empty:
        return {"mean_cpu_seconds": None, "cpu_seconds_per_1k_training_probes": None}
    return {"mean_cpu_seconds": float(known["cpu_seconds"].mean()),
            "cpu_seconds_per_1k_training_probes":
                float(1000 * known["cpu_seconds"].sum() / known["training_probes"].sum())}


def summarize_world(part, budget: int, rng: np.random.Generator) -> dict:
    """Per rule: seeds, probes (censored at the budget), intervals; ratio; choice fractions."""
    rules = {}
    censored: dict[str, dict[int, float]] = {}
    for rule, r in part.groupby("rule", sort=False):
        r = r.sort_values("seed")
        probes = r["probes_to_success"].to_numpy(float)
        at_budget = np.where(np.isnan(probes), float(budget), probes)
        censored[rule] = dict(zip(r["seed"].astype(int), at_budget))
        reached = probes[~np.isnan(probes)]
        rules[rule] = {
            "seeds": r["seed"].astype(int).tolist(),
            "probes_to_success": [None if math.isnan(p) else float(p) for p in probes],
            "unfinished_seeds": r.loc[~r["reached"], "seed"].astype(int).tolist(),
            "finish_reasons": dict(zip(r["seed"].astype(int).astype(str), r["finish_reason"])),
            "mean_counting_unfinished_at_budget": float(at_budget.mean()),
            "ci95_counting_unfinished_at_budget": bootstrap_mean(at_budget, rng),
            "mean_over_reached": float(reached.mean()) if len(reached) else None,
            "reached": int(len(reached)),
            "mean_final_success": float(r["final_success"].mean()),
            "min_final_success": float(r["final_success"].min()),
            "nonzero_ece_fraction": _pooled(r, "nonzero_ece_fraction"),
            "nonzero_ece_fraction_goal_seen": _pooled_goal_seen(r),
            "goal_seen_choices": int(r["goal_seen_choices"].fillna(0).sum()),
            "nonzero_ece_fraction_ancestor": _pooled_ancestor(r),
            "ancestor_choices": int(r["ancestor_choices"].fillna(0).sum()) if "ancestor_choices" in r else None,
            "single_candidate_fraction": _pooled(r, "single_candidate_fraction"),
            "choices": int(r["choices"].sum()),
            "off_ancestry_interventions": int(r["off_ancestry"].sum()),
            "mean_wall_seconds": float(r["wall_seconds"].mean()),
            **_cpu(r),
        }
    ratio = None
    if "hybrid" in censored and "random" in censored:
        seeds = sorted(set(censored["hybrid"]) & set(censored["random"]))
        if seeds:
            a = np.array([censored["hybrid"][s] for s in seeds])
            b = np.array([censored["random"][s] for s in seeds])
            ratio = paired_ratio(a, b, rng)
            ratio["censored"] = bool(rules["hybrid"]["unfinished_seeds"] or rules["random"]["unfinished_seeds"])
    ece_rules = part[part["nonzero_ece_fraction"].notna()]
    return {"rules": rules, "hybrid_over_random": ratio,
            "nonzero_ece_fraction": _pooled(ece_rules, "nonzero_ece_fraction"),
            "nonzero_ece_fraction_goal_seen": _pooled_goal_seen(ece_rules),
            "nonzero_ece_fraction_ancestor": _pooled_ancestor(ece_rules),
            "single_candidate_fraction": _pooled(part, "single_candidate_fraction")}


def targets(per_world: dict, suite: list[str], semi_er: str | None) -> dict:
    """The benchmark's targets, each hit / missed / not measured, with the figure."""
    out: dict = {}
    ratio_worlds = [w for w in per_world if w == semi_er or "distractor" in w]
    for w in ratio_worlds:
        r = per_world[w]["hybrid_over_random"]
        if r and r["ci95"]:
            out[f"hybrid <= {TARGET_RATIO} x random on {w}"] = {
                "ratio": r["ratio"], "ci95": r["ci95"],
                "hit": r["ratio"] <= TARGET_RATIO and r["ci95"][1] < 1}
    worse = {w: d["hybrid_over_random"]["ci95"] for w, d in per_world.items()
             if d["hybrid_over_random"] and d["hybrid_over_random"]["ci95"]
             and d["hybrid_over_random"]["ci95"][0] > 1}
    out["hybrid never significantly worse than random"] = {"worlds_worse": worse, "hit": not worse}
    oracle_off = {w: d["rules"]["oracle-hybrid"]["off_ancestry_interventions"]
                  for w, d in per_world.items() if w in suite and "oracle-hybrid" in d["rules"]}
    if oracle_off:
        out["oracle-hybrid intervenes only on ancestors (suite)"] = {
            "off_ancestry_by_world": oracle_off, "hit": not any(oracle_off.values())}
    succ = {w: d["rules"]["hybrid"]["min_final_success"] for w, d in per_world.items()
            if w in suite and "hybrid" in d["rules"]}
    if succ:
        out[f"suite: hybrid final success >= {TARGET_SUITE_SUCCESS} on every seed"] = {
            "min_final_success_by_world": succ, "hit": all(v >= TARGET_SUITE_SUCCESS for v in succ.values())}
    fr = {w: d["nonzero_ece_fraction"] for w, d in per_world.items() if d["nonzero_ece_fraction"] is not None}
    seen = {w: d["nonzero_ece_fraction_goal_seen"] for w, d in per_world.items()
            if d.get("nonzero_ece_fraction_goal_seen") is not None}
    out["fraction of choices with a non-zero-ECE candidate (target >= 0.5 where random play "
        "turns the goal on within delta)"] = {
        "by_world_all_choices": fr, "by_world_goal_seen_choices": seen,
        "by_world_goal_seen_choices_with_an_ancestor_candidate": {
            w: d["nonzero_ece_fraction_ancestor"] for w, d in per_world.items()
            if d.get("nonzero_ece_fraction_ancestor") is not None},
        "hit": bool(seen) and all(v >= 0.5 for v in seen.values())}
    return out


# ----------------------------------------------------------------------------- plot
def write_svg(per_world: dict, path: Path, budget: int) -> None:
    """Dot-and-interval chart: one row per (world, rule), training probes to success 0.5
    (log axis; unfinished seeds counted at the budget), hollow dot when any seed is unfinished."""
    rows = [(w, r, d) for w, wd in per_world.items() for r, d in wd["rules"].items()]
    if not rows:
        return
    colors = {"hybrid": "#1f77b4", "random": "#7f7f7f", "oracle-hybrid": "#2ca02c",
              "ece": "#d62728", "shortest-path": "#9467bd"}
    left, width, row_h, top = 360, 520, 16, 40
    vals = [v for _, _, d in rows for v in ([d["mean_counting_unfinished_at_budget"]]
                                           + (d["ci95_counting_unfinished_at_budget"] or []))]
    lo, hi = math.log10(max(1.0, min(vals) / 1.5)), math.log10(max(vals) * 1.5)

    def x(v: float) -> float:
        return left + width * (math.log10(max(v, 1.0)) - lo) / max(hi - lo, 1e-9)

    h = top + row_h * len(rows) + 50
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{left + width + 40}" height="{h}" '
           f'font-family="sans-serif" font-size="11">',
           f'<text x="10" y="18" font-size="13">Training probes to success 0.5 (mean, 95 % bootstrap '
           f'interval; unfinished seeds at the budget {budget:,}; hollow: some seed unfinished)</text>']
    for k in range(math.floor(lo), math.ceil(hi) + 1):
        for m in (1, 2, 5):
            v = m * 10 ** k
            if not lo <= math.log10(v) <= hi:
                continue
            xx = x(v)
            out.append(f'<line x1="{xx:.1f}" y1="{top - 8}" x2="{xx:.1f}" y2="{h - 40}" stroke="#ddd"/>'
                       f'<text x="{xx:.1f}" y="{h - 26}" text-anchor="middle">{_short(v)}</text>')
    last_world = None
    for i, (w, r, d) in enumerate(rows):
        y = top + i * row_h
        label = w if w != last_world else ""
        last_world = w
        short = label if len(label) < 44 else "…" + label[-43:]
        out.append(f'<text x="10" y="{y + 4}">{_esc(short)}</text>'
                   f'<text x="{left - 8}" y="{y + 4}" text-anchor="end">{_esc(r)}</text>')
        c = colors.get(r, "#000")
        ci = d["ci95_counting_unfinished_at_budget"]
        if ci:
            out.append(f'<line x1="{x(ci[0]):.1f}" y1="{y}" x2="{x(ci[1]):.1f}" y2="{y}" stroke="{c}" stroke-width="2"/>')
        fill = "white" if d["unfinished_seeds"] else c
        out.append(f'<circle cx="{x(d["mean_counting_unfinished_at_budget"]):.1f}" cy="{y}" r="4" '
                   f'fill="{fill}" stroke="{c}" stroke-width="1.5"/>')
    out.append("</svg>")
    path.write_text("\n".join(out) + "\n")


def _short(v: float) -> str:
    for div, unit in ((1e6, "M"), (1e3, "k")):
        if v >= div:
            return f"{v / div:g}{unit}"
    return f"{v:g}"


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


# ----------------------------------------------------------------------------- main
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", default="all",
                    help="';'-separated: all, minecraft, synthetic, suite, or world specs (default all)")
    ap.add_argument("--rules", default=None, help="comma list restricting the rules (default: all that apply)")
    ap.add_argument("--seeds", type=seed_list, default=tuple(range(8)), help="default 0-7")
    ap.add_argument("--budget", type=int, default=DEFAULT_BUDGET, help="system probes per run (default 2 M)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--ray", default=None, help="auto, local or a cluster address")
    ap.add_argument("--out", default=None, help="sweep folder (default benchmarks/results/targeting[_smoke]_runs)")
    ap.add_argument("--results", default=None,
                    help="JSON path (default benchmarks/results/targeting.json; --smoke: targeting_smoke.json); the SVG goes beside it")
    ap.add_argument("--smoke", action="store_true",
                    help=f"{' and '.join(SMOKE_WORLDS)}, seeds {SMOKE_SEEDS}, budget {SMOKE_BUDGET:,}")
    args = ap.parse_args()
    os.chdir(ROOT)      # world specs with paths are relative to the repository root

    if args.smoke:
        names, seeds, budget = list(SMOKE_WORLDS), SMOKE_SEEDS, SMOKE_BUDGET
    else:
        names, seeds, budget = [w.strip() for w in args.worlds.split(";") if w.strip()], args.seeds, args.budget
    worlds, notes = world_groups(names)
    wanted = tuple(r.strip() for r in args.rules.split(",")) if args.rules else None
    suffix = "_smoke" if args.smoke else ""
    out = Path(args.out) if args.out else RESULTS / f"targeting{suffix}_runs"
    record = provenance.start()
    t0 = time.perf_counter()
    from tqdm import tqdm
    for world in worlds:
        rules = rules_for(world, wanted)
        if not rules:
            continue
        bar = tqdm(total=0, unit="run", desc=world[-40:])

        def progress(done: int, total: int, bar=bar) -> None:
            if bar.total != total:
                bar.reset(total=total)
            bar.n = done
            bar.refresh()

        try:
            run_sweep(SweepSpec(worlds=(world,), rules=rules, seeds=tuple(seeds), budget=budget),
                      out, workers=args.workers, ray=args.ray, progress=progress, stale="rerun")
        finally:
            bar.close()
    wall = time.perf_counter() - t0

    table = read_sweep(out)
    table = table[table["world"].isin(worlds) & table["seed"].isin(seeds)]
    if wanted:
        table = table[table["rule"].isin(wanted)]
    rng = np.random.default_rng(0)
    per_world = {w: summarize_world(table[table["world"] == w], budget, rng)
                 for w in worlds if (table["world"] == w).any()}
    suite = [w for w in worlds if str(HARD_DIR.relative_to(ROOT)) in w]
    semi = next((w for w in worlds if w.startswith(SEMI_ER)), None)
    run_seconds = float(table["wall_seconds"].sum())
    cpu_known = table[table["cpu_seconds"].notna()]
    result = {
        "provenance": None,
        "smoke": args.smoke, "worlds": worlds, "seeds": list(seeds), "budget": budget,
        "discovery": "ssd", "notes": notes, "sweep_folder": str(out),
        "per_world": per_world, "targets": targets(per_world, suite, semi),
        "runs": int(len(table)), "unfinished_runs": int((~table["reached"]).sum()),
        "engine_seconds_all_runs": run_seconds, "wall_seconds_this_call": wall,
        "cpu_seconds_known_runs": float(cpu_known["cpu_seconds"].sum()), "runs_with_cpu_known": int(len(cpu_known)),
        "workers": args.workers,
        "runs_provenance": provenance.records_for_folders(dict(zip(table["run"], table["run_dir"]))),
    }
    result["provenance"] = provenance.finish(record)
    path = Path(args.results) if args.results else RESULTS / f"targeting{suffix}.json"
    path.write_text(json.dumps(result, indent=1, allow_nan=False) + "\n")
    write_svg(per_world, path.with_suffix(".svg"), budget)
    _print(result)
    print(f"\nwrote {path} and {path.with_suffix('.svg')} (runs in {out})")
    return 0


def _print(result: dict) -> None:
    for w, d in result["per_world"].items():
        print(f"\n{w}")
        for r, x in d["rules"].items():
            ci = x["ci95_counting_unfinished_at_budget"]
            ci_s = f"[{ci[0]:,.0f}, {ci[1]:,.0f}]" if ci else ""
            print(f"  {r:14s} reached {x['reached']}/{len(x['seeds'])}  mean {x['mean_counting_unfinished_at_budget']:>11,.0f} "
                  f"{ci_s:24s} unfinished {x['unfinished_seeds']}  final {x['mean_final_success']:.2f}  "
                  f"{x['mean_wall_seconds']:.1f} s/run (wall)")
        r = d["hybrid_over_random"]
        if r:
            ci = f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]" if r["ci95"] else ""
            print(f"  hybrid/random {r['ratio']:.2f} {ci} ({r['pairs']} pairs{', censored' if r['censored'] else ''})")
        print(f"  choices with non-zero ECE: {d['nonzero_ece_fraction']} (once the goal was in D: "
              f"{d.get('nonzero_ece_fraction_goal_seen')}; of those with a candidate on the goal's ancestry: "
              f"{d.get('nonzero_ece_fraction_ancestor')}); single candidate: {d['single_candidate_fraction']}")
    print(f"\n{provenance.describe(result['provenance'])}; "
          f"engine seconds of all runs {result['engine_seconds_all_runs']:.1f}")


if __name__ == "__main__":
    sys.exit(main())
