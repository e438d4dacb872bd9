"""Recovery: what the loop does for a candidate that keeps failing, and when nothing is reachable
(docs/method.md §9, "The loop" and "Hidden EVs").

A candidate that ends ``RecoveryConfig.rounds`` rounds not controllable (or a round blocked)
is queued for a recovery: extra trajectories that hold its estimated parents, then discovery is
refitted and the candidate retried, once per held set. When nothing is reachable and nothing is
left to intervene on, an *empty recovery* samples the held set again, exploring to the episode's
end (``RecoveryConfig.empty_*``), before the run ends "controllable set empty". A candidate
that fails again after a recovery with the same held set is *stuck*: its primitive step limit is
doubled (``RecoveryConfig.step_limit_growths``).

Every function here reads and updates the loop's :class:`~hrc.engine.state.EngineState` and
reads the :class:`~hrc.engine.config.HRCConfig`; the engine runs the sampling itself
(``HRCEngine._recover``), with the plans (:mod:`hrc.sampling.plans`) and Δ that
:func:`recovery_plans` gives.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from hrc.engine.config import HRCConfig
from hrc.engine.state import EngineState
from hrc.sampling.plans import Plan, empty_plans, factorial_plans, targeted_plans


def queue_recovery(state: EngineState, config: HRCConfig, pending: Sequence[int],
                   blocked: Sequence[int] = ()) -> bool:
    """Count a failed round for every pending candidate; queue those due a recovery: after
    ``recovery.rounds`` failed rounds, or at once when the round left it ``blocked`` (at or below
    keep_threshold and not rising; the goal training first under recovery.goal_first_rounds is blocked
    without being set aside). True when a recovery is queued."""
    for i in pending:
        state.failed_rounds[i] = state.failed_rounds.get(i, 0) + 1
    if not config.recovery.rounds:
        return False
    held = state.held_set()
    grow_stuck_step_limits(state, config, pending, held)
    due = [i for i in pending if (state.failed_rounds[i] >= config.recovery.rounds or i in blocked)
           and held and state.recovered_with.get(i) != held]
    if not due:
        return False
    state.memory_shown = True   # RecoveryConfig.episode_memory "on-failure": shown from the next step on
    state.recovery_queue = due
    for i in due:
        state.set_aside.pop(i, None)   # re-queued after the refit
        if i in state.reachable:
            state.reachable.remove(i)
    return True


def stuck(state: EngineState, config: HRCConfig, i: int, held: list[int]) -> bool:
    """Candidate i has failed ``recovery.rounds`` rounds again after a recovery with this very held
    set: more data did not change its estimated parents, and its policy still cannot reach it."""
    return state.failed_rounds.get(i, 0) >= config.recovery.rounds and state.recovered_with.get(i) == held


def grow_stuck_step_limits(state: EngineState, config: HRCConfig, pending: Sequence[int], held: list[int]) -> None:
    """RecoveryConfig.step_limit_growths: a stuck candidate gets its primitive step limit doubled and its
    rounds afresh (it leaves the set-aside list; the stall count restarts, as after an acceptance)."""
    if not config.recovery.step_limit_growths:
        return
    base = config.policy.step_limit
    for i in pending:
        h = state.step_limits.get(i, base)
        if stuck(state, config, i, held) and h < base * 2 ** config.recovery.step_limit_growths:
            state.step_limits[i] = 2 * h
            state.failed_rounds[i] = 0
            state.set_aside.pop(i, None)
            if i not in state.reachable:
                state.reachable.append(i)
            state.stall_rounds = 0


def undecided_children(data_x: np.ndarray, data_xn: np.ndarray, held: Sequence[int], state: EngineState,
                       config: HRCConfig) -> list[int]:
    """Subgoals outside the held set that turned on in D, but fewer than
    ``RecoveryConfig.empty_min_positives`` times: too few for SSD to accept or refuse an edge
    with confidence, so more rows from the held states can still decide them."""
    if len(data_x) == 0:
        return []
    n = data_x.shape[1]
    turned_on = ((data_xn[:, :n] == 1) & (data_x[:, :n] == 0)).sum(axis=0)
    return [i for i in range(n) if i not in held and i not in state.hierarchy
            and 0 < turned_on[i] < config.recovery.empty_min_positives]


def queue_empty_recovery(state: EngineState, config: HRCConfig,
                         undecided: Callable[[tuple[int, ...]], list[int]]) -> bool:
    """Where the run would end "controllable set empty" (CS empty, stall rounds spent, no recovery
    due; RecoveryConfig.empty_rounds): an empty recovery first collects more data holding
    IS ∪ CS and discovery is refitted, so a child whose activations were too rare for SSD gets more
    positives, and a set-aside candidate is judged again on more data. ``undecided(held)`` lists the
    children still undecided (:func:`undecided_children`); past ``recovery.empty_rounds`` a held set
    gets another round only while one is left, up to ``recovery.empty_max_rounds``."""
    held = tuple(state.held_set())
    used = state.empty_recoveries.get(held, 0)
    if not held or not config.recovery.empty_rounds or used >= config.recovery.empty_max_rounds:
        return False
    if used >= config.recovery.empty_rounds and not undecided(held):
        return False
    state.empty_recoveries[held] = used + 1
    state.recovery_queue = []
    return True


def queue_blind_sampling(state: EngineState, config: HRCConfig, ece_defined: bool) -> bool:
    """RankingConfig.blind_samplings: before an ece or hybrid choice while ECE toward the goal is undefined
    on the model the rule ranks on (``ece_defined`` False: the goal has never turned on in D), a factorial
    sampling of IS and a random half of CS is due, at most ``blind_samplings`` per held set, and only
    when there are at least two candidates to tell apart (docs/method.md, "The blind phase")."""
    from hrc.ranking.rules import ORACLE_PREFIX, RULES_NEEDING_MECHANISMS

    base = config.rule.removeprefix(ORACLE_PREFIX)
    choosable = len(state.controllable) + len(state.deferred)
    if not config.ranking.blind_samplings or base not in RULES_NEEDING_MECHANISMS or ece_defined or choosable < 2:
        return False
    held = tuple(state.held_set())
    used = state.blind_samplings.get(held, 0)
    if used >= config.ranking.blind_samplings:
        return False
    state.blind_samplings[held] = used + 1
    state.blind_sampling_due = True
    state.recovery_queue = []
    return True


def recovery_plans(state: EngineState, config: HRCConfig, held: list[int], rng: np.random.Generator,
                   episode_steps: int) -> tuple[list[Plan], int]:
    """The plans and Δ of the recovery now due: a blind-phase factorial sampling when one is due (Δ as in
    every sampling), targeted when candidates are queued (Δ too), else an empty recovery exploring on
    to the episode's end (``recovery.empty_delta``; 0: the episode's length ``episode_steps``)."""
    n = config.samples_per_iteration
    if state.blind_sampling_due:
        return factorial_plans(held, state.controllable, n, rng), config.delta
    if state.recovery_queue:
        return targeted_plans(state.recovery_queue, state.hierarchy, held, 3 * n, rng), config.delta
    return empty_plans(held, n), int(config.recovery.empty_delta or episode_steps)
