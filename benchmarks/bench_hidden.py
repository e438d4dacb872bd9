"""Robustness to hidden EVs (the publication's sensitivity study, its Figure 12 / appendix G.4).

    .venv/bin/python benchmarks/bench_hidden.py [--env minecraft] [--goals iron,diamond]
        [--fractions 0,0.1,0.2] [--seeds 0,1,2,3,4] [--combos hybrid+ssd] [--budget 2000000]
        [--jobs 2] [--name hidden] [--report-only]

Every (goal, fraction, combo, seed) run is an ``hrc run`` directory under
benchmarks/results/<name>_runs/<goal>/h<fraction>/<combo>-s<seed>, made with
``--env <env>:hidden=<fraction>`` and ``--seed <seed>``. The hidden set is drawn from the seed
alone (hrc.graphs.hidden.choose_hidden), so every rule of one seed sees the same hidden set, and
for one seed the 10 % set lies inside the 20 % set. Resumable: a finished run is reused, an
unfinished one resumed from its checkpoint, only when the folder's recorded configuration and
code version match the ones this call asks for (:func:`hrc.provenance.prepare_run_folder`);
any other run folder is run again from scratch, with one line saying what differed, and the
aggregate (``--report-only`` too) leaves such folders out, listing them under ``stale_runs``.

Writes benchmarks/results/<name>.json (``provenance``: commit, command, cores, load at start and
end, versions, code version; ``runs_provenance``: every run's full configuration and code
version; seeds, per run: hidden
items, probes to success 0.5, final success, SHD against the full and the marginalised truth;
per (goal, fraction, combo): success vs probes on a grid, probes to 0.5 as mean and 95 %
t-interval over the runs that reached it, the fraction of runs that reached 0.5 within
``--reach-within`` probes (2 M), and per hidden item the mean extra probes to 0.5 over the
same seed with nothing hidden: "which hidden items hurt most"), the plot <name>.html
(+ .png when Debian's chromium is there) and prints a table.

Figures: ``probes`` = training-side system probes (sampling + exploration + training; the
curves' x-axis). A run that never reached 0.5 counts as ``--budget`` in the "hurt" column
(a censored lower bound on its cost, said so in the JSON).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
RESULTS = ROOT / "benchmarks" / "results"
GRID_POINTS = 41
PUBLISHED = "HRC_h with SSD stays fairly robust with up to 20 % of the EVs missing (Figure 12 of the paper)"

from hrc import provenance  # noqa: E402


def run_dir(name: str, goal: str, fraction: float, combo: str, seed: int) -> Path:
    return RESULTS / f"{name}_runs" / goal / f"h{fraction:g}" / f"{combo}-s{seed}"


def spec(env: str, fraction: float) -> str:
    return f"{env}:hidden={fraction:g}" if fraction > 0 else env


def wanted_config(a, goal: str, fraction: float, combo: str, seed: int) -> dict:
    rule, discovery = combo.split("+")
    return provenance.requested_config(spec(a.env, fraction), rule, goal=goal, discovery=discovery, seed=seed,
                                       budget=a.budget, settings=a.set)


def one_run(a, goal: str, fraction: float, combo: str, seed: int) -> str:
    rule, discovery = combo.split("+")
    d = run_dir(a.name, goal, fraction, combo, seed)
    state = provenance.prepare_run_folder(d, wanted_config(a, goal, fraction, combo, seed))
    if state == "finished":
        return f"{goal} h{fraction:g} {d.name}: done already (same configuration and code version)"
    if state == "resume":
        cmd = ["run", "--resume", str(d), "--quiet"]
    else:
        cmd = ["run", "--env", spec(a.env, fraction), "--goal", goal, "--rule", rule, "--discovery", discovery,
               "--seed", str(seed), "--budget", str(a.budget), "--out", str(d), "--quiet"]
        for kv in a.set:
            cmd += ["--set", kv]
    d.parent.mkdir(parents=True, exist_ok=True)
    t = time.time()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with open(d.parent / f"{d.name}.log", "a") as log:
        rc = subprocess.call([sys.executable, "-m", "hrc.engine.cli", *cmd], cwd=ROOT, stdout=log, stderr=log, env=env)
    return f"{goal} h{fraction:g} {d.name}: exit {rc} after {time.time() - t:.0f} s"


# ------------------------------------------------------------------------- reading runs
def read_run(d: Path, s: dict) -> dict:
    import pandas as pd

    graphs = []
    for line in (d / "events.jsonl").read_text().splitlines():
        if '"GraphUpdated"' in line:
            graphs.append(json.loads(line))
    last = graphs[-1] if graphs else {}
    curve = pd.read_csv(d / "curve.csv") if (d / "curve.csv").is_file() else None
    return {"dir": str(d.relative_to(ROOT)), "seed": s["seed"], "finished": s["finished"],
            "finish_reason": s["finish_reason"], "probes_to_0.5": s["training_probes_to_success"],
            "final_success": s["final_success"], "training_probes": s["training_probes"],
            "wall_seconds": s["wall_seconds"], "hidden": last.get("hidden", []),
            "shd_true": last.get("shd_true"), "shd_marginalised": last.get("shd_marginalised") or last.get("shd_true"),
            "shd_discoverable": last.get("shd_discoverable"), "hidden_notes": last.get("hidden_notes", []),
            "curve": None if curve is None else curve[["training_probes", "success"]].values.tolist()}


def _interval(xs: list[float]) -> dict:
    """Mean and 95 % Student-t interval (None where fewer than two values)."""
    if not xs:
        return {"mean": None, "ci95": None, "n": 0}
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return {"mean": m, "ci95": None, "n": 1}
    from scipy.stats import t

    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))
    h = float(t.ppf(0.975, len(xs) - 1)) * sd / math.sqrt(len(xs))
    return {"mean": m, "ci95": [m - h, m + h], "n": len(xs)}


def _success_at(curve: list, x: float) -> float:
    """Step interpolation: the last evaluated success at or before x probes (0 before the first)."""
    best = 0.0
    for p, s in curve or []:
        if p <= x:
            best = s
        else:
            break
    return best


def aggregate(a) -> dict:
    base = RESULTS / f"{a.name}_runs"
    out: dict = {"published": PUBLISHED, "budget": a.budget, "reach_within": a.reach_within, "goals": {},
                 "stale_runs": {}}
    summaries: dict = {}
    out["runs_provenance"] = provenance.run_records(summaries)
    if not base.is_dir():
        return out
    for goal_dir in sorted(p for p in base.iterdir() if p.is_dir()):
        by_fraction: dict = {}
        for fdir in sorted(p for p in goal_dir.iterdir() if p.is_dir()):
            fraction = float(fdir.name[1:])
            for d in sorted(p for p in fdir.iterdir() if p.is_dir()):
                s = provenance.read_summary(d)
                if s is None:
                    continue
                combo = d.name.rsplit("-s", 1)[0]
                name = str(d.relative_to(base))
                why = provenance.run_mismatch(s, wanted_config(a, goal_dir.name, fraction, combo, s["seed"]))
                if why is not None:
                    out["stale_runs"][name] = why
                    continue
                summaries[name] = s
                r = read_run(d, s)
                by_fraction.setdefault(combo, {}).setdefault(f"{fraction:g}", {"runs": []})["runs"].append(r)
        for combo, fractions in by_fraction.items():
            clean = {r["seed"]: r for r in fractions.get("0", {}).get("runs", []) if r["finished"]}
            for key, c in fractions.items():
                runs = [r for r in c["runs"] if r["finished"]]
                reached = [r["probes_to_0.5"] for r in runs if r["probes_to_0.5"] is not None]
                c["seeds_finished"] = len(runs)
                c["probes_to_0.5"] = _interval(reached)
                c["reached_0.5_within"] = (sum(1 for x in reached if x <= a.reach_within) / len(runs)) if runs else None
                shd = [r["shd_marginalised"]["shd"] for r in runs if r.get("shd_marginalised")]
                c["shd_marginalised"] = _interval([float(x) for x in shd])
                c["shd_true"] = _interval([float(r["shd_true"]["shd"]) for r in runs if r.get("shd_true")])
                top = max([a.budget] + [r["curve"][-1][0] for r in runs if r["curve"]])
                grid = [top * k / (GRID_POINTS - 1) for k in range(GRID_POINTS)]
                c["success_vs_probes"] = {"probes": grid, "mean": [
                    sum(_success_at(r["curve"], x) for r in runs) / len(runs) if runs else None for x in grid]}
                c["wall_seconds"] = _interval([r["wall_seconds"] for r in runs])
                hurt: dict = {}
                for r in runs:  # extra probes to 0.5 over the same seed with nothing hidden
                    ref = clean.get(r["seed"])
                    if ref is None or key == "0":
                        continue
                    cost = r["probes_to_0.5"] if r["probes_to_0.5"] is not None else a.budget
                    ref_cost = ref["probes_to_0.5"] if ref["probes_to_0.5"] is not None else a.budget
                    for item in r["hidden"]:
                        hurt.setdefault(item, []).append(cost - ref_cost)
                c["hurt_by_item"] = {k: {"mean_extra_probes": sum(v) / len(v), "runs": len(v)}
                                     for k, v in sorted(hurt.items(), key=lambda kv: -sum(kv[1]) / len(kv[1]))}
                c["hurt_note"] = ("extra training probes to success 0.5 over the same seed with nothing hidden, "
                                  f"per item hidden in that run; a run that never reached 0.5 counts as the budget "
                                  f"({a.budget:,}): a lower bound on its cost")
        out["goals"][goal_dir.name] = by_fraction
    out["runs_provenance"] = provenance.run_records(summaries)
    return out


# ------------------------------------------------------------------------- figure
def write_figure(result: dict, path: Path) -> Path | None:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    goals = list(result["goals"])
    if not goals:
        return None
    fig = make_subplots(rows=1, cols=len(goals), subplot_titles=[f"goal {g}" for g in goals])
    palette = {"0": "#2E4057", "0.1": "#E69F00", "0.2": "#E63946"}
    for k, goal in enumerate(goals, start=1):
        for combo, fractions in result["goals"][goal].items():
            for key, c in sorted(fractions.items(), key=lambda kv: float(kv[0])):
                sv = c["success_vs_probes"]
                fig.add_trace(go.Scatter(x=sv["probes"], y=sv["mean"], mode="lines", line_shape="hv",
                                         name=f"{goal} {combo} {float(key):.0%} hidden (n={c['seeds_finished']})",
                                         line={"color": palette.get(key)}), row=1, col=k)
        fig.update_xaxes(title_text="training system probes", row=1, col=k)
        fig.update_yaxes(title_text="success ratio (mean over seeds)", range=[0, 1.02], row=1, col=k)
    fig.update_layout(title="2D-Minecraft: success vs probes with 0 %, 10 %, 20 % of the EVs hidden",
                      width=1100, height=520, template="plotly_white")
    fig.write_html(path, include_plotlyjs="inline")
    from bench_baselines import snapshot_png  # the benchmarks' one Chromium snapshot of a plot

    snapshot_png(path, path.with_suffix(".png"), height=520)
    return path


# ------------------------------------------------------------------------- main
def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="minecraft")
    p.add_argument("--goals", default="iron,diamond")
    p.add_argument("--fractions", default="0,0.1,0.2")
    p.add_argument("--seeds", default="0,1,2,3,4")
    p.add_argument("--combos", default="hybrid+ssd")
    p.add_argument("--budget", type=int, default=2_000_000)
    p.add_argument("--reach-within", type=int, default=2_000_000)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--name", default="hidden", help="results file stem (smoke runs: another name)")
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="an HRCConfig override passed to every new run (e.g. recovery.episode_memory=off; use its own --name)")
    a = p.parse_args(argv)
    goals = [g.strip() for g in a.goals.split(",") if g.strip()]
    fractions = [float(f) for f in a.fractions.split(",") if f.strip()]
    seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    combos = [c.strip() for c in a.combos.split(",") if c.strip()]
    for c in combos:
        if c.count("+") != 1:
            raise SystemExit(f"combo {c!r} must read RULE+DISCOVERY, e.g. hybrid+ssd")
    record = provenance.start(argv)
    t0 = time.time()
    if not a.report_only:
        jobs = [(g, f, c, s) for g in goals for s in seeds for f in fractions for c in combos]
        with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
            for msg in pool.map(lambda j: one_run(a, *j), jobs):
                print(msg, flush=True)
    result = {"provenance": provenance.finish(record), **aggregate(a)}
    result.update({"seeds": seeds, "fractions": fractions, "env": a.env, "combos": combos,
                   "invocation_seconds": round(time.time() - t0, 1)})
    out = RESULTS / f"{a.name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    slim = json.loads(json.dumps(result))
    for combos_ in slim["goals"].values():  # curves stay in the run dirs; the JSON keeps the grid means
        for fractions_ in combos_.values():
            for c in fractions_.values():
                for r in c["runs"]:
                    r.pop("curve", None)
    out.write_text(json.dumps(slim, indent=1))
    fig = write_figure(result, RESULTS / f"{a.name}.html")
    print(f"\nwrote {out}" + (f" and {fig}" if fig else ""))
    print(provenance.describe(result["provenance"]))
    for name, why in result["stale_runs"].items():
        print(f"left out {name}: {why}")
    fmt = lambda v: "—" if v is None else f"{v / 1e6:.3f} M"
    for goal, combos_ in slim["goals"].items():
        for combo, fractions_ in combos_.items():
            print(f"\n{a.env} goal {goal}, {combo}")
            print(f"{'hidden':>7s} {'runs':>4s} {'probes→0.5 (mean, 95% CI)':>32s} {'reached':>8s} {'SHD marg':>9s} "
                  f"{'SHD full':>9s} {'wall/run':>9s}")
            for key, c in sorted(fractions_.items(), key=lambda kv: float(kv[0])):
                pi = c["probes_to_0.5"]
                ci = "" if not pi["ci95"] else f" [{fmt(pi['ci95'][0])}, {fmt(pi['ci95'][1])}]"
                sm, sf, w = c["shd_marginalised"]["mean"], c["shd_true"]["mean"], c["wall_seconds"]["mean"]
                reach = "—" if c["reached_0.5_within"] is None else f"{c['reached_0.5_within']:.0%}"
                print(f"{float(key):>7.0%} {c['seeds_finished']:4d} {fmt(pi['mean']) + ci:>32s} {reach:>8s} "
                      f"{'—' if sm is None else f'{sm:.1f}':>9s} {'—' if sf is None else f'{sf:.1f}':>9s} "
                      f"{'—' if w is None else f'{w:.0f} s':>9s}")
                for r in c["runs"]:
                    print(f"        seed {r['seed']}: hidden {', '.join(r['hidden']) or '—'}; {fmt(r['probes_to_0.5'])}, "
                          f"final {r['final_success']}, {r['finish_reason']}, {r['wall_seconds']:.0f} s")
                if c["hurt_by_item"]:
                    print("        hurt most: " + ", ".join(f"{k} {v['mean_extra_probes'] / 1e6:+.3f} M"
                                                     for k, v in list(c["hurt_by_item"].items())[:5]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
