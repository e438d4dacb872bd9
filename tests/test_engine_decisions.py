"""The loop's decisions through their public functions, on hand-made states (no world, no policies):
hrc.engine.pacing.after_evaluation, the recoveries of hrc.engine.recovery and the plans of
hrc.sampling.plans."""

from __future__ import annotations

import numpy as np

from hrc.engine import recovery
from hrc.engine.candidate_stats import CandidateStats
from hrc.engine.config import HRCConfig, RecoveryConfig
from hrc.engine.pacing import Next, after_evaluation, round_open
from hrc.engine.state import EngineState
from hrc.sampling.plans import empty_plans, intervention_plans, targeted_plans

GOAL = 9


def state(**kw) -> EngineState:
    s = EngineState()
    for k, v in kw.items():
        setattr(s, k, v)
    return s


def stats(attempts: int, wins: int) -> CandidateStats:
    st = CandidateStats()
    for k in range(attempts):
        st.record(k < wins, window=100)
    return st


def decide(s: EngineState, cfg: HRCConfig, training_probes: int = 0, recover: bool = False,
           empty: bool = False) -> Next:
    calls = {"recovery": [], "empty": 0}

    def queue(pending, blocked):
        calls["recovery"].append((list(pending), list(blocked)))
        return recover

    def queue_empty():
        calls["empty"] += 1
        return empty

    nxt = after_evaluation(s, cfg, GOAL, training_probes, queue, queue_empty)
    decide.calls = calls
    return nxt


def test_the_run_ends_when_the_goal_is_controllable_and_trained_or_the_budget_is_spent():
    cfg = HRCConfig(budget=1000)
    assert decide(state(controllable=[GOAL], success=0.95), cfg) == Next("finish", "goal controllable")
    assert decide(state(controllable=[GOAL], success=0.5), cfg) == Next("train")   # trains on toward 0.9
    assert decide(state(reachable=[1]), cfg, training_probes=1000) == Next("finish", "budget")


def test_the_rule_waits_while_a_candidate_has_attempts_left_in_its_round():
    cfg = HRCConfig(attempts_per_iteration=10)
    s = state(reachable=[1, 2], controllable=[3], stats={1: stats(10, 0), 2: stats(4, 0)})
    assert round_open(s, cfg, [1, 2]) and decide(s, cfg) == Next("train")
    s.stats[2] = stats(10, 9)
    assert not round_open(s, cfg, [1, 2])


def test_a_failing_candidate_is_set_aside_and_reported_blocked_then_the_rule_chooses():
    cfg = HRCConfig(attempts_per_iteration=10)
    s = state(reachable=[1, 2], controllable=[3], stats={1: stats(10, 0), 2: stats(10, 6)})
    assert decide(s, cfg) == Next("choose")
    assert decide.calls["recovery"] == [([1, 2], [1])]          # 1 failed flat; 2 is rising
    assert s.set_aside == {1: ()} and s.reachable == [2] and s.iteration == 1
    assert all(st.round_attempts == 0 for st in s.stats.values())   # a new round


def test_a_due_recovery_comes_before_the_choice():
    cfg = HRCConfig(attempts_per_iteration=10)
    s = state(reachable=[1], controllable=[3], stats={1: stats(10, 0)})
    assert decide(s, cfg, recover=True) == Next("recover") and s.iteration == 0


def test_on_demand_intervenes_on_the_demanded_subgoal_once_controllable_and_waits_while_it_learns():
    cfg = HRCConfig(attempts_per_iteration=10)
    s = state(reachable=[], controllable=[4], demanded=[4], intervened=[0])
    assert decide(s, cfg) == Next("sample") and s.intervened == [0, 4] and s.controllable == [] and s.demanded == []
    s = state(reachable=[4], controllable=[3], demanded=[4], stats={4: stats(10, 7)})
    assert decide(s, cfg) == Next("train") and s.demanded == [4]


def test_with_nothing_left_the_empty_recovery_is_asked_before_the_run_ends():
    cfg = HRCConfig(recovery=RecoveryConfig(max_stall_rounds=0))
    s = state(intervened=[0])
    assert decide(s, cfg, empty=True) == Next("recover") and decide.calls["empty"] == 1
    assert decide(state(intervened=[0]), cfg) == Next("finish", "controllable set empty")


def test_a_recovery_falls_due_after_its_rounds_once_per_held_set():
    cfg = HRCConfig(recovery=RecoveryConfig(rounds=2, step_limit_growths=0))
    s = state(intervened=[0], reachable=[1], hierarchy={0: (), 1: (0,)})
    assert not recovery.queue_recovery(s, cfg, [1]) and s.failed_rounds == {1: 1}
    assert recovery.queue_recovery(s, cfg, [1]) and s.recovery_queue == [1] and s.reachable == []
    assert s.memory_shown                                      # episode memory shows from the first due recovery
    s.recovered_with[1] = s.held_set()
    assert not recovery.queue_recovery(s, cfg, [1])            # not again with the same held set


def test_empty_recoveries_are_bounded_and_go_on_only_while_a_child_is_undecided():
    cfg = HRCConfig(recovery=RecoveryConfig(empty_rounds=1, empty_max_rounds=3))
    s = state(intervened=[0])
    assert recovery.queue_empty_recovery(s, cfg, lambda held: [])
    assert not recovery.queue_empty_recovery(s, cfg, lambda held: [])          # past its rounds, nothing undecided
    assert recovery.queue_empty_recovery(s, cfg, lambda held: [5])             # a child still undecided
    assert recovery.queue_empty_recovery(s, cfg, lambda held: [5])
    assert not recovery.queue_empty_recovery(s, cfg, lambda held: [5])         # the bound
    x = np.zeros((4, 3), dtype=np.uint8)
    xn = x.copy()
    xn[0, 2] = xn[1, 1] = 1
    few = HRCConfig(recovery=RecoveryConfig(empty_min_positives=2))
    assert recovery.undecided_children(x, xn, [0], state(), few) == [1, 2]


def test_the_plans():
    assert intervention_plans([0, 3], 3, 4, 1) == [[(0, 3)]] * 3 + [[(3,)]]
    assert intervention_plans([], -1, 2, 0) == [[()], [()]]
    plans = empty_plans([0, 1, 2], 3)
    assert plans[:3] == [[(0, 1, 2)]] * 3 and plans[3:6] == [[(0,)], [(1,)], [(2,)]]
    assert plans[6:] == [[(1, 2)], [(0, 2)], [(0, 1)]]
    a = targeted_plans([5], {5: (1,)}, [0, 1, 2], 9, np.random.default_rng(0))
    b = targeted_plans([5], {5: (1,)}, [0, 1, 2], 9, np.random.default_rng(0))
    assert a == b and all((1 in p[0]) != (k % 3 == 2) for k, p in enumerate(a))   # the parent left out every third
