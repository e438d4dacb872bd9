"""A scripted controller for :class:`~hrc.envs.crafter_world.CrafterWorld`: achieve any EV.

It plays the part the oracle controllers of :mod:`hrc.envs.oracle` play in the other worlds (the
reaching half of intervention sampling in benchmarks and tests), with the same protocol:
``act(idx, targets) -> actions``. It reads what the player could see (its map around it, its
inventory), never the requirement graph's answer for the target.

**Plan.** From Crafter's requirement table and the player's inventory, the next subtask toward the
target EV: what the target's entry needs (``require``/``uses`` counts, ``nearby`` materials) is
provided first, recursively, by the entry that produces it (wood by collecting a tree, a pickaxe by
making it, a table by placing it). Decision: a missing ``nearby`` station is placed next to the
player rather than walked to, and the wood or stone for it is gathered together with what the make
uses, so placing it never spends what the make needs (a table costs two wood, the pickaxe one more).
Decision: a place or make target is reached still holding what it used once more (a spare), because
Crafter consumes materials: the random steps that follow an intervention can then repeat or extend
it (a table placed with two wood left can be followed by a pickaxe), as in a world that consumes
nothing.

**Acting.** A collect faces the nearest cell of its material (breadth-first search over walkable
cells within :data:`SEARCH_RADIUS`, never into lava, cells with creatures blocked) and does ``do``;
a place turns to a free cell where the table allows it; a make is its action. With nothing of the
material in reach the player walks on in one direction, drawn from the controller's generator
when blocked. A target already on gets ``noop``.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from hrc.envs.crafter_world import CrafterWorld, ev_entries, requirement_table

SEARCH_RADIUS = 12
_DIRS = ((-1, 0), (1, 0), (0, -1), (0, 1))          # Crafter's left, right, up, down in (x, y)
_MOVE_NAMES = ("move_left", "move_right", "move_up", "move_down")


class CrafterOracle:
    """Scripted reaching in a Crafter world (module docstring); every random choice from ``rng``."""

    def __init__(self, world: CrafterWorld, rng: np.random.Generator | None = None, seed: int = 0) -> None:
        self.world = world
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        self.table = requirement_table()
        self.entries = ev_entries(self.table)
        names = world.action_names
        self._a = {name: i for i, name in enumerate(names)}
        self._move = tuple(self._a[m] for m in _MOVE_NAMES)
        self._walkable = frozenset(self.table["walkable"])
        mats = world.material_names
        self._mat_id = {m: i for i, m in enumerate(mats) if m is not None}
        self._walk_ids = np.zeros(len(mats), dtype=bool)
        for m in self._walkable:
            self._walk_ids[self._mat_id[m]] = True
        self._producer: dict[str, str] = {}
        for ev, (section, key, info) in self.entries.items():
            if section == "collect":
                for item in info.get("receive", {}):
                    self._producer.setdefault(item, ev)
            elif section == "make":
                self._producer.setdefault(key, ev)
        self._placer = {key: ev for ev, (section, key, info) in self.entries.items() if section == "place"}
        self._heading = np.zeros(world.num_envs, dtype=np.int64)

    # ------------------------------------------------------------- planning
    def _needs(self, ev: str) -> dict[str, int]:
        section, _, info = self.entries[ev]
        return dict(info.get("require" if section == "collect" else "uses", {}))

    def subtask(self, ev: str, inv: dict[str, int], near: set[str], reserve: dict[str, int] | None = None,
                depth: int = 0) -> str:
        """The EV whose entry to carry out next on the way to ``ev`` (``ev`` itself when it is ready)."""
        reserve = reserve or {}
        section, _, info = self.entries[ev]
        need = self._needs(ev)
        missing = [m for m in info.get("nearby", ()) if m not in near] if section == "make" else []
        total = dict(need)
        for m in missing:                      # the stations this make still has to place
            for k, v in self._needs(self._placer[m]).items():
                total[k] = total.get(k, 0) + v
        for k, v in reserve.items():
            total[k] = total.get(k, 0) + v
        for item, amount in total.items():
            if inv.get(item, 0) < amount and depth < 8:
                return self.subtask(self._producer[item], inv, near, None, depth + 1)
        if missing:
            return self._placer[missing[0]]
        return ev

    # ------------------------------------------------------------- acting
    def act(self, idx, targets) -> np.ndarray:
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        t = np.asarray(targets, dtype=np.int64)
        tg = np.full(idx.size, int(t)) if t.ndim == 0 else t.reshape(-1)
        items = self.world.items
        out = np.empty(idx.size, dtype=np.int64)
        for r, (b, g) in enumerate(zip(idx.tolist(), tg.tolist())):
            out[r] = self._a["noop"] if items[b, g] else self._act_one(b, self.world.ev_names[g])
        return out

    def _act_one(self, b: int, ev: str) -> int:
        w = self.world
        inv = w.inventory(b)
        near = set(w.nearby_materials(b, 1))
        section, _, info = self.entries[ev]
        spare = dict(info.get("uses", {})) if section != "collect" else {}
        task = self.subtask(ev, inv, near, spare)
        section, key, info = self.entries[task]
        if section == "make":
            return self._a[f"make_{key}"]
        if section == "place":
            return self._place(b, key, info)
        return self._collect(b, key)

    def _facing_cell(self, b: int) -> tuple[int, int]:
        (x, y), (fx, fy) = self.world.player_pos(b), self.world.player_facing(b)
        return x + fx, y + fy

    def _inside(self, c) -> bool:
        return 0 <= c[0] < self.world.size and 0 <= c[1] < self.world.size

    def _place(self, b: int, name: str, info) -> int:
        w = self.world
        mats, occ, names = w.materials(b), w.occupied(b), w.material_names
        where = set(info["where"])
        f = self._facing_cell(b)
        if self._inside(f) and names[mats[f]] in where and not occ[f]:
            return self._a[f"place_{name}"]
        x, y = w.player_pos(b)
        order = self.rng.permutation(4)
        for d in order.tolist():   # step onto a placeable cell; the cell beyond is the next candidate
            dx, dy = _DIRS[d]
            c = (x + dx, y + dy)
            if self._inside(c) and not occ[c] and names[mats[c]] in where and self._walk_ids[mats[c]]:
                return self._move[d]
        return self._wander(b)

    def _collect(self, b: int, material: str) -> int:
        w = self.world
        mats, occ = w.materials(b), w.occupied(b)
        target = self._mat_id.get(material)
        f = self._facing_cell(b)
        if self._inside(f) and mats[f] == target and not occ[f]:
            return self._a["do"]
        first = self._path_step(b, mats, occ, target)
        return self._wander(b) if first is None else first

    def _path_step(self, b: int, mats: np.ndarray, occ: np.ndarray, target: int) -> int | None:
        """The first action of a shortest walk to a cell beside a ``target`` cell (turning to face it once
        there), or None when none lies within the search window."""
        x0, y0 = self.world.player_pos(b)
        A = self.world.size
        lo_x, hi_x = max(0, x0 - SEARCH_RADIUS), min(A, x0 + SEARCH_RADIUS + 1)
        lo_y, hi_y = max(0, y0 - SEARCH_RADIUS), min(A, y0 + SEARCH_RADIUS + 1)
        is_target = mats[lo_x:hi_x, lo_y:hi_y] == target
        if not is_target.any():
            return None
        walk = self._walk_ids[mats[lo_x:hi_x, lo_y:hi_y]] & ~occ[lo_x:hi_x, lo_y:hi_y]
        W, H = hi_x - lo_x, hi_y - lo_y
        start = (x0 - lo_x, y0 - lo_y)
        first = {start: -1}
        queue = deque([start])
        while queue:
            cx, cy = queue.popleft()
            for d, (dx, dy) in enumerate(_DIRS):
                nx, ny = cx + dx, cy + dy
                if not (0 <= nx < W and 0 <= ny < H):
                    continue
                if is_target[nx, ny]:
                    if (cx, cy) == start:
                        return self._move[d]         # beside it: turn to it (a blocked move only turns)
                    return self._move[first[(cx, cy)]]
                if walk[nx, ny] and (nx, ny) not in first:
                    first[(nx, ny)] = d if (cx, cy) == start else first[(cx, cy)]
                    queue.append((nx, ny))
        return None

    def _wander(self, b: int) -> int:
        w = self.world
        mats, occ = w.materials(b), w.occupied(b)
        x, y = w.player_pos(b)
        for _ in range(4):
            d = int(self._heading[b])
            dx, dy = _DIRS[d]
            c = (x + dx, y + dy)
            if self._inside(c) and self._walk_ids[mats[c]] and not occ[c]:
                return self._move[d]
            self._heading[b] = int(self.rng.integers(4))
        return self._move[int(self._heading[b])]


__all__ = ["CrafterOracle", "SEARCH_RADIUS"]
