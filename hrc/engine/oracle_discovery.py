"""``discovery="oracle"``: the true graph in the place of a discovery result.

Same surface as :class:`hrc.discovery.DiscoveryResult` where the engine reads it (graph,
edges, edge scores, found, reachable, mechanisms, compare), so the loop is unchanged.
Useful for tests and as an upper bound on what discovery can give the loop.
"""

from __future__ import annotations

from typing import Iterable

from hrc.graphs import ACTION, SubgoalGraph, compare_graphs, discoverable_parents


class OracleDiscovery:
    method = "oracle"

    def __init__(self, graph: SubgoalGraph, intervened: Iterable[int], mechanisms) -> None:
        self.graph = graph
        self.intervened = frozenset(intervened)
        # found: nodes the data could show turning on = every node whose parents are all intervened
        self.found = frozenset(i for i in range(graph.n) if set(graph.parents[i]) <= self.intervened)
        self.mechanisms = mechanisms
        self.fit_seconds = 0.0
        self.edge_scores = {e: 1.0 for e in self.edges()}

    @property
    def names(self) -> tuple[str, ...]:
        return self.graph.names

    def edges(self) -> list[tuple[str, str]]:
        g = self.graph
        return sorted([(g.names[p], g.names[i]) for p, i in g.edges] + [(ACTION, g.names[r]) for r in g.roots])

    def reachable(self, intervened=None, controllable=()) -> frozenset[int]:
        iv = set(self.intervened if intervened is None else intervened)
        skip = iv | set(controllable)
        return frozenset(i for i in self.found if i not in skip)

    def held_parents(self, i: int, intervened=None) -> tuple[int, ...]:
        return tuple(self.graph.parents[i])

    def compare(self, truth: SubgoalGraph, twins=(), full: SubgoalGraph | None = None) -> dict:
        if full is not None and tuple(full.names) != self.names:  # hidden subgoals: see DiscoveryResult.compare
            from hrc.graphs.hidden import hidden_comparison, marginalise
            return hidden_comparison(self.edges(), marginalise(full, [n for n in full.names if n not in self.names]),
                                     twins)
        out = {}
        for label, ref in (("true", truth), ("discoverable", discoverable_parents(truth, twins))):
            out[label] = compare_graphs(self.graph, ref).to_dict()
        out["marginalised"] = out["true"]
        return out
