"""Pacing: where the loop goes after each training chunk and its evaluation (docs/method.md §3 and
§9, "The loop").

Algorithm 1 trains the reachable set, then ranks. Here a round of training is open while some
candidate that is not controllable has attempts left of its own ``attempts_per_iteration``; when
it closes, candidates that are not rising are set aside, recoveries fall due
(:mod:`hrc.engine.recovery`), a subgoal chosen under ``reachable_training="on-demand"`` is
intervened on once it is controllable, and only then does the rule choose again.
:func:`after_evaluation` returns that decision as a :class:`Next`; it never samples or trains.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from hrc.engine.config import HRCConfig
from hrc.engine.state import EngineState

PHASES = ("train", "recover", "sample", "choose", "finish")


@dataclass(frozen=True)
class Next:
    """The loop's next phase, and for "finish" the reason the run ends."""

    phase: str
    reason: str | None = None


def ratio(state: EngineState, i: int) -> float:
    """Candidate i's success ratio over its recent attempts (0 before any)."""
    return state.stats[i].ratio if i in state.stats else 0.0


def round_open(state: EngineState, config: HRCConfig, pending: Sequence[int]) -> bool:
    """Is the iteration's training of the reachable set still under way?

    Decision: the round is open while some candidate that is not controllable has attempts left of
    its own ``attempts_per_iteration``; the rule chooses only after that, so every reachable
    candidate had its full chance before the ranking (Algorithm 1: train R, then RANK)."""
    return any((state.stats[i].round_attempts if i in state.stats else 0) < config.attempts_per_iteration
               for i in pending)


def goal_trains_first(state: EngineState, config: HRCConfig, goal: int, pending: Sequence[int]) -> bool:
    """RecoveryConfig.goal_first_rounds: the goal is reachable, not controllable, and has ended fewer than
    that many rounds (this one included) not controllable with its current estimated parents."""
    return goal in pending and state.failed_rounds.get(goal, 0) + 1 < config.recovery.goal_first_rounds


def after_evaluation(state: EngineState, config: HRCConfig, goal: int, training_probes: int,
                     queue_recovery: Callable[[list[int], list[int]], bool],
                     queue_empty_recovery: Callable[[], bool],
                     queue_blind_sampling: Callable[[], bool] = lambda: False) -> Next:
    """Where the loop goes after a training chunk and its evaluation; updates the round's
    bookkeeping in ``state`` (set-aside candidates, round counters, the demanded subgoal).
    ``queue_recovery(pending, blocked)`` and ``queue_empty_recovery()`` queue a recovery and say
    whether one is due (:mod:`hrc.engine.recovery`); ``queue_blind_sampling()`` does the same for a
    factorial sampling before a blind choice (RankingConfig.blind_samplings)."""
    s = state
    if goal in s.controllable and (s.success >= config.goal_target_success
                                   or s.goal_extra_used >= config.goal_extra_attempts):
        return Next("finish", "goal controllable")
    if training_probes >= config.budget:
        return Next("finish", "budget")
    pending = [i for i in s.reachable if i not in s.controllable]
    if goal in s.controllable:
        return Next("train")  # the goal trains on (capped by goal_extra_attempts)
    if pending and round_open(s, config, pending):
        return Next("train")
    # the iteration's training budget is spent (or every candidate is controllable)
    goal_first = goal_trains_first(s, config, goal, pending)
    blocked = []
    for i in pending:
        start = s.stats[i].round_start_ratio if i in s.stats else 0.0
        rising = ratio(s, i) >= start + config.recovery.min_improvement
        if ratio(s, i) <= config.keep_threshold and not rising:
            if not (goal_first and i == goal):
                s.set_aside[i] = s.hierarchy.get(i, ())
            blocked.append(i)    # the goal under goal-first trains on, but its recovery is due now
    s.reachable = [i for i in pending if i not in s.set_aside]
    s.round_attempts = 0
    for st in s.stats.values():
        st.new_round()
    if queue_recovery(pending, blocked):
        return Next("recover")
    if s.demanded:                   # HRCConfig.reachable_training "on-demand"
        x = s.demanded[0]
        if x in s.controllable:      # the chosen subgoal is controllable now: intervene on it
            s.demanded = []
            s.intervened.append(x)
            s.controllable.remove(x)
            return Next("sample")
        if x in s.reachable:
            return Next("train")     # still learning: the rule does not choose again meanwhile
        s.demanded = []              # set aside: the rule chooses again
    if goal_first:
        return Next("train")         # RecoveryConfig.goal_first_rounds: no new choice while the reachable goal trains
    if s.controllable or s.deferred:
        if queue_blind_sampling():
            return Next("recover")   # RankingConfig.blind_samplings: the choice waits for the factorial sampling
        s.iteration += 1
        return Next("choose")
    if s.stall_rounds < config.recovery.max_stall_rounds and (pending or s.set_aside):
        # nothing to intervene on: give every reachable candidate (set-aside ones too) another round
        s.stall_rounds += 1
        s.reachable = sorted(set(pending) | {i for i in s.set_aside if i in s.hierarchy})
        s.set_aside.clear()
        return Next("train")
    if s.stall_rounds < config.recovery.max_stall_rounds and s.intervened and not pending and not s.set_aside:
        # Decision: nothing reachable and nothing to intervene on: sample IS again (D grows), because a
        # child that needs every member of IS together (an AND across branches) may just not have shown up
        s.stall_rounds += 1
        return Next("sample")
    # the stall re-samplings are spent: escalate to recovery samplings that explore to the episode's end
    if queue_empty_recovery():
        return Next("recover")
    return Next("finish", "controllable set empty")
