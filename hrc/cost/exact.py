"""Exact expected training cost for small graphs: the Markov chain over intervention sets.

With perfect discovery the controllable set is a function of the intervention set IS, so
the loop is a Markov chain on IS (bitmasks): from IS, x ∈ CS(IS) is chosen with the rule's
probability, the step costs (|IS| + 2)·|newly controllable|, and the chain stops when the
goal becomes controllable. The expected remaining cost V(IS) obeys

    V(IS) = Σ_x π(x | IS) · [ (|IS| + 2)·|CS(IS ∪ {x}) ∖ CS(IS)| + V(IS ∪ {x}) ]

(0 once the goal is controllable), solved by memoised recursion over subsets; the answer is
|roots| (iteration 0, cost 1 each) + V(∅). The preferred sets come from the *definitions*
in :mod:`hrc.cost.rules` (not from the simulation's incremental code), so the
simulation-vs-exact test checks the incremental code too.

Decision (shortest-path and hybrid): their score g(x), the cost accumulated when x became
controllable, depends on the order of past interventions, so for these two rules the chain's
state is IS plus the ages (total − g(x)) of the controllable nodes; the same memoised
recursion runs over that richer state. It is exact, and still small for n ≲ 10–12.
"""

from __future__ import annotations

import sys

from hrc.cost.graph import CostGraph, bits
from hrc.cost.rules import (HYBRID, SHORTEST_PATH, check_error_model, check_rule,
                            choice_distribution, controllable_set, preferred_reference)

EXACT_MAX_NODES = 20   # 2^20 intervention sets: beyond this the memo table would not fit


def exact_expected_cost(graph: CostGraph, rule: str, error_model: str) -> float:
    """Expected total cost E[Σ (k+1)] of ``rule`` under ``error_model`` on ``graph``."""
    check_rule(rule)
    check_error_model(error_model)
    if graph.n > EXACT_MAX_NODES:
        raise ValueError(f"exact expected cost needs a graph of at most {EXACT_MAX_NODES} nodes "
                         f"(the chain has up to 2^n states); this one has {graph.n}")
    history_dependent = rule in (SHORTEST_PATH, HYBRID)
    goal = graph.goal
    cs_of: dict[int, int] = {}

    def cs(is_mask: int) -> int:
        m = cs_of.get(is_mask)
        if m is None:
            m = cs_of[is_mask] = controllable_set(graph, is_mask)
        return m

    memo: dict = {}

    def value(is_mask: int, ages: tuple[tuple[int, int], ...]) -> float:
        """Expected remaining cost from IS; ``ages`` = ((x, total − g(x)), …) for CS."""
        key = (is_mask, ages) if history_dependent else is_mask
        hit = memo.get(key)
        if hit is not None:
            return hit
        cs_mask = cs(is_mask)
        cs_list = bits(cs_mask)
        # g(x) relative to the current total (only differences matter to the rules).
        g_cost = [0.0] * graph.n
        for x, age in ages:
            g_cost[x] = -float(age)
        preferred = preferred_reference(rule, graph, is_mask, g_cost)
        t = bin(is_mask).count("1")
        total = 0.0
        for x, p in choice_distribution(cs_list, preferred, t, error_model):
            nxt = is_mask | 1 << x
            new = cs(nxt) & ~cs_mask
            step = (t + 2) * bin(new).count("1")
            if new >> goal & 1:
                total += p * step
                continue
            next_ages: tuple = ()
            if history_dependent:
                next_ages = tuple(sorted([(y, a + step) for y, a in ages if y != x]
                                         + [(y, 0) for y in bits(new)]))
            total += p * (step + value(nxt, next_ages))
        memo[key] = total
        return total

    roots = bits(cs(0))
    if goal in roots:
        return float(len(roots))
    ages0 = tuple((r, 0) for r in roots) if history_dependent else ()
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * graph.n + 100))
    try:
        return len(roots) + value(0, ages0)
    finally:
        sys.setrecursionlimit(limit)


