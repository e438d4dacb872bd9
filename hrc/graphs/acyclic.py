"""Breaking the cycles of per-child parent choices: one rule for discovery and the ranking model.

Decision: when the parents chosen child by child form cycles, keep edges greedily by
descending score (ties: lower parent, then lower child index) and drop each edge that would
close a cycle, i.e. the weakest edge of every cycle. The result is always a DAG.
"""

from __future__ import annotations


def acyclic_edges(n: int, scored_edges: list[tuple[float, int, int]]) -> set[tuple[int, int]]:
    """The (parent, child) pairs kept from ``(score, parent, child)`` triples over ``n`` nodes."""
    kids: list[set[int]] = [set() for _ in range(n)]
    kept: set[tuple[int, int]] = set()

    def reaches(a: int, b: int) -> bool:
        stack, seen = [a], {a}
        while stack:
            u = stack.pop()
            if u == b:
                return True
            for v in kids[u] - seen:
                seen.add(v)
                stack.append(v)
        return False

    for _, p, c in sorted(scored_edges, key=lambda e: (-e[0], e[1], e[2])):
        if not reaches(c, p):
            kids[p].add(c)
            kept.add((p, c))
    return kept
