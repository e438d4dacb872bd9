"""Whether a world's final goal can be achieved at all, checked before any work.

``hrc run`` has always refused an unreachable goal; ``hrc graph`` and ``hrc discover``
use the same test from here. In a synthetic world every node of a valid graph can be
turned on; in a crafting world an item is obtainable only through a recipe whose
station or resource is actually placed (``counts`` may set an object's count to 0, and
``layout=task`` places only what the goal uses).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from hrc.envs.recipes import RecipeBook
from hrc.graphs import SubgoalGraph


def achievable_items(book: RecipeBook, counts: Mapping[str, int]) -> np.ndarray:
    """Boolean (n,) vector: items some action sequence can obtain with these object counts."""
    ok = np.zeros(len(book.items), dtype=bool)
    changed = True
    while changed:  # fixed point: an item is obtainable by a recipe whose object is placed
        changed = False
        for r in book.recipes:
            i = book.item_index(r.item)
            if not ok[i] and counts.get(r.at, 0) > 0 and all(ok[book.item_index(q)] for q in r.requires):
                ok[i] = changed = True
    return ok


def check_goal_reachable(graph: SubgoalGraph, env: str, book: RecipeBook | None = None,
                         counts: Mapping[str, int] | None = None) -> None:
    """ValueError (the wording of ``hrc run``) when the goal of ``graph`` can never be achieved."""
    ok = achievable_items(book, counts) if book is not None and counts is not None else graph.achievable()
    if not ok[graph.goal]:
        missing = [graph.names[i] for i in sorted(graph.ancestors(graph.goal) | {graph.goal}) if not ok[i]]
        raise ValueError(f"goal {graph.goal_name!r} is unreachable in {env}: "
                         f"no sequence of actions can achieve {', '.join(missing)}")


def check_world_goal(world, env: str) -> None:
    """The same for a built batched world (crafting worlds carry their book and counts)."""
    check_goal_reachable(world.subgoal_graph, env, world.book, world.counts)
