"""Seeded generators of the synthetic graph families of HRC.md §5.

* :func:`tree_graph` — the full b-ary tree of depth d: node 0 is the root subgoal (the
  child of the action ``A``), edges go parent → child, the final goal is the last node
  (a leaf). n = (b^d − 1)/(b − 1).
* :func:`semi_er_graph` — nodes 0…n−1, each edge i→j (i<j) drawn independently with
  p = c·log(n)/(n−1). Node 0 is the start (the only root) and node n−1 the goal.

**Decision** (the publication leaves it open): in the semi-Erdős–Rényi family a node
j > 0 that drew no parent is given the edge 0 → j, so that node 0 is the single start
and every node has a path from it. The probability is exactly c·log(n)/(n−1), natural
log (the published script used c·log(n)/n; ours follows HRC.md §5).
"""

from __future__ import annotations

import math

import numpy as np

from hrc.graphs.model import AND, OR, GraphError, SubgoalGraph
from hrc.limits import MAX_GRAPH_NODES, MAX_TREE_DEPTH

MAX_GENERATED_NODES = MAX_GRAPH_NODES
"""Generated graphs obey the graph files' node bound, so whatever is generated can be written and read back."""


def _check_seed(seed) -> None:
    if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0):
        raise GraphError(f"graph seed must be a non-negative integer, got {seed!r}")


def _types(n: int, node_types: str, rng: np.random.Generator) -> tuple[str, ...]:
    if node_types == "mixed":
        return tuple(AND if b else OR for b in rng.random(n) < 0.5)
    if node_types in (AND, OR):
        return (node_types,) * n
    raise GraphError(f"node_types must be 'mixed', 'and' or 'or', got {node_types!r}")


def tree_size(b: int, d: int) -> int:
    return d if b == 1 else (b**d - 1) // (b - 1)


def tree_graph(b: int, d: int, node_types: str = "mixed", seed: int | None = 0) -> SubgoalGraph:
    """Full b-ary tree with d levels (d = 1 is a single node). Each node has one parent,
    so AND and OR coincide; types are still drawn (seeded) so the field is meaningful."""
    if not isinstance(b, int) or b < 1:
        raise GraphError(f"tree branching b must be an integer ≥ 1, got {b!r}")
    if not isinstance(d, int) or d < 1:
        raise GraphError(f"tree depth d must be an integer ≥ 1, got {d!r}")
    if d > MAX_TREE_DEPTH:
        raise GraphError(f"tree depth d={d:,} exceeds the limit {MAX_TREE_DEPTH}")
    _check_seed(seed)
    if d > 1 and b > MAX_GENERATED_NODES:  # b**d of a huge b is slow to compute; it is over the bound anyway
        raise GraphError(f"a tree with b={b:,}, d={d} has more than {MAX_GENERATED_NODES:,} nodes (the limit)")
    n = tree_size(b, d)
    if n > MAX_GENERATED_NODES:
        raise GraphError(f"a tree with b={b}, d={d} has {n:,} nodes; the limit is {MAX_GENERATED_NODES:,}")
    rng = np.random.default_rng(seed)
    parents = tuple(() if i == 0 else ((i - 1) // b,) for i in range(n))
    names = tuple(f"x{i}" for i in range(n))
    return SubgoalGraph(names, _types(n, node_types, rng), parents, n - 1)


def semi_er_probability(n: int, c: float) -> float:
    """p = c·log(n)/(n−1), HRC.md §5."""
    return c * math.log(n) / (n - 1)


def semi_er_graph(n: int, c: float, node_types: str = "mixed", seed: int | None = 0) -> SubgoalGraph:
    """Semi-Erdős–Rényi G(n, p) DAG over the index order, p = c·log(n)/(n−1), 0 < c ≤ 1."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise GraphError(f"semi-ER size n must be an integer ≥ 2, got {n!r}")
    if n > MAX_GENERATED_NODES:
        raise GraphError(f"semi-ER size n={n:,} exceeds the limit {MAX_GENERATED_NODES:,}")
    if not (isinstance(c, (int, float)) and 0 < c <= 1):
        raise GraphError(f"semi-ER constant c must lie in (0, 1], got {c!r}")
    _check_seed(seed)
    rng = np.random.default_rng(seed)
    p = semi_er_probability(int(n), float(c))
    types = _types(int(n), node_types, rng)
    parents: list[tuple[int, ...]] = [()]
    for j in range(1, int(n)):
        drawn = np.flatnonzero(rng.random(j) < p)
        parents.append(tuple(int(i) for i in drawn) if drawn.size else (0,))
    names = tuple(f"x{i}" for i in range(int(n)))
    return SubgoalGraph(names, types, tuple(parents), int(n) - 1)
