"""Hand-written graph algorithms vs networkx on a 500-node semi-ER graph.

Times (best of REPEATS, timeit) each algorithm the project writes by hand in
``hrc.graphs.model`` and ``hrc.cost.graph`` against the networkx call that does the same,
so the choice "networkx where it is not slower on the hot paths" is backed by numbers. The
networkx figures include building the DiGraph where the hand-written code needs none (the
graphs are frozen, built once per SubgoalGraph: construction is part of the price).
Both sides are checked to give the same answer first.

    python benchmarks/bench_graph_algorithms.py        # ~10 s; writes benchmarks/results/graph_algorithms.json
"""

from __future__ import annotations

import json
import os
import sys
import timeit
from pathlib import Path

import networkx as nx

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
RESULTS = REPO / "benchmarks" / "results" / "graph_algorithms.json"
REPEATS = int(os.environ.get("REPEATS", "5"))
N, C, SEED = 500, 1.0, 0


def main() -> dict:
    from hrc.cost import CostGraph
    from hrc.graphs import semi_er_graph
    from hrc.graphs.model import _topological_order

    g = semi_er_graph(N, C, seed=SEED)
    parents = g.parents
    edges = [(p, i) for i, ps in enumerate(parents) for p in ps]
    mid = N // 2
    root = g.roots[0]

    def digraph():
        d = nx.DiGraph()
        d.add_nodes_from(range(N))
        d.add_edges_from(edges)
        return d

    d = digraph()
    cg = CostGraph.from_subgoal_graph(g)

    def nx_levels(dg):
        lv = [0] * N
        for k, gen in enumerate(nx.topological_generations(dg)):
            for v in gen:
                lv[v] = k
        return tuple(lv)

    def nx_goal_ancestors_mask():
        m = 1 << cg.goal
        for v in nx.ancestors(d, cg.goal):
            m |= 1 << v
        return m

    def hand_goal_ancestors_mask():
        return CostGraph.goal_ancestors.func(cg)

    def nx_path_weight():
        rev = d.reverse(copy=False)
        dist = nx.single_source_dijkstra_path_length(rev, cg.goal, weight=lambda u, v, _: d.out_degree(v))
        return tuple(float(dist.get(i, float("inf"))) for i in range(N))

    pairs = {
        "topological order (Kahn, min index first)": (
            lambda: _topological_order(parents),
            lambda: tuple(nx.lexicographical_topological_sort(digraph()))),
        "ancestors of the goal": (lambda: g.ancestors(g.goal), lambda: frozenset(nx.ancestors(d, g.goal))),
        "ancestors of a middle node": (lambda: g.ancestors(mid), lambda: frozenset(nx.ancestors(d, mid))),
        "descendants of a root": (lambda: g.descendants(root), lambda: frozenset(nx.descendants(d, root))),
        "levels (longest path from a root), DiGraph cached": (g.levels, lambda: nx_levels(d)),
        "levels incl. building the DiGraph": (g.levels, lambda: nx_levels(digraph())),
        "cost: goal ancestors as a bitset": (hand_goal_ancestors_mask, nx_goal_ancestors_mask),
        "cost: shortest-path weights to the goal": (lambda: CostGraph.path_weight_to_goal.func(cg), nx_path_weight),
    }
    from hrc import provenance
    record = provenance.start()
    out = {"provenance": record, "graph": f"semi_er_graph({N}, {C}, seed={SEED})", "edges": len(edges),
           "repeats": REPEATS, "rows": {}}
    for name, (hand, lib) in pairs.items():
        assert hand() == lib(), name            # same answer before timing
        number = 20
        t_hand = min(timeit.repeat(hand, number=number, repeat=REPEATS)) / number
        t_lib = min(timeit.repeat(lib, number=number, repeat=REPEATS)) / number
        out["rows"][name] = {"hand_us": round(t_hand * 1e6, 1), "networkx_us": round(t_lib * 1e6, 1),
                             "networkx_over_hand": round(t_lib / t_hand, 2)}
    out["provenance"] = provenance.finish(record)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
