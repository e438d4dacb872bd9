"""The subgoal-graph core: model, files, generators, discoverable parents, metrics."""

import json
import math
import sys

import networkx as nx
import numpy as np
import pytest

from hrc.graphs import (
    ACTION, AND, OR, GraphError, SubgoalGraph, compare_graphs, discoverable_parents,
    graph_from_json, load_graph, save_graph, semi_er_graph, semi_er_probability, shd, tree_graph,
)
from hrc.graphs.io import MAX_GRAPH_FILE_BYTES


def small_graph(types=AND):
    # wood -> stick; stick, stone -> pickaxe (goal)
    return SubgoalGraph.from_edges(
        ["wood", "stone", "stick", "pickaxe"],
        [("A", "wood"), ("A", "stone"), ("wood", "stick"), ("stick", "pickaxe"), ("stone", "pickaxe")],
        "pickaxe", types)


# ------------------------------------------------------------------ model
def test_model_queries():
    g = small_graph()
    assert g.n == 4 and g.goal_name == "pickaxe"
    assert g.roots == (0, 1)
    assert g.levels() == (0, 0, 1, 2)
    assert g.ancestors("pickaxe") == {0, 1, 2}
    assert g.descendants("wood") == {2, 3}
    assert ("A", "wood") in g.edge_names() and ("A", "wood") not in g.edge_names(include_action=False)
    assert g.parent_matrix[2, 3] and not g.parent_matrix[3, 2]
    on = np.array([1, 0, 1, 0], bool)
    assert not g.can_activate(3, on)  # AND pickaxe needs stone too
    assert g.with_goal("stick").goal_name == "stick"


def test_networkx_and_node_link_round_trip(tmp_path):
    g = small_graph({"pickaxe": OR})
    assert SubgoalGraph.from_networkx(g.to_networkx()) == g
    assert graph_from_json(json.loads(json.dumps(g.to_dict()))) == g
    for ext in (".json", ".graphml"):
        p = save_graph(g, tmp_path / f"g{ext}")
        assert load_graph(p) == g
    dot = save_graph(g, tmp_path / "g.dot").read_text()
    assert '"stick" -> "pickaxe"' in dot and "shape=ellipse" in dot  # OR drawn as an ellipse


def _write(tmp_path, data, name="bad.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data, encoding="utf-8")
    return p


def _doc(nodes, edges, goal="b"):
    return {"graph": {"goal": goal}, "nodes": [{"id": n} for n in nodes],
            "edges": [{"source": s, "target": t} for s, t in edges]}


@pytest.mark.parametrize("data, message", [
    (_doc(["a", "b"], [("A", "a"), ("a", "b"), ("b", "a")]), "cycle"),
    (_doc(["a", "b"], [("A", "a"), ("a", "b"), ("b", "b")]), "self-loop"),
    (_doc(["a", "b"], [("A", "a"), ("a", "zz")]), "unknown node 'zz'"),
    (_doc(["a", "b"], [("A", "a"), ("a", "b")], goal="nope"), "final goal 'nope'"),
    ({"nodes": [{"id": "a"}], "edges": [{"source": "A", "target": "a"}]}, "missing final goal"),
    (_doc(["a", "b"], [("A", "a")]), "no path from the root"),
    (_doc(["a", "a", "b"], [("A", "a"), ("a", "b")]), "duplicate node name 'a'"),
    ({"graph": {"goal": "a"}, "nodes": [{"id": "a", "type": "xor"}], "edges": [{"source": "A", "target": "a"}]},
     "expected 'and' or 'or'"),
    ({"graph": {"goal": "a"}, "nodes": "a", "edges": []}, "'nodes' must be a list"),
    ({"graph": {"goal": "a"}, "nodes": [{"id": 3}], "edges": []}, "ids must be non-empty strings"),
    ([1, 2], "top level must be a JSON object"),
])
def test_bad_graph_files_are_refused_with_a_clear_message(tmp_path, data, message):
    with pytest.raises(GraphError, match=message):
        load_graph(_write(tmp_path, data))


def test_bad_encodings_sizes_and_syntax(tmp_path):
    p = tmp_path / "latin.json"
    p.write_bytes('{"nodes": ["caf\xe9"]}'.encode("latin-1"))
    with pytest.raises(GraphError, match="not valid UTF-8"):
        load_graph(p)
    with pytest.raises(GraphError, match="not valid JSON"):
        load_graph(_write(tmp_path, "{nodes: }"))
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(MAX_GRAPH_FILE_BYTES + 1)
    with pytest.raises(GraphError, match="too large"):
        load_graph(big)
    with pytest.raises(GraphError, match="does not exist"):
        load_graph(tmp_path / "missing.json")
    with pytest.raises(GraphError, match="not valid GraphML"):
        load_graph(_write(tmp_path, "<graphml><oops", "g.graphml"))


def test_reserved_action_name_and_bad_types_in_code():
    with pytest.raises(GraphError, match="reserved"):
        SubgoalGraph.from_edges(["A"], [], "A")
    with pytest.raises(GraphError, match="expected 'and' or 'or'"):
        SubgoalGraph.from_edges(["a"], [], "a", types="nand")


# ------------------------------------------------------------------ generators
def test_tree_shape():
    g = tree_graph(3, 3)
    assert g.n == 13 and g.goal == 12 and g.roots == (0,)
    assert g.parents[12] == (3,) and g.parents[1] == (0,)
    assert max(g.levels()) == 2
    assert tree_graph(3, 9).n == 9841
    with pytest.raises(GraphError, match="depth"):
        tree_graph(3, 0)


def test_semi_er_probability_and_edge_density():
    assert semi_er_probability(100, 0.5) == pytest.approx(0.5 * math.log(100) / 99)
    n, c = 200, 1.0
    counts = [len(semi_er_graph(n, c, seed=s).edges) for s in range(5)]
    # Expected drawn edges p·n(n−1)/2 = c·log(n)·n/2 ≈ 530, plus an edge 0→j for each parentless j
    # (≈ Σ_j (1−p)^j ≈ 1/p ≈ 37): the mean must land near 567, far from other conventions.
    expected = c * math.log(n) * n / 2 + 1 / semi_er_probability(n, c)
    assert abs(np.mean(counts) - expected) / expected < 0.1
    g = semi_er_graph(n, c, seed=0)
    assert g.roots == (0,) and g.goal == n - 1 and not g.unreachable()
    assert set(g.types) == {AND, OR}
    assert semi_er_graph(n, c, seed=3) == semi_er_graph(n, c, seed=3)
    assert semi_er_graph(n, c, seed=3) != semi_er_graph(n, c, seed=4)
    assert set(semi_er_graph(30, 0.5, node_types="or").types) == {OR}
    with pytest.raises(GraphError, match=r"\(0, 1\]"):
        semi_er_graph(10, 1.5)


# ------------------------------------------------------------------ discoverable parents
def test_discoverable_and_chain_hides_the_implied_parent():
    # i AND with parents j, k where k (AND) needs j: k on implies j on, so no valid pair has
    # k on and j toggling -> j -> i is not discoverable; k -> i is.
    g = SubgoalGraph.from_edges(["j", "k", "i"], [("j", "k"), ("j", "i"), ("k", "i")], "i")
    assert discoverable_parents(g).edge_names() == [("A", "j"), ("j", "k"), ("k", "i")]


def test_discoverable_or_child():
    # i OR with parents j, k (k AND-needs j): j can be on with k off -> j discoverable;
    # k cannot be on with j off -> k -> i not discoverable.
    g = SubgoalGraph.from_edges(["j", "k", "i"], [("j", "k"), ("j", "i"), ("k", "i")], "i", {"i": OR})
    assert discoverable_parents(g).edge_names() == [("A", "j"), ("j", "i"), ("j", "k")]


def test_discoverable_or_route_keeps_the_parent():
    # As the AND case, but k is OR with a second route r -> k: k can be on via r while j is
    # off, so j -> i becomes discoverable again.
    g = SubgoalGraph.from_edges(["j", "r", "k", "i"],
                                [("j", "k"), ("r", "k"), ("j", "i"), ("k", "i")], "i", {"k": OR})
    assert ("j", "i") in discoverable_parents(g).edge_names()


def test_discoverable_independent_parents_all_kept():
    g = small_graph()
    assert discoverable_parents(g) == g


def _lines_run(fn, *args) -> int:
    """How many lines of ``fn``'s own module run during ``fn(*args)``: a count of work that does not
    depend on the machine or its load."""
    module = fn.__code__.co_filename
    count = 0

    def local(frame, event, arg):
        nonlocal count
        if event == "line":
            count += 1
        return local

    def calls(frame, event, arg):
        return local if frame.f_code.co_filename == module else None

    before = sys.gettrace()
    sys.settrace(calls)
    try:
        fn(*args)
    finally:
        sys.settrace(before)
    return count


def test_discoverable_work_grows_quadratically_not_faster():
    # One O(n) pass per node with AND children and per OR edge: doubling a semi-ER graph about
    # quadruples the work (measured x4.3); a pass per pair of nodes, or worse, at least doubles that.
    small = sum(_lines_run(discoverable_parents, semi_er_graph(100, 1.0, seed=s)) for s in (0, 1))
    large = sum(_lines_run(discoverable_parents, semi_er_graph(200, 1.0, seed=s)) for s in (0, 1))
    assert large < 6 * small, (small, large)


def test_discoverable_at_500_nodes():
    g = semi_er_graph(500, 1.0, seed=0)
    d = discoverable_parents(g)
    assert d.edges <= g.edges and all(d.parents[i] for i in range(1, g.n))


# ------------------------------------------------------------------ metrics
def test_shd_missing_and_extra():
    truth = small_graph()
    est = truth.with_parents([(), (), (0,), (1, 0)])  # stick -> pickaxe missing, wood -> pickaxe extra
    cmp = compare_graphs(est, truth)
    assert (cmp.shd, cmp.missing, cmp.extra) == (2, 1, 1)
    assert cmp.missing_edges == (("stick", "pickaxe"),) and cmp.extra_edges == (("wood", "pickaxe"),)
    assert shd(truth, truth) == 0
    # With action edges: an estimate that makes stick a root adds A -> stick.
    est2 = truth.with_parents([(), (), (), (1, 2)])
    assert compare_graphs(est2, truth, include_action=True).extra_edges == (("A", "stick"),)


def test_hand_written_graph_algorithms_agree_with_networkx():
    # model.py and cost/graph.py keep hand-written traversals because networkx is 1.3-10x
    # slower on them (benchmarks/bench_graph_algorithms.py); networkx is the reference here,
    # on random graphs where a wrong traversal would show (many parents, long paths).
    from hrc.cost import CostGraph

    for seed in range(30):
        g = semi_er_graph(40, 1.0, seed=seed)
        d = nx.DiGraph()
        d.add_nodes_from(range(g.n))
        d.add_edges_from((p, i) for i, ps in enumerate(g.parents) for p in ps)
        assert g.topological_order == tuple(nx.lexicographical_topological_sort(d))
        for v in range(g.n):
            assert g.ancestors(v) == nx.ancestors(d, v)
            assert g.descendants(v) == nx.descendants(d, v)
        levels = [0] * g.n
        for k, generation in enumerate(nx.topological_generations(d)):
            for v in generation:
                levels[v] = k
        assert g.levels() == tuple(levels)
        cg = CostGraph.from_subgoal_graph(g)
        assert cg.goal_ancestors == sum(1 << v for v in nx.ancestors(d, g.goal) | {g.goal})
        dist = nx.single_source_dijkstra_path_length(d.reverse(), g.goal, weight=lambda u, v, _: d.out_degree(v))
        assert cg.path_weight_to_goal == tuple(float(dist.get(v, math.inf)) for v in range(g.n))
