"""Indistinguishable subgoals: items identical in every row of the data D.

When one action always makes two items together (flour and bran, milled from grain at
the mill), their columns in D are identical: no discovery method can tell which of them
is a parent of anything, or which one its parents act on. Such items are reported as a
*group*, and edges out of a group member are not scored one by one (see
:func:`hrc.graphs.discoverable.discoverable_parents`'s ``twins``).

Decision (the data side): a group is a set of ≥ 2 subgoals whose X_t and X_{t+1} columns
are equal in every row of D and that are on in at least one row (columns that are all
zero only say "never seen", not "the same item").
"""

from __future__ import annotations

import numpy as np


def indistinguishable_groups(x_t: np.ndarray, x_next: np.ndarray) -> tuple[tuple[int, ...], ...]:
    """Groups (sorted tuples, in order of their first member) of columns identical in both arrays."""
    x_t, x_next = np.asarray(x_t), np.asarray(x_next)
    if x_t.shape != x_next.shape or x_t.ndim != 2:
        raise ValueError(f"x_t and x_next must be (rows, n) arrays of one shape, got {x_t.shape} and {x_next.shape}")
    if len(x_t) == 0:
        return ()
    cols = np.concatenate([x_t, x_next], axis=0).astype(bool)
    seen = cols.any(axis=0)
    by_column: dict[bytes, list[int]] = {}
    for i in np.flatnonzero(seen):
        by_column.setdefault(np.packbits(cols[:, i]).tobytes(), []).append(int(i))
    return tuple(sorted(tuple(g) for g in by_column.values() if len(g) > 1))


def with_held_twins(sources, groups) -> frozenset[int]:
    """The intervention sources plus every member of a group that holds one of them.

    Decision: a subgoal whose column equals an intervened one's in every row of D was held by the same
    interventions, as far as any data can tell. Counted as a source, its rows stay clean (the discovery
    methods read only rows where nothing outside the sources is on, see :mod:`hrc.discovery.stats`), so a
    child of the pair is found in the same sampling: without it, every row with flour held has bran on
    outside the sources, and bread, which needs flour and salt, stayed unseen until bran was intervened on
    as well (measured: twin_products, every seed of the suite).
    """
    out = set(sources)
    for g in groups:
        if out & set(g):
            out |= set(g)
    return frozenset(out)
