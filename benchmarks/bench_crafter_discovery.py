"""Causal discovery on Crafter: SSD, SSD-L0 and SDI against the truth derived from Crafter's table.

    .venv/bin/python benchmarks/bench_crafter_discovery.py            # 2 seeds, 48 samples (about 4 min)
    .venv/bin/python benchmarks/bench_crafter_discovery.py --quick    # 1 seed, 16 samples (about 1 min)

The setting of bench_discovery.py's 2D-Minecraft part, on the ``crafter`` world (64 × 64, creatures
on, 250-step episodes, 8 shared maps): random play plus every achievable subgoal intervened
(``collect_interventions`` with the scripted :class:`~hrc.envs.crafter_oracle.CrafterOracle` as the
controller, Δ = 50, growing chains of 2), every method fitted on the same data; SHD, missing and
extra edges against the true graph and against its discoverable-parent graph. The controller and the
sampler draw from generators spawned from the seed. Writes benchmarks/results/crafter_discovery.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

RESULTS = ROOT / "benchmarks" / "results"
METHODS = ("ssd", "ssd-l0", "sdi")
SPEC = "crafter:size=64,worlds=8"
DELTA = 50
CHAIN = 2
NUM_ENVS = 32
FULL = {"seeds": (0, 1), "samples": 48}
QUICK = {"seeds": (0,), "samples": 16}


def collect(seed: int, samples: int, delta: int = DELTA):
    from hrc.discovery import collect_interventions
    from hrc.envs import make_batched
    from hrc.envs.crafter_oracle import CrafterOracle

    s_world, s_oracle, s_collect = np.random.SeedSequence(seed).spawn(3)
    world = make_batched(SPEC, NUM_ENVS, rng=np.random.default_rng(s_world))
    oracle = CrafterOracle(world, rng=np.random.default_rng(s_oracle))
    rng = np.random.default_rng(s_collect)
    g = world.subgoal_graph
    reachable = [i for i in range(g.n) if g.achievable()[i]]
    a = collect_interventions(world, oracle, [], samples, delta, rng, random_play=True, chain=CHAIN)
    b = collect_interventions(world, oracle, reachable, samples, delta, rng, chain=CHAIN)
    probes = {k: a.probes[k] + b.probes[k] for k in a.probes}
    return world, a.data.concat(b.data), probes, {"A": a.per_target.get("A", 0), **b.per_target}, b.failed


def fit(method: str, data, truth, seed: int) -> dict:
    from hrc.discovery import get_method

    m = get_method(method, seed=seed) if method == "sdi" else get_method(method)
    r = m.fit(data, goal=truth.goal)
    c = r.compare(truth)
    found = [f"{a}->{b}" for a, b in r.edges()]
    return {"shd_true": c["true"]["shd"], "missing_true": c["true"]["missing"], "extra_true": c["true"]["extra"],
            "shd_disc": c["discoverable"]["shd"], "missing_disc": c["discoverable"]["missing"],
            "extra_disc": c["discoverable"]["extra"], "fit_seconds": r.fit_seconds, "edges": found}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one seed, 16 samples per intervened subgoal")
    ap.add_argument("--samples", type=int, help="trajectories per intervened subgoal")
    ap.add_argument("--seeds", type=int, nargs="+", help="seeds")
    ap.add_argument("--delta", type=int, default=DELTA, help="random steps after each intervention (default 50)")
    ap.add_argument("--name", default="crafter_discovery", help="results file benchmarks/results/NAME.json")
    args = ap.parse_args(argv)
    from hrc import provenance
    from hrc.graphs import discoverable_parents

    record = provenance.start(argv)
    p = dict(QUICK if args.quick else FULL)
    if args.samples:
        p["samples"] = args.samples
    if args.seeds:
        p["seeds"] = tuple(args.seeds)
    t_all = time.perf_counter()
    rows = []
    truth = None
    for seed in p["seeds"]:
        t0 = time.perf_counter()
        world, data, probes, per_target, failed = collect(seed, p["samples"], args.delta)
        collect_s = time.perf_counter() - t0
        truth = world.subgoal_graph
        turned_on = (data.x_t == 0) & (data.x_next == 1)
        activations = {name: int(turned_on[:, i].sum()) for i, name in enumerate(data.names)}
        print(f"seed {seed}: {len(data):,} transitions, {probes['total']:,} probes ({probes['reach']:,} reaching), "
              f"{failed} trajectories hit the reach limit, collected in {collect_s:.0f} s", flush=True)
        for method in METHODS:
            s = fit(method, data, truth, seed)
            s.update(seed=seed, method=method, transitions=len(data), probes=probes, collect_seconds=collect_s,
                     rows_per_target=per_target, failed_trajectories=failed, activations=activations)
            rows.append(s)
            print(f"  {method:6s}: SHD true {s['shd_true']:2d} (miss {s['missing_true']}, extra {s['extra_true']}), "
                  f"SHD discoverable {s['shd_disc']:2d} (miss {s['missing_disc']}, extra {s['extra_disc']}), "
                  f"fit {s['fit_seconds']:.1f} s", flush=True)
    disc = discoverable_parents(truth)
    summary = {m: {k: float(np.mean([r[k] for r in rows if r["method"] == m]))
                   for k in ("shd_true", "missing_true", "extra_true", "shd_disc", "missing_disc", "extra_disc",
                             "fit_seconds")} for m in METHODS}
    out = {"setting": {"env": SPEC, "num_envs": NUM_ENVS, "interventions": "all achievable + random play",
                       "samples_per_variable": p["samples"], "delta": args.delta, "chain": CHAIN,
                       "seeds": list(p["seeds"]),
                       "controller": "CrafterOracle (scripted)"},
           "true_edges": sorted(f"{truth.names[a]}->{truth.names[b]}" for a, b in truth.edges),
           "discoverable_edges": sorted(f"{disc.names[a]}->{disc.names[b]}" for a, b in disc.edges),
           "runs": rows, "summary": summary, "wall_seconds": time.perf_counter() - t_all,
           "provenance": provenance.finish(record)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{args.name}.json"
    path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    for m, s in summary.items():
        print(f"{m:6s} mean SHD true {s['shd_true']:.1f}, discoverable {s['shd_disc']:.1f}")
    print(f"wrote {path.relative_to(ROOT)} in {out['wall_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
