"""Scripted oracle controllers: achieve any reachable item / activatable node.

Used by tests, discovery benchmarks and the app's play mode (the Crafter world's controller is
:class:`hrc.envs.crafter_oracle.CrafterOracle`, which ``oracle_controller`` returns for it). ``oracle_controller(world)``
returns a controller with ``.act(idx, targets) -> actions`` for the worlds ``idx``
(indices into the batch) and one target subgoal index per world (or one for all).

**Plan.** For each target the oracle fixes a *plan*: the target plus the ancestors it
needs — every parent of an AND node, and for an OR node the one parent whose own plan
is smallest (ties: lowest index). Decision: the plan is fixed per target (not re-chosen
from what a world already holds), which makes the oracle deterministic and simple.

**Synthetic world.** The action is the first missing plan node in topological order;
its condition always holds (its plan parents come earlier and are on), so the oracle
never wastes an action on a blocked node (noise may still fail it).

**Crafting worlds.** Decision: among the missing plan items whose requirements are
held ("ready"), the oracle takes the one whose object is nearest to the agent (ties:
topological order), walks there along a shortest path (vertical moves first; objects
never block, so Manhattan distance is exact) and uses pickup/transform. Taking the
nearest ready item rather than strictly the topological order keeps the deep Mining
targets (earrings, bracelet, ...) inside the 100-step limit (over 10,000 random layouts
per deep item the longest run took 87 steps). Decision: no BFS is needed — with no
interior walls the world's static cell-to-cell Manhattan matrix *is* the BFS distance
map, and the per-layout direction flags give the next move; the oracle only gathers. When the target is already
held, or no object for a ready item exists on the map (e.g. ``layout="task"`` for
another goal), the oracle returns the item's pickup/transform action, which is harmless.
"""

from __future__ import annotations

import numpy as np

from hrc.graphs import SubgoalGraph
from hrc.envs.crafting import (DOWN, LEFT, PICKUP_ACTION, RIGHT, TRANSFORM_ACTION, UP,
                               BatchedCraftingWorld)
from hrc.envs.recipes import PICKUP
from hrc.envs.synthetic import BatchedSyntheticWorld
from hrc.envs.hidden_world import HiddenEVWorld

_NOT_IN_PLAN = np.iinfo(np.int64).max // 2


def plan_sets(graph: SubgoalGraph, or_choice: list[int] | None = None) -> np.ndarray:
    """(n, n) bool P with P[t, j] true iff j is in target t's plan (t itself included).

    ``or_choice[i]`` forces the parent used by OR node i; by default the parent with the
    smallest plan (ties: lowest index).
    """
    n = graph.n
    plans = np.zeros((n, n), dtype=bool)
    for i in graph.topological_order:
        ps = graph.parents[i]
        plans[i, i] = True
        if not ps:
            continue
        if graph.types[i] == "and" or len(ps) == 1:
            chosen = ps
        elif or_choice is not None and or_choice[i] >= 0:
            chosen = (or_choice[i],)
        else:
            chosen = (min(ps, key=lambda p: (int(plans[p].sum()), p)),)
        for p in chosen:
            plans[i] |= plans[p]
    return plans


def _plan_ranks(graph: SubgoalGraph, plans: np.ndarray) -> np.ndarray:
    """rank[t, j] = topological position of j if j is in t's plan, else a huge number."""
    topo_pos = np.empty(graph.n, dtype=np.int64)
    topo_pos[list(graph.topological_order)] = np.arange(graph.n)
    return np.where(plans, topo_pos[None, :], _NOT_IN_PLAN)


def _targets(targets, size: int) -> np.ndarray:
    t = np.asarray(targets, dtype=np.int64)
    return np.full(size, int(t)) if t.ndim == 0 else t.reshape(-1)


class SyntheticOracle:
    def __init__(self, world: BatchedSyntheticWorld) -> None:
        self.world = world
        self.plans = plan_sets(world.subgoal_graph)
        self._rank = _plan_ranks(world.subgoal_graph, self.plans)

    def act(self, idx, targets) -> np.ndarray:
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        tg = _targets(targets, idx.size)
        held = self.world.items_of(idx)
        cost = np.where(held, _NOT_IN_PLAN, self._rank[tg])
        nxt = np.argmin(cost, axis=1)
        done = cost[np.arange(idx.size), nxt] >= _NOT_IN_PLAN
        return np.where(done, tg, nxt)


class CraftingOracle:
    def __init__(self, world: BatchedCraftingWorld) -> None:
        self.world = world
        book = world.book
        g = world.subgoal_graph
        obj_index = {o: k for k, o in enumerate(book.object_names)}
        n = g.n
        recipe_obj = np.zeros(n, dtype=np.int64)
        recipe_action = np.zeros(n, dtype=np.int64)
        recipe_req = np.zeros(n, dtype=np.int64)
        or_choice = [-1] * n
        base_plans = plan_sets(g)
        for i, item in enumerate(g.names):
            recs = book.recipes_for(item)
            if len(recs) > 1:
                # OR item: the recipe whose (single) requirement has the smallest plan; book order on ties
                def plan_size(r):
                    return int(base_plans[g.index(r.requires[0])].sum())
                best = min(recs, key=plan_size)
                or_choice[i] = g.index(best.requires[0])
            else:
                best = recs[0]
            recipe_obj[i] = obj_index[best.at]
            recipe_action[i] = PICKUP_ACTION if best.op == PICKUP else TRANSFORM_ACTION
            for q in best.requires:
                recipe_req[i] |= 1 << g.index(q)
        self.plans = plan_sets(g, or_choice)
        self._rank = _plan_ranks(g, self.plans)
        self._obj, self._op, self._req = recipe_obj, recipe_action, recipe_req
        self._n = n

    def act(self, idx, targets) -> np.ndarray:
        w = self.world
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        tg = _targets(targets, idx.size)
        rows = np.arange(idx.size)
        bits = w.item_bits(idx)
        held = ((bits[:, None] >> np.arange(self._n)) & 1).astype(bool)
        ready = ~held & ((bits[:, None] & self._req[None, :]) == self._req[None, :])
        dist = w.nearest_distance(idx)[:, self._obj].astype(np.int64)  # (R, n) distance to each item's object
        rank = self._rank[tg]
        cost = np.where(ready & (rank < _NOT_IN_PLAN), dist * (self._n + 1) + rank, _NOT_IN_PLAN)
        item = np.argmin(cost, axis=1)
        done = cost[rows, item] >= _NOT_IN_PLAN
        item = np.where(done, tg, item)
        k = self._obj[item]
        f = w.direction_flags(idx, k)  # right, left, below, above
        action = np.where(f[:, 3] == 1, UP,
                 np.where(f[:, 2] == 1, DOWN,
                 np.where(f[:, 1] == 1, LEFT,
                 np.where(f[:, 0] == 1, RIGHT, self._op[item]))))
        return action.astype(np.int64)


def oracle_controller(world, seed: int = 0):
    """The scripted planner for a batched world (crafting, synthetic or Crafter).

    ``seed`` seeds the Crafter controller's own draws (where to walk when nothing is in reach); the
    other controllers are deterministic."""
    if isinstance(world, HiddenEVWorld):  # the inner world's planner, addressed by visible subgoal
        return world.oracle()
    if isinstance(world, BatchedCraftingWorld):
        return CraftingOracle(world)
    if isinstance(world, BatchedSyntheticWorld):
        return SyntheticOracle(world)
    from hrc.envs.crafter_world import CrafterWorld  # the crafter package loads only with a Crafter world
    if isinstance(world, CrafterWorld):
        from hrc.envs.crafter_oracle import CrafterOracle
        return CrafterOracle(world, seed=seed)
    raise TypeError(f"no oracle for {type(world).__name__}; expected a batched crafting, synthetic or Crafter "
                    f"world")
