"""Discovered and truth side by side: one layout for every pane, truth mode
marks only discovered edges as correct, and style overrides reach the drawn page."""

from __future__ import annotations

import json
import re

import pytest


from app.screens.explore_panels.graph import pane_captions
from app.views import graph_view as G
from hrc.graphs import discoverable_parents, tree_graph


@pytest.fixture(scope="module")
def tree():
    g = tree_graph(2, 4, seed=0)
    return g, discoverable_parents(g)


def _some_estimate(g, k=10):
    true = sorted(g.edge_names(include_action=True))
    extra = [(true[0][1], true[-1][1])]  # one wrong edge
    return true[:k] + extra, true


def test_truth_mode_marks_only_discovered_edges_correct(tree):
    g, d = tree
    est, true = _some_estimate(g)
    truth = G.overlay_view(g, d, est, show="truth")
    by = {(e.source, e.target): e.status for e in truth.edges}
    assert set(by) == set(true)  # the truth pane draws the true edges, and only those
    # Reason: a true edge that was not discovered is never "correct" (never 24 correct with 10 discovered).
    assert truth.counts["correct"] == len(set(est) & set(true)) == 10
    assert truth.counts["missing"] + truth.counts["undiscoverable"] == len(true) - 10
    assert truth.counts["extra"] == 0
    disc = G.overlay_view(g, d, est, show="estimate")
    assert disc.counts["correct"] == 10 and disc.counts["extra"] == 1 and disc.counts["missing"] == 0
    # The captions count edges between subgoals, as `hrc graph` does; the A -> root edges apart.
    left, right = pane_captions(disc, truth)
    from_a = [e for e in true if e[0] == G.ACTION]
    found_a = len(set(est) & set(from_a))
    assert left.startswith(f"{11 - found_a} edges between subgoals estimated: {10 - found_a} correct · 1 extra")
    assert left.endswith(f"(+{found_a} from A)")
    assert right.startswith(f"{len(true) - len(from_a)} true edges between subgoals: {10 - found_a} discovered")
    assert right.endswith(f"(+{len(from_a)} from A)")


def test_the_true_edge_count_is_the_one_hrc_graph_prints():
    from hrc.envs import make_batched

    g = make_batched("minecraft", 1, 0).subgoal_graph
    truth = G.overlay_view(g, discoverable_parents(g), [], show="truth")
    _, right = pane_captions(truth, truth)
    # `hrc graph --env minecraft --goal iron` prints "18 subgoals, 26 edges between subgoals, 2 root subgoal(s)".
    n_sub = len(g.edge_names(include_action=False))
    assert right.startswith(f"{n_sub} true edges between subgoals") and right.endswith("(+2 from A)")


def test_every_mode_has_the_same_node_positions(tree):
    g, d = tree
    est, _ = _some_estimate(g)
    views = [G.overlay_view(g, d, e, show=m) for m in G.VIEW_MODES for e in ([], est)]
    pos = [{n.name: (n.x, n.y) for n in v.nodes} for v in views]
    assert all(p == pos[0] for p in pos)
    assert len(set(pos[0].values())) == len(pos[0])  # distinct places
    # ... and the drawn pages carry those positions, whatever edges each pane holds.
    def drawn(view):
        nodes = json.loads(re.search(r"nodes = new vis\.DataSet\((\[.*?\])\);", G.graph_to_html(view), re.S).group(1))
        return {n["id"]: (n["x"], n["y"]) for n in nodes}
    a, b = G.side_by_side_views(g, d, est)
    assert drawn(a) == drawn(b) == {k: v for k, v in pos[0].items()}
    assert a.height == b.height


def test_style_overrides_reach_the_page(tree):
    g, d = tree
    name = g.names[3]
    edge = sorted(g.edge_names(include_action=True))[0]
    view = G.overlay_view(g, d, [], show="truth",
                          node_styles={name: {"color": {"background": "#999999"}}},
                          edge_styles={edge: {"dashes": [3, 3]}})
    assert G.view_from_key(view.key()).key() == view.key()  # still a plain-string cache key
    html = G.graph_to_html(view)
    nodes = json.loads(re.search(r"nodes = new vis\.DataSet\((\[.*?\])\);", html, re.S).group(1))
    node = next(n for n in nodes if n["id"] == name)
    assert node["color"]["background"] == "#999999" and "border" in node["color"]  # merged, not replaced
    edges = json.loads(re.search(r"edges = new vis\.DataSet\((\[.*?\])\);", html, re.S).group(1))
    assert next(e for e in edges if (e["from"], e["to"]) == edge)["dashes"] == [3, 3]


def test_unknown_mode_is_refused(tree):
    g, d = tree
    with pytest.raises(ValueError, match="show must be one of"):
        G.overlay_view(g, d, [], show="both")


def test_wide_graphs_get_shorter_panes(tree):
    g, d = tree
    a, b = G.side_by_side_views(g, d, [])
    # A tree's 8-leaf row is 7 gaps wide: fitted to a half-width pane it needs far less height
    # than the level count alone asks for (otherwise the picture is a thin strip in a tall canvas).
    assert a.height == b.height < G.overlay_view(g, d, []).height
    deep = tree_graph(1, 8, seed=0)  # a chain: narrow, so its panes keep the full height
    a, _ = G.side_by_side_views(deep, discoverable_parents(deep), [])
    assert a.height == G.overlay_view(deep, discoverable_parents(deep), []).height


def test_tree_labels_read_at_14_px_in_a_side_by_side_pane():
    # Reason: unfitted, the 8 leaves of the classroom tree come out about 8 px high on a projector. Rows are
    # compressed and staggered so the fitted drawing keeps every label at 14 px or more.
    for g in (tree_graph(2, 4, seed=0), tree_graph(2, 5, seed=0), tree_graph(3, 4, seed=0)):
        _, truth = G.side_by_side_views(g, discoverable_parents(g), [])
        assert G.label_screen_px(truth) >= G.MIN_LABEL_PX, g.n
        pos = {(n.x, n.y) for n in truth.nodes}
        assert len(pos) == len(truth.nodes)  # staggering never puts two nodes on one place
    # Neighbours on one sub-row keep their labels apart (the estimate of the boxes' width).
    _, truth = G.side_by_side_views(tree_graph(2, 4, seed=0), discoverable_parents(tree_graph(2, 4, seed=0)), [])
    rows: dict = {}
    for n in truth.nodes:
        rows.setdefault(n.y, []).append(n)
    for row in rows.values():
        xs = sorted(n.x for n in row)
        widest = max(G.label_width(n.name) for n in row)
        assert all(b - a >= widest for a, b in zip(xs, xs[1:]))


def test_no_edge_is_drawn_on_top_of_another():
    # An edge and its reverse (a discovered edge the wrong way round beside the missing true one)
    # would share one vertical curve, and an edge that skips a level would run over the edges
    # through the level between: both are drawn as arcs; every other edge keeps the shared curve.
    from hrc.graphs import graph_from_json
    g = graph_from_json({"directed": True, "graph": {"goal": "c"},
                         "nodes": [{"id": "A"}, {"id": "a", "type": "and"}, {"id": "b", "type": "and"},
                                   {"id": "c", "type": "and"}],
                         "edges": [{"source": "A", "target": "a"}, {"source": "a", "target": "b"},
                                   {"source": "b", "target": "c"}, {"source": "a", "target": "c"}]})
    view = G.overlay_view(g, discoverable_parents(g), [("A", "a"), ("b", "a"), ("b", "c"), ("a", "c")],
                          show="overlay")
    html = G.graph_to_html(view)
    edges = {(e["from"], e["to"]): e for e in
             json.loads(re.search(r"edges = new vis\.DataSet\((\[.*?\])\);", html, re.S).group(1))}
    arcs = {k for k, e in edges.items() if e.get("smooth", {}).get("type") == "curvedCW"}
    assert arcs == {("a", "b"), ("b", "a"), ("a", "c")}, arcs
    assert edges[("a", "b")]["dashes"]          # the missing true edge, dashed, now beside its reverse
