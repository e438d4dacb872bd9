"""Ranking: the model of the true graph, and bad input refused with clear messages."""

import numpy as np
import pytest

from hrc.graphs import SubgoalGraph
from hrc.ranking import RULES, LearnedModel, TrueModel, rank


def graph():
    # a (root) → c (AND of a, b) ← b (root); a → d (OR of a, b) ← b
    return SubgoalGraph.from_edges(["a", "b", "c", "d"], [("a", "c"), ("b", "c"), ("a", "d"), ("b", "d")],
                                   "c", {"a": "and", "b": "and", "c": "and", "d": "or"})


def test_true_model_follows_and_or_rules_with_persistence():
    m = TrueModel(graph(), activation_prob=0.5, noise=0.2)
    x = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 1]], dtype=bool)
    p = m.prob_on(x)
    due = (1 - 0.2) * 0.5        # (1 − ρ)·p_act when the condition holds
    np.testing.assert_allclose(p, [[due, due, 0, 0],        # roots are always due (children of A)
                                   [1, due, 0, due],        # a on: stays on; d (OR) due; c (AND) not
                                   [1, 1, due, due],        # both on: c due too
                                   [1, 1, 1, 1]])           # persistence


def test_learned_model_delegates_to_the_mechanisms():
    class Mech:
        def prob_on(self, x):
            return np.full(x.shape, 0.25)
    m = LearnedModel(graph(), Mech())
    assert m.prob_on(np.zeros((2, 4), bool)).shape == (2, 4)


BASE = dict(controllable=["a", "b"], intervened=[], goal="c", g_costs={"a": 1.0, "b": 1.0})


def call(rule="ece", model=None, **kw):
    args = {**BASE, **kw}
    return rank(rule, args.pop("controllable"), args.pop("intervened"), model or TrueModel(graph()),
                args.pop("goal"), args.pop("g_costs"), args.pop("rng", np.random.default_rng(0)), **args)


def test_unknown_rule_lists_the_valid_ones():
    with pytest.raises(ValueError) as e:
        call("astar")
    assert "unknown ranking rule 'astar'" in str(e.value)
    assert all(r in str(e.value) for r in RULES)


def test_empty_controllable_set_is_a_clear_error():
    with pytest.raises(ValueError, match="controllable set is empty"):
        call(controllable=[])


@pytest.mark.parametrize("kw, message", [
    (dict(controllable=["zz"]), "unknown node 'zz'"),
    (dict(controllable=[7]), "neither a node name nor an index"),
    (dict(intervened=["a"]), "both intervened on and controllable: a"),
    (dict(g_costs={"a": 1.0}), "no value for controllable subgoal\\(s\\) b"),
    (dict(g_costs={"a": 1.0, "b": float("nan")}), "g cost of 'b'"),
    (dict(g_costs=None), "needs g_costs"),
    (dict(goal="nope"), "unknown node 'nope'"),
    (dict(n_rollouts=1), "n_rollouts must be an integer"),
    (dict(horizon=0), "horizon must be an integer"),
    (dict(rollouts=10), "unknown ranking option\\(s\\) rollouts; valid: n_rollouts"),
    (dict(rng=0), "numpy Generator"),
])
def test_bad_input_is_refused_with_a_message_naming_it(kw, message):
    with pytest.raises(ValueError, match=message):
        call(**kw)


def test_causal_rules_need_mechanisms_but_path_rules_take_a_bare_graph():
    with pytest.raises(ValueError, match="TrueModel"):
        call("hybrid", model=graph())
    assert call("shortest-path", model=graph()).chosen in (0, 1)
    assert call("random", model=graph(), g_costs=None).chosen in (0, 1)


def test_a_broken_model_is_reported():
    class Bad:
        graph = graph()

        def prob_on(self, x):
            return np.full(x.shape, 2.0)
    with pytest.raises(ValueError, match="outside \\[0, 1\\]"):
        call("ece", model=Bad())


def test_true_model_refuses_bad_parameters():
    with pytest.raises(ValueError, match="noise"):
        TrueModel(graph(), noise=0.5)
    with pytest.raises(ValueError, match="one value per node"):
        TrueModel(graph(), activation_prob=[0.5, 0.5])
    with pytest.raises(ValueError, match="\\[0, 1\\]"):
        TrueModel(graph(), activation_prob=1.5)
