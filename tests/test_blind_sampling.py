"""RankingConfig.blind_samplings: while ECE toward the goal is undefined, an ece or hybrid choice first waits
for a factorial sampling (IS and a random half of CS), once per held set (docs/method.md, "The blind phase")."""

import numpy as np
import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.config import RankingConfig
from hrc.engine.recovery import queue_blind_sampling
from hrc.engine.state import EngineState
from hrc.sampling.plans import factorial_plans
from tests.engine_fixtures import assert_resume_is_exact, small

BLIND_WORLD = "generated:seed=0,depth=3,roots=4,distractors=3,shared=1"
"""A small generated world whose goal stays out of D for the first choices (a tree's goal is in D at once)."""


def blind(rule: str = "hybrid", blind_samplings: int = 1, **kw) -> HRCConfig:
    return small(**{"env": BLIND_WORLD, "rule": rule, "budget": 30_000,
                    "ranking": RankingConfig(rollouts=16, blind_samplings=blind_samplings), **kw})


def state(intervened=(0,), controllable=(1, 2)) -> EngineState:
    s = EngineState()
    s.intervened, s.controllable = list(intervened), list(controllable)
    return s


@pytest.mark.parametrize("rule", ["hybrid", "ece"])
def test_due_once_per_held_set_for_rules_that_read_ece(rule):
    cfg, s = blind(rule), state()
    assert queue_blind_sampling(s, cfg, ece_defined=False) and s.blind_sampling_due
    s.blind_sampling_due = False
    assert not queue_blind_sampling(s, cfg, ece_defined=False)      # this held set had its sampling
    s.controllable.append(3)                                         # a new member of CS: a new held set
    assert queue_blind_sampling(s, cfg, ece_defined=False)


@pytest.mark.parametrize("rule, ece_defined, cs, why", [
    ("random", False, (1, 2), "random reads no ECE: a sampling cannot change its draw"),
    ("hybrid", True, (1, 2), "ECE is defined: the rule is not blind"),
    ("hybrid", False, (1,), "one candidate: nothing to tell apart"),
])
def test_not_due(rule, ece_defined, cs, why):
    assert not queue_blind_sampling(state(controllable=cs), blind(rule), ece_defined), why


def test_on_by_default_and_zero_turns_it_off():
    assert HRCConfig().ranking.blind_samplings == 1
    assert not queue_blind_sampling(state(), blind(blind_samplings=0), ece_defined=False)


def test_factorial_plans_hold_is_always_and_each_cs_member_about_half_the_time():
    held, cs = [0, 1, 2, 3, 4], [2, 3, 4]
    plans = factorial_plans(held, cs, 2000, np.random.default_rng(0))
    segments = [p[0] for p in plans]
    assert all(len(p) == 1 and {0, 1} <= set(seg) for p, seg in zip(plans, segments))
    share = {x: np.mean([x in seg for seg in segments]) for x in cs}
    assert all(0.45 < v < 0.55 for v in share.values()), share
    together = np.mean([{2, 3} <= set(seg) for seg in segments])
    assert 0.2 < together < 0.3          # a pair is held together in about a quarter of them
    again = factorial_plans(held, cs, 2000, np.random.default_rng(0))
    assert again == plans                 # drawn from the run's generator: the same seed, the same plans


@pytest.fixture(scope="module")
def blind_hybrid() -> HRCEngine:
    """The blind world's hybrid run, to its end (two tests read it)."""
    eng = HRCEngine(blind())
    eng.run("end")
    return eng


def test_a_blind_hybrid_choice_follows_a_pregoal_sampling_and_the_oracle_never_samples(blind_hybrid):
    eng = blind_hybrid
    events = eng.events
    pregoal = [k for k, e in enumerate(events) if getattr(e, "purpose", None) == "pregoal"]
    blind_choices = [k for k, e in enumerate(events) if e.kind == "InterventionChosen" and not e.ece_defined]
    assert pregoal and blind_choices
    # each factorial sampling is followed by discovery, and comes before the blind choice it served
    assert all(events[k + 1].kind == "GraphUpdated" for k in pregoal)
    assert all(any(p < c for p in pregoal) for c in blind_choices)
    assert len(pregoal) == len(eng.state.blind_samplings)            # once per held set
    held = {tuple(events[k].held) for k in pregoal}
    assert len(held) == len(pregoal)
    oracle = HRCEngine(blind("oracle-hybrid")).run()
    assert not [e for e in oracle if getattr(e, "purpose", None) == "pregoal"]   # ECE is defined on the true model


def test_random_runs_the_same_run_with_it_on():
    """random reads no ECE: the option changes nothing in its run (so its runs are shared with the base loop)."""
    from tests.engine_fixtures import stream
    events = HRCEngine(blind("random")).run()
    off = stream(HRCEngine(blind("random", blind_samplings=0)).run())
    assert stream(events) == off
    # a choice made blind, where a hybrid run samples first: the equality says something
    assert any(e.kind == "InterventionChosen" and not e.ece_defined for e in events)


def test_blind_sampling_resumes_exactly(tmp_path, blind_hybrid):
    assert_resume_is_exact(blind(), tmp_path, whole=blind_hybrid)
