"""What a crafting world precomputes so that a step is a few gathers: static tables per grid, feature tables per layout.

Static (per grid and object counts): the next cell per (cell, action), the wall flags, the packed
nearest-object keys and the 5-byte direction-flag records, the recipe tables keyed by (object under
the agent, action). Per layout: the direction and wall features of every cell (the observation's
first 5·K + 4 entries), rebuilt on reset and when a state is set from outside.

:class:`CraftingTables` is a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`: its methods
read the world's book, grid size and counts and write its tables.
"""

from __future__ import annotations

import numpy as np

from hrc.envs.crafting_actions import MOVES, N_ACTIONS, PICKUP_ACTION, TRANSFORM_ACTION
from hrc.envs.recipes import PICKUP

_NO_KEY = np.int32(2**31 - 1)  # packed nearest-object key of an empty slot
_TABLE_CHUNK_ELEMENTS = 1 << 23  # bound on the temporary (worlds, types, slots, cells) arrays
_KEY_SHIFT = 21  # (C + 1)·C < 2**21 for grids up to 32×32
_KEY_MASK = np.int32((1 << _KEY_SHIFT) - 1)
_ABSENT = 255  # stored distance when the layout has no object of a type (grids are ≤ 32×32: distances ≤ 60)


class CraftingTables:
    """Static and per-layout tables (a part of :class:`~hrc.envs.crafting.BatchedCraftingWorld`)."""

    def _build_static_tables(self) -> None:
        H, W, C = self.height, self.width, self.n_cells
        rows, cols = np.divmod(np.arange(C), W)
        self._cell_row, self._cell_col = rows, cols
        wall = (rows == 0) | (rows == H - 1) | (cols == 0) | (cols == W - 1)
        self._is_wall = wall
        self._interior = np.flatnonzero(~wall)
        # next cell per (cell, action): moves into walls (and non-move actions) stay put
        nxt = np.repeat(np.arange(C)[:, None], N_ACTIONS, axis=1)
        for a, (dr, dc) in enumerate(MOVES):
            r2 = np.clip(rows + dr, 0, H - 1)
            c2 = np.clip(cols + dc, 0, W - 1)
            target = r2 * W + c2
            nxt[:, a] = np.where(wall[target], np.arange(C), target)
        self._next_cell = nxt.astype(np.int64)
        wall_feat = np.zeros((C, 4), dtype=np.uint8)
        for a, (dr, dc) in enumerate(MOVES):
            r2 = np.clip(rows + dr, 0, H - 1)
            c2 = np.clip(cols + dc, 0, W - 1)
            wall_feat[:, a] = wall[r2 * W + c2] | ((r2 == rows) & (c2 == cols))
        self._wall_feat = wall_feat
        # object slots of a fresh layout: types in book order, repeated by count
        self._cell_dist = (np.abs(rows[:, None] - rows[None, :]) +
                           np.abs(cols[:, None] - cols[None, :])).astype(np.uint8)
        self._slot_types = np.concatenate(
            [np.full(self.counts[o], k, dtype=np.int8) for k, o in enumerate(self.object_names)]
            + [np.zeros(0, dtype=np.int8)])
        # (K, M) slot numbers of each type's objects in a fresh layout, -1 padded (M = largest count)
        counts = [self.counts[o] for o in self.object_names]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        m = max(1, max(counts))
        j = np.arange(m)[None, :]
        self._slot_index = np.where(j < np.array(counts)[:, None], starts[:, None] + j, -1)
        # Packed key of "one object at cell o, agent at cell a": (distance << 21) | (o·C + a).
        # The minimum over a type's objects is the nearest one (ties: lower cell o, i.e.
        # row-major order) and its low 21 bits index that object's flag record for cell a.
        # Row o = C stands for "no object": distance _ABSENT and the all-zero record row.
        rec_index = np.arange((C + 1) * C, dtype=np.int64).reshape(C + 1, C)
        key = np.empty((C + 1, C), dtype=np.int64)
        key[:C] = (self._cell_dist.astype(np.int64) << _KEY_SHIFT) | rec_index[:C]
        key[C] = (_ABSENT << _KEY_SHIFT) | rec_index[C]
        self._packed_key = key.astype(np.int32)
        # the 5 flags of "nearest object at cell o, agent at cell a" (right, left, below, above,
        # under) as one 5-byte record, so a whole table is one np.take; row C (none) is all 0
        flags = np.zeros((C + 1, C, 5), dtype=np.uint8)
        flags[:C, :, 0] = cols[:, None] > cols[None, :]
        flags[:C, :, 1] = cols[:, None] < cols[None, :]
        flags[:C, :, 2] = rows[:, None] > rows[None, :]
        flags[:C, :, 3] = rows[:, None] < rows[None, :]
        flags[:C, :, 4] = np.eye(C, dtype=bool)
        self._flag_records = flags.view("V5").reshape(-1)
        self._dist_ext = np.concatenate([self._cell_dist, np.full((1, C), _ABSENT, np.uint8)])
        # recipe tables keyed by (object under agent, action): key 0 = nothing happens
        index = {name: i for i, name in enumerate(self.book.items)}
        obj_index = {name: k for k, name in enumerate(self.object_names)}
        groups: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for r in self.book.recipes:
            a = PICKUP_ACTION if r.op == PICKUP else TRANSFORM_ACTION
            req = 0
            for q in r.requires:
                req |= 1 << index[q]
            groups.setdefault((obj_index[r.at], a), []).append((req, 1 << index[r.item]))
        width = max(len(v) for v in groups.values())
        key_req = np.zeros((len(groups) + 1, width), dtype=np.int64)
        key_bit = np.zeros((len(groups) + 1, width), dtype=np.int64)
        act_key = np.zeros((self.n_objects + 1, N_ACTIONS), dtype=np.int64)  # row 0: no object
        for key, ((k, a), recs) in enumerate(sorted(groups.items()), start=1):
            act_key[k + 1, a] = key
            for j, (req, bit) in enumerate(recs):
                key_req[key, j], key_bit[key, j] = req, bit
        self._key_req, self._key_bit, self._act_key = key_req, key_bit, act_key
        self._is_op = np.array([False] * 4 + [True, True])
        self._shifts = np.arange(self.n_subgoals, dtype=np.int64)
        # plain-Python copies for the single-world fast path (step_one)
        self._py_next = self._next_cell.tolist()
        self._py_act_key = act_key.tolist()
        self._py_recipes = [[(int(q), int(b)) for q, b in zip(key_req[k], key_bit[k]) if b]
                            for k in range(len(key_req))]

    def _cells_by_type(self, grid: np.ndarray) -> np.ndarray:
        """(R, K, M) cells holding each object type (-1 padded) — for grids set from outside."""
        R = len(grid)
        lists = [[np.flatnonzero(grid[r] == k) for k in range(self.n_objects)] for r in range(R)]
        m = max(1, max((len(c) for row in lists for c in row), default=1))
        out = np.full((R, self.n_objects, m), -1, dtype=np.int64)
        for r, row in enumerate(lists):
            for k, c in enumerate(row):
                out[r, k, : len(c)] = c
        return out

    def _build_tables(self, idx: np.ndarray, per_type: np.ndarray, refresh: bool = True) -> None:
        """Direction and wall features of every cell for worlds ``idx``.

        ``per_type`` (R, K, M) holds the cells of each type's objects per world (-1 = none).
        For every (world, type, agent cell) the nearest object is the minimum of M packed
        keys, and its flags are one gather from the static 5-byte flag-record table.
        """
        R, K, M = per_type.shape
        if M != self._cells.shape[2]:  # a state set from outside may hold more objects of a type
            width = max(M, self._cells.shape[2])
            grown = np.full((self.num_envs, K, width), -1, dtype=np.int64)
            grown[:, :, : self._cells.shape[2]] = self._cells
            self._cells = grown
            per_type = np.concatenate([per_type, np.full((R, K, width - M), -1, np.int64)], axis=2)
            M = width
        self._cells[idx] = per_type
        C, K5 = self.n_cells, 5 * K
        rows = np.where(per_type >= 0, per_type, C)
        chunk = max(1, _TABLE_CHUNK_ELEMENTS // max(1, K * C))
        for lo in range(0, R, chunk):
            r = rows[lo: lo + chunk]
            n = len(r)
            best = self._packed_key[r[:, :, 0]]                         # (n, K, C)
            for j in range(1, M):
                np.minimum(best, self._packed_key[r[:, :, j]], out=best)
            rec = np.take(self._flag_records, (best & _KEY_MASK).transpose(0, 2, 1))  # (n, C, K)
            sel = idx[lo: lo + n]
            self._feat[sel, :, :K5] = rec.view(np.uint8).reshape(n, C, K5)
            self._feat[sel, :, K5:] = self._wall_feat
        self._feat_flat = self._feat.reshape(-1, self.n_features)
        self._obj_flat = self._obj.reshape(-1)
        if refresh and self.num_envs == 1:
            self._refresh_fast_path()

    def features(self, flat: np.ndarray) -> np.ndarray:
        """(R, 5·K + 4) float32 direction and wall flags at flat indices world·C + cell."""
        return np.take(self._feat_flat, flat, axis=0).astype(np.float32)

    def nearest_distance(self, idx: np.ndarray) -> np.ndarray:
        """(R, K) shortest-path length from each agent in ``idx`` to the nearest object of each type
        (:data:`_ABSENT` = 255 when the layout has none)."""
        cells = self._cells[idx]
        rows = np.where(cells >= 0, cells, self.n_cells)
        return self._dist_ext[rows, self._pos[idx][:, None, None]].min(axis=2)
