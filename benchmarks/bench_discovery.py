"""Causal-discovery figures: SSD, SSD-L0 and SDI against the ground truth.

    .venv/bin/python benchmarks/bench_discovery.py            # full grid (about 10 min on 2 cores)
    .venv/bin/python benchmarks/bench_discovery.py --quick    # a subset (about 2 min)

1. 2D-Minecraft, full layout, all 18 recipes, ``--interventions all`` data (every subgoal
   intervened, 128 trajectories each, Δ = 50, chain 2, plus random play): SHD / missing /
   extra against the true graph and the discoverable-parent graph, 5 seeds, every method
   on the same data. Published: SSD SHD 12.3 (missing 6.0, extra 6.3), SDI 19.8 (4.2, 15.6).
2. Synthetic A-SCM worlds: trees b = 3, d = 3…5 and semi-ER n = 10…100, c ∈ {0.5, 1}, noise
   ρ ∈ {0, 0.1, 0.2}: SHD against the discoverable graph as a function of the samples per
   intervened variable. SDI runs only on the graphs of at most SDI_MAX_NODES nodes at
   ρ = 0.1 (10–30 s per fit on this 2-core machine; the whole grid with SDI everywhere
   would take hours).
3. Speed: fit time on 100,000 transitions × 22 variables.

Writes benchmarks/results/discovery.json and plotly HTML beside it, and prints the figures.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hrc.discovery import collect_interventions, get_method  # noqa: E402
from hrc.envs import make_batched, oracle_controller  # noqa: E402
from hrc.graphs import discoverable_parents  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
METHODS = ("ssd", "ssd-l0", "sdi")
MINECRAFT_SEEDS = (0, 1, 2, 3, 4)
MINECRAFT_SAMPLES = 128
DELTA = 50
NUM_ENVS = 256
SDI_MAX_NODES = 13
SDI_NOISE = (0.1,)
NUM_ENVS_SYNTHETIC = 1024
PUBLISHED = {"ssd": {"shd": 12.3, "missing": 6.0, "extra": 6.3}, "sdi": {"shd": 19.8, "missing": 4.2, "extra": 15.6}}
FULL_GRID = {
    "graphs": ["tree:b=3,d=3", "tree:b=3,d=4", "tree:b=3,d=5",
               "semi-er:n=10,c=0.5", "semi-er:n=10,c=1", "semi-er:n=30,c=0.5", "semi-er:n=30,c=1",
               "semi-er:n=100,c=0.5", "semi-er:n=100,c=1"],
    "noise": [0.0, 0.1, 0.2],
    "samples": [32, 128, 512, 1024],
}
QUICK_GRID = {"graphs": ["tree:b=3,d=3", "tree:b=3,d=4", "semi-er:n=10,c=1", "semi-er:n=30,c=0.5"],
              "noise": [0.0, 0.1], "samples": [32, 256]}
SPEED_ROWS = 100_000
SPEED_SPEC = "semi-er:n=22,c=1,seed=0,noise=0.1"


def collect_all(world, n_samples: int, seed: int):
    """Random play + every oracle-reachable subgoal intervened (the Table-2 setting)."""
    g = world.subgoal_graph
    oracle = oracle_controller(world)
    rng = np.random.default_rng(seed)
    reachable = [i for i in range(g.n) if g.achievable()[i]]
    a = collect_interventions(world, oracle, [], n_samples, DELTA, rng, random_play=True)
    b = collect_interventions(world, oracle, reachable, n_samples, DELTA, rng)
    return a.data.concat(b.data), a.probes["total"] + b.probes["total"]


def fit_scores(method: str, data, truth, seed: int) -> dict:
    m = get_method(method, seed=seed) if method == "sdi" else get_method(method)
    r = m.fit(data, goal=truth.goal)
    c = r.compare(truth)
    return {"shd_true": c["true"]["shd"], "missing_true": c["true"]["missing"], "extra_true": c["true"]["extra"],
            "shd_disc": c["discoverable"]["shd"], "missing_disc": c["discoverable"]["missing"],
            "extra_disc": c["discoverable"]["extra"], "fit_seconds": r.fit_seconds,
            "not_found": len(r.to_dict()["not_found"])}


def minecraft(seeds) -> dict:
    rows = []
    for seed in seeds:
        world = make_batched("minecraft", num_envs=NUM_ENVS, seed=seed)
        truth = world.subgoal_graph
        t0 = time.perf_counter()
        data, probes = collect_all(world, MINECRAFT_SAMPLES, seed)
        collect_s = time.perf_counter() - t0
        for method in METHODS:
            s = fit_scores(method, data, truth, seed)
            s.update(seed=seed, method=method, transitions=len(data), probes=probes, collect_seconds=collect_s)
            rows.append(s)
            print(f"  minecraft seed {seed} {method:6s}: SHD true {s['shd_true']:2d} (miss {s['missing_true']}, "
                  f"extra {s['extra_true']}), SHD discoverable {s['shd_disc']:2d}, fit {s['fit_seconds']:.2f} s, "
                  f"{len(data):,} transitions", flush=True)
    summary = {}
    for method in METHODS:
        sel = [r for r in rows if r["method"] == method]
        summary[method] = {k: {"mean": float(np.mean([r[k] for r in sel])), "std": float(np.std([r[k] for r in sel])),
                               "min": float(np.min([r[k] for r in sel])), "max": float(np.max([r[k] for r in sel]))}
                           for k in ("shd_true", "missing_true", "extra_true", "shd_disc", "missing_disc",
                                     "extra_disc", "fit_seconds")}
    truth = make_batched("minecraft").subgoal_graph
    return {"setting": {"env": "minecraft (full layout, 18 recipes)", "interventions": "all + random play",
                        "samples_per_variable": MINECRAFT_SAMPLES, "delta": DELTA, "chain": 2, "seeds": list(seeds)},
            "true_edges": len(truth.edges), "discoverable_edges": len(discoverable_parents(truth).edges),
            "runs": rows, "summary": summary, "published": PUBLISHED}


def synthetic(grid, rows: list[dict], save) -> list[dict]:
    """Fills ``rows`` in place and calls ``save()`` after every configuration (partial results survive)."""
    for spec in grid["graphs"]:
        for rho in grid["noise"]:
            for ns in grid["samples"]:
                full = f"{spec},noise={rho}" if rho > 0 else f"{spec},noise=0"
                world = make_batched(full, num_envs=NUM_ENVS_SYNTHETIC, seed=0)
                truth = world.subgoal_graph
                t0 = time.perf_counter()
                data, probes = collect_all(world, ns, seed=ns)
                collect_s = time.perf_counter() - t0
                for method in METHODS:
                    if method == "sdi" and (truth.n > SDI_MAX_NODES or rho not in SDI_NOISE):
                        continue
                    s = fit_scores(method, data, truth, seed=0)
                    s.update(graph=spec, n=truth.n, noise=rho, samples=ns, method=method, transitions=len(data),
                             discoverable_edges=len(discoverable_parents(truth).edges), collect_seconds=collect_s)
                    rows.append(s)
                    print(f"  {spec:20s} ρ={rho:.1f} samples={ns:5d} {method:6s}: SHD disc {s['shd_disc']:3d} "
                          f"(of {s['discoverable_edges']} edges), fit {s['fit_seconds']:.2f} s", flush=True)
                save()
    return rows


def speed() -> dict:
    world = make_batched(SPEED_SPEC, num_envs=NUM_ENVS, seed=0)
    data, _ = collect_all(world, 1024, seed=0)
    while len(data) < SPEED_ROWS:
        more, _ = collect_all(world, 1024, seed=len(data))
        data = data.concat(more)
    from hrc.discovery import TransitionData
    data = TransitionData(data.x_t[:SPEED_ROWS], data.x_next[:SPEED_ROWS], data.action[:SPEED_ROWS],
                          data.intervened, data.names)
    out = {"rows": len(data), "variables": data.n, "spec": SPEED_SPEC}
    for method in METHODS:
        get_method(method).fit(data)          # warm-up: imports and first-call costs
        times = []
        for rep in range(3 if method != "sdi" else 1):
            r = get_method(method).fit(data)
            times.append(r.fit_seconds)
        out[method] = {"fit_seconds": float(min(times)), "runs": times}
        print(f"  speed {method:6s}: {min(times):.3f} s on {len(data):,} × {data.n}", flush=True)
    return out


def plots(result: dict) -> list[str]:
    """Plotly HTML beside the JSON (also ``--plots-only`` on a partial result file)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    files = []
    mc = result["minecraft"]["summary"]
    fig = go.Figure()
    for key, label in (("shd_true", "SHD vs true graph"), ("shd_disc", "SHD vs discoverable graph")):
        fig.add_bar(name=label, x=list(mc), y=[mc[m][key]["mean"] for m in mc],
                    error_y={"type": "data", "array": [mc[m][key]["std"] for m in mc]})
    fig.add_scatter(name="published (vs true)", x=list(PUBLISHED), y=[PUBLISHED[m]["shd"] for m in PUBLISHED],
                    mode="markers", marker={"symbol": "x", "size": 12})
    fig.update_layout(title="2D-Minecraft (18 recipes): structural Hamming distance, mean ± std over 5 seeds",
                      barmode="group", yaxis_title="SHD")
    p = RESULTS / "discovery_minecraft.html"
    fig.write_html(p, include_plotlyjs="cdn")
    files.append(str(p.relative_to(ROOT)))
    syn = result["synthetic"]
    graphs = sorted({r["graph"] for r in syn}, key=lambda g: (g.split(":")[0], len(g), g))
    noises = sorted({r["noise"] for r in syn})
    fig = make_subplots(rows=len(graphs), cols=len(noises), shared_xaxes=True,
                        subplot_titles=[f"{g}  ρ={n}" for g in graphs for n in noises])
    colors = {"ssd": "#1f77b4", "ssd-l0": "#2ca02c", "sdi": "#d62728"}
    for gi, g in enumerate(graphs):
        for ni, rho in enumerate(noises):
            for m in METHODS:
                sel = sorted((r for r in syn if r["graph"] == g and r["noise"] == rho and r["method"] == m),
                             key=lambda r: r["samples"])
                if sel:
                    fig.add_scatter(x=[r["samples"] for r in sel], y=[r["shd_disc"] for r in sel], name=m,
                                    legendgroup=m, showlegend=gi == 0 and ni == 0, line={"color": colors[m]},
                                    row=gi + 1, col=ni + 1)
    fig.update_xaxes(type="log")
    fig.update_layout(height=260 * len(graphs), title="Synthetic A-SCM: SHD vs discoverable graph by samples per "
                      "intervened variable")
    p = RESULTS / "discovery_synthetic.html"
    fig.write_html(p, include_plotlyjs="cdn")
    files.append(str(p.relative_to(ROOT)))
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a subset of the synthetic grid, 2 Minecraft seeds")
    ap.add_argument("--plots-only", action="store_true", help="redraw the HTML from benchmarks/results/discovery.json")
    ap.add_argument("--append-synthetic", nargs="+", metavar="SPEC",
                    help="run only these synthetic graphs and add them to the existing discovery.json")
    ap.add_argument("--samples", nargs="+", type=int, help="with --append-synthetic: samples per intervened variable")
    ap.add_argument("--noise", nargs="+", type=float, help="with --append-synthetic: noise levels")
    args = ap.parse_args(argv)
    if args.append_synthetic:
        path = RESULTS / "discovery.json"
        result = json.loads(path.read_text(encoding="utf-8"))
        grid = {"graphs": args.append_synthetic, "noise": args.noise or FULL_GRID["noise"],
                "samples": args.samples or FULL_GRID["samples"]}
        result.setdefault("appended_grids", []).append(grid)

        from hrc import provenance
        record = provenance.start(argv)

        def save_appended():
            grid["provenance"] = provenance.finish(record)     # this appended part's own
            path.write_text(json.dumps(result, indent=1), encoding="utf-8")

        synthetic(grid, result["synthetic"], save_appended)
        result["plots"] = plots(result)
        save_appended()
        print("appended to", path.relative_to(ROOT))
        return 0
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.plots_only:
        result = json.loads((RESULTS / "discovery.json").read_text(encoding="utf-8"))
        print("wrote", ", ".join(plots(result)))
        return 0
    t0 = time.perf_counter()
    out = RESULTS / "discovery.json"
    from hrc import provenance
    record = provenance.start(argv)
    result = {"provenance": record, "processor": platform.processor() or platform.machine(),
              "quick": args.quick, "complete": False, "synthetic": []}

    def save():
        result["provenance"] = provenance.finish(record)
        result["wall_seconds"] = time.perf_counter() - t0
        out.write_text(json.dumps(result, indent=1), encoding="utf-8")

    print("2D-Minecraft (all recipes, every subgoal intervened):")
    result["minecraft"] = minecraft(MINECRAFT_SEEDS[:2] if args.quick else MINECRAFT_SEEDS)
    for m, s in result["minecraft"]["summary"].items():
        print(f"  {m:6s} SHD true {s['shd_true']['mean']:.1f} ± {s['shd_true']['std']:.1f} (missing "
              f"{s['missing_true']['mean']:.1f}, extra {s['extra_true']['mean']:.1f}); SHD discoverable "
              f"{s['shd_disc']['mean']:.1f} ± {s['shd_disc']['std']:.1f}; fit {s['fit_seconds']['mean']:.2f} s")
    save()
    print("Speed:")
    result["speed"] = speed()
    save()
    print("Synthetic:")
    synthetic(QUICK_GRID if args.quick else FULL_GRID, result["synthetic"], save)
    result["complete"] = True
    result["plots"] = plots(result)
    save()
    print(f"wrote {out.relative_to(ROOT)} and {', '.join(result['plots'])} in {result['wall_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
