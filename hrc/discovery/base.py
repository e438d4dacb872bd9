"""Shared machinery of the discovery methods: from per-child parent choices to a result.

Every method implements ``select(table, child) -> ChildSelection`` (which intervened
variables are the child's parents, with a score each); :func:`assemble` turns the
choices into a :class:`~hrc.discovery.result.DiscoveryResult` the same way for all of
them (found nodes, AND/OR types, mechanisms, acyclicity), so methods differ only in how
they pick parents.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import time
from dataclasses import dataclass, field, replace

import numpy as np

from hrc.discovery.data import TransitionData
from hrc.discovery.groups import indistinguishable_groups
from hrc.discovery.result import DiscoveryResult, Mechanisms
from hrc.discovery.stats import CleanTable, choose_type, clean_table
from hrc.graphs import ACTION, AND, OR, SubgoalGraph
from hrc.graphs.acyclic import acyclic_edges as _acyclic

MIN_ACTIVATIONS = 1
"""Clean-row activations needed to call a node *found*. One suffices: in a clean row only
intervened subgoals are on, so an activation there shows the node can be turned on from
IS ∪ {A} (worlds without spurious activations; raise it for noisy logs)."""


@dataclass(frozen=True)
class ChildSelection:
    parents: tuple[int, ...]                 # subgoal indices (subset of the intervened set)
    scores: dict[int, float] = field(default_factory=dict)   # parent -> method-native score


class DiscoveryMethod(ABC):
    """Base class: ``fit(data, goal=None) -> DiscoveryResult``."""

    name = "base"

    def __init__(self, min_activations: int = MIN_ACTIVATIONS):
        if min_activations < 1:
            raise ValueError("min_activations must be ≥ 1")
        self.min_activations = int(min_activations)

    def params(self) -> dict:
        return {"min_activations": self.min_activations}

    @abstractmethod
    def select(self, table: CleanTable, child: int) -> ChildSelection:
        """Choose the parents (and AND/OR type) of one child from the clean-row table."""

    def prepare(self, table: CleanTable, data: TransitionData) -> None:
        """Hook for methods that fit all children jointly (SDI)."""

    def fit(self, data: TransitionData, goal: int | str | None = None,
            groups: tuple[tuple[int, ...], ...] | None = None) -> DiscoveryResult:
        """``groups``: the data's indistinguishable groups when the caller has them already (the engine
        computes them to choose its sources); None computes them here."""
        if not isinstance(data, TransitionData):
            raise ValueError(f"fit expects TransitionData, got {type(data).__name__}")
        t0 = time.perf_counter()
        table = clean_table(data)
        found = table.clean_activations() >= self.min_activations
        self.prepare(table, data)
        selections = [self.select(table, i) if found[i] else ChildSelection(()) for i in range(data.n)]
        # an A edge needs activations from the empty state (see hrc.discovery.stats)
        root_ok = table.empty_on >= self.min_activations
        found = found & np.array([bool(s.parents) or bool(root_ok[i]) for i, s in enumerate(selections)])
        result = assemble(self.name, data, table, selections, found, goal, self.params())
        if groups is None:
            groups = indistinguishable_groups(data.x_t, data.x_next)
        return replace(result, fit_seconds=time.perf_counter() - t0, groups=tuple(groups))


def _resolve_goal(names: tuple[str, ...], goal: int | str | None) -> int:
    if goal is None:
        return len(names) - 1
    if isinstance(goal, str):
        if goal not in names:
            raise ValueError(f"goal {goal!r} is not one of the subgoals: {', '.join(names)}")
        return names.index(goal)
    g = int(goal)
    if not 0 <= g < len(names):
        raise ValueError(f"goal index {g} is out of range for {len(names)} subgoals")
    return g


def assemble(method: str, data: TransitionData, table: CleanTable, selections: list[ChildSelection],
             found: np.ndarray, goal: int | str | None, params: dict) -> DiscoveryResult:
    n = data.n
    names = data.names
    scored = [(float(sel.scores.get(p, 0.0)), p, i) for i, sel in enumerate(selections) for p in sel.parents]
    kept = _acyclic(n, scored)
    parents = [tuple(sorted(p for p in selections[i].parents if (p, i) in kept)) for i in range(n)]
    # a node that lost every parent to a cycle has no evidence of being a child of A
    found = found & np.array([bool(parents[i]) or not selections[i].parents for i in range(n)])
    is_and = np.ones(n, dtype=bool)
    q_true = np.zeros(n)
    q_false = np.zeros(n)
    scores: dict[tuple[str, str], float] = {}
    for i in range(n):
        if not found[i]:
            continue
        cands, x, n_on, n_off = table.child_problem(i)
        cols = [cands.index(p) for p in parents[i]]
        and_type, fit = choose_type(x, n_on, n_off, cols)
        is_and[i], q_true[i], q_false[i] = and_type, fit.q_true, fit.q_false
        if parents[i]:
            for p in parents[i]:
                scores[(names[p], names[i])] = float(selections[i].scores.get(p, 0.0))
        else:
            # Decision: the score of an A edge is the node's activation probability per random step.
            scores[(ACTION, names[i])] = float(fit.q_true)
    graph = SubgoalGraph(names, tuple(AND if a else OR for a in is_and), tuple(parents), _resolve_goal(names, goal))
    mech = Mechanisms(tuple(parents), is_and, q_true, q_false, found.copy())
    return DiscoveryResult(method, graph, frozenset(int(i) for i in np.flatnonzero(found)), scores, mech,
                           data.intervened, 0.0, len(data), table.n_clean, params)
