"""Discovered and truth side by side (issue 12, item 4): one layout for every pane, truth mode
marks only discovered edges as correct, and style overrides reach the drawn page."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.screens.explore_panels.graph import pane_captions  # noqa: E402
from app.views import graph_view as G  # noqa: E402
from hrc.graphs import discoverable_parents, tree_graph  # noqa: E402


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
    # Reason: the bug drew every true edge "correct" (24 correct with 10 discovered).
    assert truth.counts["correct"] == len(set(est) & set(true)) == 10
    assert truth.counts["missing"] + truth.counts["undiscoverable"] == len(true) - 10
    assert truth.counts["extra"] == 0
    disc = G.overlay_view(g, d, est, show="estimate")
    assert disc.counts["correct"] == 10 and disc.counts["extra"] == 1 and disc.counts["missing"] == 0
    left, right = pane_captions(disc, truth)
    assert left.startswith("11 edges estimated: 10 correct · 1 extra")
    assert right.startswith(f"{len(true)} true edges: 10 discovered")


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
    # than the level count alone asks for (the picture was a thin strip in a tall canvas).
    assert a.height == b.height == G.MIN_PANE_PX < G.overlay_view(g, d, []).height
    deep = tree_graph(1, 8, seed=0)  # a chain: narrow, so its panes keep the full height
    a, _ = G.side_by_side_views(deep, discoverable_parents(deep), [])
    assert a.height == G.overlay_view(deep, discoverable_parents(deep), []).height
