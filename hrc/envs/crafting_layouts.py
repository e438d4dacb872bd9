"""Which objects a crafting world places, and where: object counts per layout, fresh layouts per reset.

``layout="full"`` places every object type at the book's counts, ``"task"`` only what the goal and
its ancestors use, ``"reference"`` the published code's map (:data:`REFERENCE_LAYOUTS`); ``counts=``
overrides single entries. Each reset draws object cells and the agent cell uniformly at random,
without overlap, from the world's generator.

:class:`CraftingLayouts` is a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`: its methods
read the world's book, goal and generator and write its grids.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

LAYOUTS = ("full", "task", "reference")
# The published code's 2D-Minecraft map, per book name: the objects of the diamond task
# (wood, stone, workspace, coal, iron ore, furnace, diamond), 4 of each station, 3 of each
# resource; every other object type is absent.
REFERENCE_LAYOUTS: dict[str, dict[str, int]] = {
    "mining": {"workspace": 4, "furnace": 4, "wood": 3, "stone": 3, "coal": 3,
               "iron ore": 3, "diamond": 3},
}


class CraftingLayouts:
    """Object counts and fresh layouts (a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`)."""

    def _resolve_counts(self, counts: Mapping[str, int] | None) -> dict[str, int]:
        out = self.book.default_counts
        if self.layout == "reference":
            out = self._reference_counts(out)
        if counts:
            if not isinstance(counts, Mapping):
                raise ValueError(f"counts must map object names to integers, got {counts!r}")
            for name, c in counts.items():
                if name not in out:
                    raise ValueError(f"counts: unknown object {name!r}; objects: {', '.join(out)}")
                if not isinstance(c, (int, np.integer)) or isinstance(c, bool) or c < 0:
                    raise ValueError(f"counts: {name!r} must be a non-negative integer, got {c!r}")
                out[name] = int(c)
        if self.layout == "task":
            needed = set(self.book.objects_needed(self.goal))
            out = {k: (v if k in needed else 0) for k, v in out.items()}
        total = sum(out.values())
        if total + 1 > self.book.interior_cells:
            raise ValueError(f"{total} objects and the agent do not fit in the {self.book.interior_cells} "
                             f"free cells of the {self.height}x{self.width} grid")
        return out

    def _reference_counts(self, defaults: dict[str, int]) -> dict[str, int]:
        table = REFERENCE_LAYOUTS.get(self.book.name)
        if table is None or not set(table) <= set(defaults):
            raise ValueError(f"layout 'reference' is defined for the books "
                             f"{', '.join(REFERENCE_LAYOUTS)} only, not for {self.book.name!r}; "
                             f"use layout=full or task")
        missing = [o for o in self.book.objects_needed(self.goal) if not table.get(o)]
        if missing:
            raise ValueError(f"layout 'reference' places no {', '.join(missing)}, which goal "
                             f"{self.subgoal_graph.goal_name!r} needs; use layout=full or task")
        return {k: table.get(k, 0) for k in defaults}

    def _new_layouts(self, idx: np.ndarray) -> None:
        """Draw object cells and agent cells for worlds ``idx`` and rebuild their tables."""
        R, S = len(idx), len(self._slot_types)
        keys = self._rng.random((R, len(self._interior)))
        cells = self._interior[np.argsort(keys, axis=1)[:, : S + 1]]
        grid = np.full((R, self.n_cells), -1, dtype=np.int8)
        if S:
            grid[np.arange(R)[:, None], cells[:, :S]] = self._slot_types[None, :]
        self._obj[idx] = grid
        self._pos[idx] = cells[:, S]
        slots = self._slot_index
        per_type = np.where(slots[None] >= 0, cells[:, np.maximum(slots, 0)], -1)
        self._build_tables(idx, per_type, refresh=False)  # reset() refreshes once the backpacks are cleared
