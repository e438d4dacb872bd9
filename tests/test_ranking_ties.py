"""Tie-breaks (lowest-g, first-accepted) and the undefined-ECE case (goal never seen in the data)."""

import numpy as np
import pytest

from hrc.engine import HRCEngine, InterventionChosen
from hrc.graphs import AND, SubgoalGraph
from hrc.ranking import RULES, UNDEFINED_ECE, TrueModel, rank
from tests.engine_fixtures import small


def rng(seed=0):
    return np.random.default_rng(seed)


def two_paths():
    """r1 → y → goal and r2 → goal: r2 is one step from the goal, r1 two; r3 has no path."""
    names = ["r1", "r2", "r3", "y", "goal"]
    return SubgoalGraph.from_edges(names, [("r1", "y"), ("y", "goal"), ("r2", "goal")], "goal", AND)


@pytest.mark.parametrize("rule", ["ece", "hybrid", "shortest-path"])
def test_undefined_ece_is_worded_and_the_fallback_decides(rule):
    graph = two_paths()
    cs, g = ["r3", "r1", "r2"], {"r1": 1.0, "r2": 2.0, "r3": 3.0}
    res = rank(rule, cs, [], TrueModel(graph), "goal", g, rng(), n_rollouts=16, horizon=5, goal_in_data=False)
    assert res.ece_defined is False and res.to_dict(graph.names)["ece_defined"] is False
    if rule != "shortest-path":
        assert res.tie_break.startswith(f"ECE toward the goal is undefined: {UNDEFINED_ECE}; fell back to shortest-path")
        assert all(c.ece is None for c in res.candidates)      # undefined, not 0
    # the fallback (lowest f = g + h) decides: f(r1) = 1 + 2, f(r2) = 2 + 1, f(r3) = inf; then lowest g → r1
    assert graph.names[res.chosen] == "r1" and "lowest g picked r1" in res.tie_break
    by = {graph.names[c.subgoal]: c for c in res.candidates}
    assert (by["r1"].f, by["r2"].f, by["r3"].f) == (3.0, 3.0, float("inf"))
    assert by["r3"].to_dict(graph.names)["h"] is None and not by["r3"].to_dict(graph.names)["has_path"]


def test_undefined_ece_consumes_the_same_randomness_as_a_defined_one():
    # the rollouts' block is drawn even when nothing is estimated: the stream does not depend on the data
    graph = two_paths()
    a, b = rng(5), rng(5)
    for r, seen in ((a, True), (b, False)):
        rank("hybrid", ["r1", "r2"], [], TrueModel(graph), "goal", {"r1": 1.0, "r2": 1.0}, r,
             n_rollouts=16, horizon=5, goal_in_data=seen)
    assert a.random() == b.random()


def test_first_accepted_is_the_published_stable_order():
    # every ECE is 0 (r2, r3 have no path): lowest-g takes the lowest g, first-accepted the first in CS order
    names = ["r1", "r2", "r3", "y", "goal"]
    graph = SubgoalGraph.from_edges(names, [("r1", "y"), ("y", "goal")], "goal", AND)
    g = {"r2": 2.0, "r3": 1.0}
    low = rank("ece", ["r2", "r3"], ["r1"], TrueModel(graph), "goal", g, rng(), n_rollouts=16, horizon=5)
    first = rank("ece", ["r2", "r3"], ["r1"], TrueModel(graph), "goal", g, rng(), n_rollouts=16, horizon=5,
                 tie_break="first-accepted")
    assert names[low.chosen] == "r3" and "lowest g picked r3" in low.tie_break
    assert names[first.chosen] == "r2" and "first accepted picked r2" in first.tie_break
    assert "fell back to the first accepted candidate" in first.tie_break
    flipped = rank("ece", ["r3", "r2"], ["r1"], TrueModel(graph), "goal", g, rng(), n_rollouts=16, horizon=5,
                   tie_break="first-accepted")
    assert names[flipped.chosen] == "r3"                         # the order given is the order used


def test_lowest_g_consults_the_path_where_first_accepted_does_not():
    # ECE ties at 0 within Δ = 1 (both goal paths need ≥ 2 steps); r2 has the shorter estimated path
    names = ["r1", "r2", "a", "b", "c", "goal"]
    graph = SubgoalGraph.from_edges(names, [("r1", "a"), ("a", "b"), ("b", "goal"), ("r2", "c"), ("c", "goal")],
                                    "goal", AND)
    g = {"r1": 1.0, "r2": 1.5}      # f(r1) = 1 + h 3 = 4, f(r2) = 1.5 + h 2 = 3.5
    kw = dict(n_rollouts=16, horizon=1)
    low = rank("ece", ["r1", "r2"], [], TrueModel(graph), "goal", g, rng(), **kw)
    first = rank("ece", ["r1", "r2"], [], TrueModel(graph), "goal", g, rng(), tie_break="first-accepted", **kw)
    assert low.tie_break.startswith("all ECE = 0") and first.tie_break.startswith("all ECE = 0")
    assert names[low.chosen] == "r2" and "lowest f = g + h picked r2 (3.5)" in low.tie_break
    assert names[first.chosen] == "r1" and "first accepted picked r1" in first.tie_break


@pytest.mark.parametrize("rule", RULES)
def test_every_rule_accepts_both_tie_breaks(rule):
    graph = two_paths()
    for tb in ("lowest-g", "first-accepted"):
        res = rank(rule, ["r1", "r2", "r3"], [], TrueModel(graph, 0.5), "goal", {"r1": 1.0, "r2": 2.0, "r3": 3.0},
                   rng(), n_rollouts=16, horizon=5, tie_break=tb)
        assert graph.names[res.chosen] in ("r1", "r2", "r3")
    with pytest.raises(ValueError, match="unknown tie_break 'newest'; valid: lowest-g, first-accepted"):
        rank(rule, ["r1"], [], TrueModel(graph), "goal", {"r1": 1.0}, rng(), tie_break="newest")


def test_engine_says_the_goal_has_not_appeared_in_the_data_yet():
    # tree b=2, d=4 explored Δ = 3 steps from the empty state: the goal (a leaf three activations
    # below the root) cannot have turned on in the first iteration's data
    eng = HRCEngine(small(env="tree:b=2,d=4", discovery="ssd", delta=3))
    events = eng.run("intervention")
    ev = events[-1]
    assert isinstance(ev, InterventionChosen) and not eng.data_xn[:, eng.goal].any()
    assert ev.ece_defined is False and UNDEFINED_ECE in ev.tie_break
    assert all(c["ece"] is None for c in ev.candidates)
