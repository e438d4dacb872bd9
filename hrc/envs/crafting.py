"""Batched crafting worlds (2D-Minecraft, Mini-Craft, any recipe book) in pure numpy.

:class:`BatchedCraftingWorld` steps B independent worlds at once with no per-world
Python loop: every step is a handful of gathers into precomputed tables.

World (docs/method.md §7): an H×W grid whose border cells are walls; map objects sit on interior
cells (one object per cell; the agent may stand on them); the agent starts each episode
on a random free cell (no object). Actions: 0 up, 1 down, 2 left, 3 right (moving into a
wall leaves the agent in place), 4 pickup, 5 transform. Pickup on a resource (transform
at a station) adds to the backpack every item whose recipe there is satisfied by the
backpack held *before* the step. Nothing is consumed; objects stay on the map.

Decision: one action applies every satisfied recipe of the object under the agent at
once, all judged on the backpack before the step (so X(t+1) depends on X(t) only, as
the A-SCM assumes; a chain such as wood → stick → stone pickaxe needs one action per link).

Decision: the agent may stand on any object (objects never block) and the interior has
no walls, so shortest paths are Manhattan paths. Pickup on a station or transform on a
resource does nothing. ``acted_on_object`` is true after a pickup or transform taken on a
cell that holds an object (whether or not a recipe fired).

Decision: each reset draws a fresh layout (object cells and agent cell uniformly at
random, without overlap) from the world's seeded generator. Default object counts are
the book's (Mining: 2 workspaces, 2 furnaces, 1 jewelershop, 2 of each resource).
``layout="task"`` places only the objects that the goal and its ancestors use.
``layout="reference"`` is the published code's map (:data:`REFERENCE_LAYOUTS`): only the
object types that the diamond task needs, several copies of each (4 workspaces, 4 furnaces,
3 of each resource), whatever the goal. Decision: ``counts=`` still overrides single
entries of it; a goal that needs an object the reference map lacks is refused.

Observation (float32, length 5·K + 4 + n; K map-object types in book order, n items).
Decision: the reference's "nearest/any of that type" flags are defined on the nearest
object, as follows:

* for each object type k, 5 flags about the *nearest* object of that type (Manhattan
  distance, which is the true shortest-path length because objects never block and the
  interior has no walls; ties go to the first cell in row-major order), in this order:
  ``right`` (its column > the agent's), ``left`` (column <), ``below`` (row >, rows grow
  downwards), ``above`` (row <), ``under`` (it is on the agent's cell). Several flags can
  be on at once (e.g. right and below); all five are 0 when the layout has no object
  of that type;
* 4 wall flags: the cell above, below, left of, right of the agent is a wall;
* the n backpack bits (item i held), in item order.

Per layout the first 5·K + 4 features are precomputed for every cell, so an
observation is a gather ``table[world, agent_cell]`` plus the backpack bits.

Items are stored as bits of one int64 per world (at most 63 items, checked by the book).

Decision: ``step`` never resets: a world past ``max_steps`` keeps stepping (and counting)
until the caller resets it, so the engine decides what an episode is.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from hrc.graphs import GraphError, SubgoalGraph
from hrc.envs.crafting_actions import (ACTION_NAMES, DOWN, LEFT, N_ACTIONS, PICKUP_ACTION, RIGHT, TRANSFORM_ACTION,
                                       UP)
from hrc.envs.crafting_fast_path import SingleWorldFastPath
from hrc.envs.crafting_layouts import LAYOUTS, REFERENCE_LAYOUTS, CraftingLayouts
from hrc.envs.crafting_tables import CraftingTables
from hrc.envs.protocol import FullyObservedDefaults, checked_actions
from hrc.envs.recipes import PICKUP, TRANSFORM, RecipeBook

__all__ = ["ACTION_NAMES", "DIRECTION_FLAGS", "DOWN", "LAYOUTS", "LEFT", "N_ACTIONS", "PICKUP_ACTION",
           "REFERENCE_LAYOUTS", "RIGHT", "TRANSFORM_ACTION", "UP", "WALL_FLAGS", "BatchedCraftingWorld"]

DIRECTION_FLAGS = ("right", "left", "below", "above", "under")
WALL_FLAGS = ("wall_up", "wall_down", "wall_left", "wall_right")


class BatchedCraftingWorld(CraftingLayouts, CraftingTables, SingleWorldFastPath, FullyObservedDefaults):
    """B crafting worlds over one recipe book (see the module docstring for the rules); a
    :class:`~hrc.envs.protocol.BatchedWorld`. Its layouts are the
    :class:`~hrc.envs.crafting_layouts.CraftingLayouts` part, its precomputed tables the
    :class:`~hrc.envs.crafting_tables.CraftingTables` part, ``step_one`` the
    :class:`~hrc.envs.crafting_fast_path.SingleWorldFastPath` part.

    Args:
        book: the validated recipe book.
        num_envs: B.
        seed: seed of the world's generator (layouts, start cells); or pass ``rng``.
        goal: final-goal item (name or index; default the book's goal). Decides the
            subgoal graph's goal and, with ``layout="task"``, which objects are placed.
        layout: ``"full"`` (every object type), ``"task"`` (only what the goal needs) or
            ``"reference"`` (the published map, 2D-Minecraft only).
        counts: per object name, how many to place (overrides the book's defaults).
        max_steps: episode step limit (default the book's; Mining 100).
        rng: a numpy Generator to draw from (shared with a Gymnasium env's ``np_random``).
    """

    def __init__(self, book: RecipeBook, num_envs: int = 1, seed: int | None = None, *,
                 goal: str | int | None = None, layout: str = "full",
                 counts: Mapping[str, int] | None = None, max_steps: int | None = None,
                 rng: np.random.Generator | None = None) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
        self.book = book
        self.num_envs = int(num_envs)
        self.layout = layout
        self.subgoal_graph: SubgoalGraph = book.subgoal_graph(goal if goal is not None else book.goal)
        self.goal = self.subgoal_graph.goal
        self.ev_names = tuple(book.items)
        self.object_names = book.object_names
        self.n_subgoals = len(book.items)
        self.n_objects = len(book.objects)
        self.n_actions = N_ACTIONS
        self.action_names = ACTION_NAMES
        self.height, self.width = book.height, book.width
        self.n_cells = self.height * self.width
        if max_steps is None:
            max_steps = book.max_steps
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.max_steps = int(max_steps)
        self.counts = self._resolve_counts(counts)
        self.n_features = 5 * self.n_objects + 4
        self.obs_dim = self.n_features + self.n_subgoals
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        self._build_static_tables()
        B = self.num_envs
        self._obj = np.full((B, self.n_cells), -1, dtype=np.int8)
        # per world and cell: the 5·K direction flags and 4 wall flags (the observation's first part)
        self._feat = np.zeros((B, self.n_cells, self.n_features), dtype=np.uint8)
        # per world and type, the cells of its objects (-1 padded): used by the oracle's distances
        self._cells = np.full((B, self.n_objects, self._slot_index.shape[1]), -1, dtype=np.int64)
        self._pos = np.zeros(B, dtype=np.int64)
        self._bits = np.zeros(B, dtype=np.int64)
        self._t = np.zeros(B, dtype=np.int64)
        self._last_action = np.full(B, -1, dtype=np.int64)
        self._acted = np.zeros(B, dtype=bool)
        self._base = np.arange(B, dtype=np.int64) * self.n_cells
        self.reset()

    # ------------------------------------------------------------- API
    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None, idx=None) -> np.ndarray:
        """Start new episodes (new layouts) for all worlds or those in ``idx``; returns obs (B, obs_dim)."""
        if seed is not None:
            self.seed(seed)
        idx = np.arange(self.num_envs) if idx is None else np.asarray(idx, dtype=np.int64).reshape(-1)
        if idx.size:
            self._new_layouts(idx)
            self._bits[idx] = 0
            self._t[idx] = 0
            self._last_action[idx] = -1
            self._acted[idx] = False
            if self.num_envs == 1:
                self._refresh_fast_path()
        return self.obs()

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply one action per world; returns (obs (B, obs_dim) float32, items (B, n) bool, t (B,)).

        No auto-reset: worlds past ``max_steps`` keep stepping until the caller resets them.
        """
        a = checked_actions(actions, self.num_envs, N_ACTIONS)
        pos = self._next_cell[self._pos, a]
        flat = self._base + pos
        under = self._obj_flat[flat]
        key = self._act_key[under.astype(np.int64) + 1, a]
        req = self._key_req[key]
        bits = self._bits
        got = np.where((bits[:, None] & req) == req, self._key_bit[key], 0)
        for j in range(got.shape[1]):  # a few recipes per object: columns, not a slow small-axis reduce
            bits |= got[:, j]
        self._pos = pos
        self._t += 1
        self._last_action = a.copy()
        self._acted = self._is_op[a] & (under >= 0)
        items = self._unpack(bits)
        obs = np.empty((self.num_envs, self.obs_dim), dtype=np.float32)
        obs[:, : self.n_features] = np.take(self._feat_flat, flat, axis=0)
        obs[:, self.n_features:] = items
        if self.num_envs == 1:
            self._sync_fast_path()
        return obs, items, self._t.copy()

    def obs(self) -> np.ndarray:
        obs = np.empty((self.num_envs, self.obs_dim), dtype=np.float32)
        obs[:, : self.n_features] = self.features(self._base + self._pos)
        obs[:, self.n_features:] = self.items
        return obs

    def _unpack(self, bits: np.ndarray) -> np.ndarray:
        """(B,) int64 item bits -> (B, n) bool (little-endian bytes, so bit i is item i)."""
        raw = np.ascontiguousarray(bits, dtype="<i8").view(np.uint8).reshape(len(bits), 8)
        return np.unpackbits(raw, axis=1, count=self.n_subgoals, bitorder="little").view(bool)

    @property
    def items(self) -> np.ndarray:
        """(B, n) bool backpack contents (a copy)."""
        return self._unpack(self._bits)

    @property
    def t(self) -> np.ndarray:
        return self._t.copy()

    @property
    def acted_on_object(self) -> np.ndarray:
        """(B,) bool: the last step was pickup/transform on a cell holding an object."""
        return self._acted.copy()

    @property
    def last_action(self) -> np.ndarray:
        return self._last_action.copy()

    @property
    def agent_pos(self) -> np.ndarray:
        """(B, 2) agent (row, column)."""
        return np.stack(np.divmod(self._pos, self.width), axis=1)

    @property
    def agent_cells(self) -> np.ndarray:
        """(B,) agent cell, row-major (row · width + column)."""
        return self._pos.copy()

    def item_bits(self, idx=None) -> np.ndarray:
        """Packed backpacks of all worlds (or those in ``idx``): int64, bit i set when item i is held."""
        return self._bits.copy() if idx is None else self._bits[idx]

    def direction_flags(self, idx: np.ndarray, types: np.ndarray) -> np.ndarray:
        """(R, 4) uint8 right, left, below, above flags of the nearest object of type ``types[r]``
        as agent ``idx[r]`` sees it (the observation's first four flags of that type)."""
        flat = self._base[idx] + self._pos[idx]
        return self._feat_flat[flat[:, None], 5 * types[:, None] + np.arange(4)[None, :]]

    def under(self) -> np.ndarray:
        """(B,) object type index under each agent, -1 for none."""
        return self._obj_flat[self._base + self._pos].astype(np.int64)

    def object_grid(self, i: int = 0) -> np.ndarray:
        """(H, W) int object type per cell of world i (-1 empty); walls are the border."""
        return self._obj[i].reshape(self.height, self.width).astype(np.int64)

    def ev(self) -> np.ndarray:
        """(B, n+1) int64 EV vectors: item bits then the last action (-1 after reset)."""
        return np.concatenate([self.items.astype(np.int64), self._last_action[:, None]], axis=1)

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to restore or draw the worlds (numpy arrays; JSON-able via .tolist())."""
        return {"objects": self._obj.copy(), "pos": self._pos.copy(), "items": self.items,
                "t": self._t.copy(), "last_action": self._last_action.copy()}

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        B, C, n = self.num_envs, self.n_cells, self.n_subgoals
        try:
            objects = np.asarray(state["objects"], dtype=np.int64).reshape(B, C)
            pos = np.asarray(state["pos"], dtype=np.int64).reshape(B)
            items = np.asarray(state["items"], dtype=bool).reshape(B, n)
            t = np.asarray(state.get("t", np.zeros(B)), dtype=np.int64).reshape(B)
            last = np.asarray(state.get("last_action", np.full(B, -1)), dtype=np.int64).reshape(B)
        except (KeyError, ValueError) as e:
            raise ValueError(f"state does not fit this world ({B} worlds, {C} cells, {n} items): {e}") from None
        if objects.min() < -1 or objects.max() >= self.n_objects:
            raise ValueError(f"state: object types must lie in -1..{self.n_objects - 1}")
        if (objects[:, self._is_wall] != -1).any():
            raise ValueError("state: an object lies on a wall cell")
        if pos.min() < 0 or pos.max() >= C or self._is_wall[pos].any():
            raise ValueError("state: an agent position is outside the interior of the grid")
        self._obj[:] = objects.astype(np.int8)
        self._pos = pos.copy()
        self._bits = (items.astype(np.int64) << self._shifts).sum(axis=1)
        self._t = t.copy()
        self._last_action = last.copy()
        self._acted = np.zeros(B, dtype=bool)
        self._build_tables(np.arange(B), self._cells_by_type(self._obj))

    # ------------------------------------------------------------- misc
    def describe_layout(self, i: int = 0) -> dict:
        """JSON-able layout of world i for replays (see :func:`hrc.envs.render.render_replay_frame`):
        grid size, object and item names, goal, step limit and [row, col, object name] triples."""
        grid = self.object_grid(i)
        rs, cs = np.nonzero(grid >= 0)
        return {"height": self.height, "width": self.width, "object_names": list(self.object_names),
                "item_names": list(self.ev_names), "goal": self.subgoal_graph.goal_name,
                "max_steps": self.max_steps,
                "objects": [[int(r), int(c), self.object_names[grid[r, c]]] for r, c in zip(rs, cs)]}

    def render(self, i: int = 0) -> np.ndarray:
        from hrc.envs.render import render_crafting
        return render_crafting(self, i)
