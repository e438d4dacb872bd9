"""The frontier score (pregoal_score = frontier): ranking before the goal has appeared in D."""

import json

import numpy as np
import pytest

from hrc.engine import HRCConfig, InterventionChosen
from hrc.ranking import FRONTIER_DECIDED, UNDEFINED_ECE, frontier_effects, frontier_of, rank
from hrc.ranking.data_model import AllDataModel
from hrc.ranking.ece import draw_uniforms
from tests.engine_fixtures import assert_resume_is_exact, transitions_from_rows
from tests.test_engine_loop import small

NAMES = ("a", "b", "c", "goal")
# random play from the empty state: a and b turn on; with a on, c turns on (a → c); b leads
# nowhere D has seen; the goal never turned on (its ECE is undefined)
ROWS = [((), (), 40), ((), ("a",), 10), ((), ("b",), 10),
        (("a",), ("a",), 20), (("a",), ("a", "c"), 10), (("b",), ("b",), 30)]


def model():
    return AllDataModel.fit(*transitions_from_rows(ROWS, NAMES), NAMES, "goal")


def i(*names):
    return frozenset(NAMES.index(n) for n in names)


G = {"a": 2.0, "b": 1.0}      # b became controllable first: the fallback (lowest g) picks b


def test_the_frontier_is_what_d_saw_turn_on_outside_is_and_cs():
    m = model()
    assert frontier_of(m, i(), [0, 1], NAMES.index("goal")) == [NAMES.index("c")]
    assert frontier_of(m, i("a"), [1], NAMES.index("goal")) == [NAMES.index("c")]
    assert frontier_of(m, i(), [0, 1, 2], NAMES.index("goal")) == []
    assert frontier_of(object(), i(), [0], 3) == []            # a model without seen_on: no frontier


def test_a_candidate_reaching_the_frontier_scores_above_zero_and_a_dead_end_exactly_zero():
    m = model()
    u = draw_uniforms(np.random.default_rng(0), 5, 512, len(NAMES))
    est = frontier_effects(m, [NAMES.index("c")], i(), [(i("a"), i("b")), (i("b"), i("a"))], u)
    # a → c at P = 10/31 per step: within Δ = 5, P(c on) = 1 − (21/31)^5 ≈ 0.86
    assert est.score[0] == pytest.approx(1 - (21 / 31) ** 5, abs=4 * est.se[0] + 0.01)
    assert est.score[1] == 0.0 and est.se[1] == 0.0   # b reaches no frontier variable: an exact 0 (paired draws)


@pytest.mark.parametrize("rule", ["hybrid", "ece"])
def test_the_frontier_score_decides_while_the_goal_is_unseen(rule):
    m = model()
    res = rank(rule, ["b", "a"], [], m, "goal", G, np.random.default_rng(0), n_rollouts=64, horizon=5,
               goal_in_data=False, pregoal_score="frontier")
    assert NAMES[res.chosen] == "a" and res.ece_defined is False and res.plan == [res.chosen]
    assert res.tie_break.startswith(f"ECE toward the goal is undefined: {UNDEFINED_ECE}; {FRONTIER_DECIDED}")
    by = {NAMES[c.subgoal]: c.to_dict(NAMES) for c in res.candidates}
    assert by["a"]["frontier"] > 0.5 and by["b"]["frontier"] == 0.0 and by["a"]["ece"] is None
    old = rank(rule, ["b", "a"], [], m, "goal", G, np.random.default_rng(0), n_rollouts=64, horizon=5,
               goal_in_data=False)
    assert NAMES[old.chosen] == "b"                  # today's fallback: lowest g


def test_no_frontier_effect_is_exactly_the_fallback_with_the_same_randomness():
    m = model()
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    new = rank("hybrid", ["b"], ["a"], m, "goal", {"b": 1.0}, r1, n_rollouts=32, horizon=5,
               goal_in_data=False, pregoal_score="frontier")
    old = rank("hybrid", ["b"], ["a"], m, "goal", {"b": 1.0}, r2, n_rollouts=32, horizon=5, goal_in_data=False)
    assert new.chosen == old.chosen and FRONTIER_DECIDED not in new.tie_break
    assert r1.random() == r2.random()                # the same draws were consumed


@pytest.mark.parametrize("rule", ["hybrid", "ece", "random", "shortest-path"])
def test_once_the_goal_is_in_the_data_the_rule_is_exactly_todays(rule):
    m = model()
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    new = rank(rule, ["b", "a"], [], m, "goal", G, r1, n_rollouts=32, horizon=5, pregoal_score="frontier")
    old = rank(rule, ["b", "a"], [], m, "goal", G, r2, n_rollouts=32, horizon=5)
    assert new.to_dict(NAMES) == old.to_dict(NAMES) and r1.random() == r2.random()


def test_bad_value_is_one_clear_line():
    with pytest.raises(ValueError, match=r"unknown pregoal_score 'novelty'; valid: fallback, frontier"):
        HRCConfig(pregoal_score="novelty").validate()
    with pytest.raises(ValueError, match=r"unknown pregoal_score 'x'; valid: fallback, frontier"):
        rank("hybrid", ["a"], [], model(), "goal", {"a": 1.0}, np.random.default_rng(0), pregoal_score="x")


def test_option_round_trips_through_json_and_the_cli_set():
    import argparse

    from hrc.engine.cli import build_config, register

    cfg = HRCConfig(pregoal_score="frontier")
    assert HRCConfig().pregoal_score == "fallback"
    assert HRCConfig.from_dict(json.loads(cfg.to_json())) == cfg
    p = argparse.ArgumentParser()
    register(p.add_subparsers(dest="command"))
    args = p.parse_args(["run", "--out", "x", "--set", "pregoal_score=frontier"])
    assert build_config(args).pregoal_score == "frontier"


def test_checkpoint_keeps_the_option_and_resume_is_exact(tmp_path):
    # tree b=2, d=4 (seed 3): the goal stays unseen for the first choices, so the score decides some of them
    whole = assert_resume_is_exact(small(env="tree:b=2,d=4", discovery="ssd", pregoal_score="frontier"), tmp_path)
    assert any(isinstance(e, InterventionChosen) and FRONTIER_DECIDED in e.tie_break for e in whole.events)
