"""Crafter (Hafner, ICLR 2022) as a batched HRC world: the ``crafter`` spec.

Built on the ``crafter`` package (the optional extra ``hrc[crafter]``, pinned ``crafter==1.8.3``):
its world generator, its creatures and its player run unchanged; the world steps them without
drawing a picture (:mod:`hrc.envs.crafter_sim`), reads the subgoals off the player and derives the
ground truth from the package's own requirement table (:mod:`hrc.envs.crafter_graph`); the spec's
options are checked in :mod:`hrc.envs.crafter_options`. The package is imported only when a Crafter world or
its graph is asked for, so the rest of the project runs without it. See docs/crafter.md.

**EVs and ground truth.** One EV per achievement that Crafter's requirement table describes, under
Crafter's own names; the graph is derived from the same table (:mod:`hrc.envs.crafter_graph` says how
and why achievements, not the inventory, are the EVs).

**Actions and operations.** Crafter's 17 actions in its order (noop, four moves, do, sleep, four
place, six make). The operations, what ``acted_on_object`` reports and what discovery keeps (as
pickup and transform in the crafting worlds), are ``do``, ``place_*`` and ``make_*`` taken by a
living player: no other action can turn an EV on.

**Observation** (float32), not pixels: a stated departure from the pixel benchmark, so that the
project's MLP policies get the same kind of input as in the other worlds. The 9 × 7 local view that
Crafter draws, as one-hot classes of its semantic map (the 12 materials, the player, cow, zombie,
skeleton, arrow, plant, and "outside the map"), then the facing direction (4), the 16 inventory counts
divided by their maximum 9, the sleeping flag, and the n EV bits last (as in every world).

**Creatures, hunger and death.** As in Crafter: zombies, skeletons and cows move and are balanced per
chunk every 10 steps, and food, drink and energy run down. ``creatures=off`` removes the generated
creatures and stops the balancing (nothing spawns). Decision: a death ends the episode: the world's
clock ``t`` jumps to ``max_steps`` (which every caller reads as the episode's end), a dead world is
frozen until it is reset, its later steps change nothing and are not operations, and every step
taken, before or after, is a probe. Within the default 250-step episode hunger and thirst cannot kill
on their own (the drink runs out after about 190 steps, the food after about 235, and health then
falls one point in 16 steps from 9), so deaths come from zombies, arrows and lava.

**Worlds and speed.** Generating a 64 × 64 world takes 1.5 to 3 s, the time of a thousand raw steps or more.
Decision: a run draws ``worlds=`` (16) map seeds from its generator (or from ``world_seed=``), each
map is generated once per process and cached, and every reset copies one of them (drawn by the
world's generator) and gives the episode a fresh random state for its creatures and saplings, also
drawn from the generator. ``worlds=0`` generates a new world at every reset, as Crafter does.
Stepping skips the picture: :meth:`CrafterWorld.render` draws it (Crafter's own drawing) only when
asked.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from hrc.envs.crafter_graph import crafter_graph, derive_graph, ev_entries, requirement_table
from hrc.envs.crafter_options import (CRAFTER_VERSION, CREATURES, DEFAULT_GOAL, DEFAULT_MAX_STEPS,
                                      DEFAULT_OPTIONS, DEFAULT_SIZE, DEFAULT_WORLDS, INSTALL_HINT, KEYS, MAX_SIZE,
                                      MAX_WORLD_SEED, MAX_WORLDS, MIN_SIZE, check_params, crafter_modules)
from hrc.envs.crafter_sim import VIEW, _MapSnapshot, _Sim, generated_map
from hrc.envs.protocol import FullyObservedDefaults, checked_actions
from hrc.limits import CRAFTER_MAX_STEPS, check_count

LOCAL = (9, 7)               # the terrain part of Crafter's view, which the observation shows
OPERATION_PREFIXES = ("do", "place_", "make_")


class CrafterWorld(FullyObservedDefaults):
    """B Crafter worlds (see the module docstring); a :class:`~hrc.envs.protocol.BatchedWorld`.

    Args:
        num_envs: B.
        seed: seed of the world's generator (map choice, episode random states); or pass ``rng``.
        goal: the final-goal EV (default ``collect_diamond``).
        max_steps: episode length (default 250).
        size: the world is size × size cells (Crafter's 64).
        world_seed: the maps' seeds come from this seed instead of the world's generator.
        creatures: ``"on"`` (Crafter's) or ``"off"`` (no zombies, skeletons or cows).
        worlds: how many generated maps the episodes share (0: a new map every reset).
    """

    def __init__(self, num_envs: int = 1, seed: int | None = None, *, goal: str | int | None = None,
                 max_steps: int | None = None, size: int = DEFAULT_SIZE, world_seed: int | None = None,
                 creatures: str = "on", worlds: int = DEFAULT_WORLDS,
                 rng: np.random.Generator | None = None) -> None:
        check_params({"size": size, "creatures": creatures, "worlds": worlds,
                      **({"world_seed": world_seed} if world_seed is not None else {})})
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        max_steps = check_count(DEFAULT_MAX_STEPS if max_steps is None else max_steps, "max_steps",
                                CRAFTER_MAX_STEPS)
        constants, _, objects, _ = crafter_modules()
        graph = crafter_graph()
        self.subgoal_graph = graph.with_goal(goal) if goal is not None else graph
        self.goal = self.subgoal_graph.goal
        self.num_envs = int(num_envs)
        self.max_steps = int(max_steps)
        self.size = int(size)
        self.creatures = creatures
        self.ev_names = tuple(graph.names)
        self.n_subgoals = len(self.ev_names)
        self.action_names = tuple(constants.actions)
        self.n_actions = len(self.action_names)
        self._is_op = np.array([a.startswith(OPERATION_PREFIXES) for a in self.action_names])
        self.inventory_names = tuple(constants.items)
        self._inv_max = np.array([constants.items[k]["max"] for k in self.inventory_names], dtype=np.float32)
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        self.n_worlds = int(worlds)
        if self.n_worlds:
            if world_seed is not None:
                ss = np.random.SeedSequence(int(world_seed))
                self.map_seeds = tuple(int(s) for s in ss.generate_state(self.n_worlds) % (MAX_WORLD_SEED + 1))
            else:
                self.map_seeds = tuple(int(s) for s in self._rng.integers(0, MAX_WORLD_SEED + 1, self.n_worlds))
        else:
            self.map_seeds = ()
        self._world_seed = world_seed
        # semantic classes as Crafter's SemanticView numbers them: None (outside), the materials, the objects
        self._object_classes = (objects.Player, objects.Cow, objects.Zombie, objects.Skeleton, objects.Arrow,
                                objects.Plant)
        self._n_materials = 1 + len(constants.materials)
        self._class_id = {c: self._n_materials + i for i, c in enumerate(self._object_classes)}
        self.class_names = ("outside",) + tuple(constants.materials) + tuple(c.__name__.lower()
                                                                              for c in self._object_classes)
        self.n_classes = len(self.class_names)
        self._eye = np.eye(self.n_classes, dtype=np.float32)
        self._view_buf = np.empty((LOCAL[0] * LOCAL[1], self.n_classes), dtype=np.float32)
        self.view_features = LOCAL[0] * LOCAL[1] * self.n_classes
        self.n_features = self.view_features + 4 + len(self.inventory_names) + 1
        self.obs_dim = self.n_features + self.n_subgoals
        self._facings = ((-1, 0), (1, 0), (0, -1), (0, 1))   # left, right, up, down (Crafter's x, y)
        B = self.num_envs
        self._sims = [_Sim(self.size, creatures == "on") for _ in range(B)]
        self._bits = np.zeros((B, self.n_subgoals), dtype=bool)
        self._t = np.zeros(B, dtype=np.int64)
        self._last_action = np.full(B, -1, dtype=np.int64)
        self._acted = np.zeros(B, dtype=bool)
        self._dead = np.zeros(B, dtype=bool)
        self._ach_total = [0] * B
        self._map_index = np.full(B, -1, dtype=np.int64)
        self._obs = np.zeros((B, self.obs_dim), dtype=np.float32)
        self.reset()

    # ------------------------------------------------------------- episodes
    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def _snapshot(self, b: int) -> _MapSnapshot:
        if self.n_worlds:
            j = int(self._rng.integers(self.n_worlds))
            self._map_index[b] = j
            return generated_map(self.size, self.map_seeds[j])
        self._map_index[b] = -1
        return generated_map.__wrapped__(self.size, int(self._rng.integers(0, MAX_WORLD_SEED + 1)))

    def reset(self, seed: int | None = None, idx=None) -> np.ndarray:
        """New episodes for all worlds or those in ``idx``; returns obs (B, obs_dim)."""
        if seed is not None:
            self.seed(seed)
        idx = np.arange(self.num_envs) if idx is None else np.asarray(idx, dtype=np.int64).reshape(-1)
        for b in idx.tolist():
            snap = self._snapshot(b)
            self._sims[b].start(snap, int(self._rng.integers(0, MAX_WORLD_SEED + 1)))
            self._bits[b] = False
            self._ach_total[b] = 0
            self._t[b] = 0
            self._last_action[b] = -1
            self._acted[b] = False
            self._dead[b] = False
            self._observe(b)
        return self._obs.copy()

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One action per world; returns (obs (B, obs_dim) float32, EVs (B, n) bool, t (B,)). No auto-reset."""
        a = checked_actions(actions, self.num_envs, self.n_actions)
        names = self.ev_names
        for b, act in enumerate(a.tolist()):
            self._t[b] += 1
            if self._dead[b]:
                self._acted[b] = False
                continue
            sim = self._sims[b]
            sim.step(act)
            ach = sim._player.achievements
            total = sum(ach.values())
            if total != self._ach_total[b]:      # an achievement counted this step: read the EVs again
                self._ach_total[b] = total
                bits = self._bits[b]
                for i, name in enumerate(names):
                    if not bits[i] and ach[name] > 0:
                        bits[i] = True
            self._acted[b] = self._is_op[act]
            if sim._player.health <= 0:   # a death ends the episode (module docstring)
                self._dead[b] = True
                self._t[b] = max(self._t[b], self.max_steps)
            self._observe(b)
        self._last_action = a.copy()
        return self._obs.copy(), self._bits.copy(), self._t.copy()

    def _observe(self, b: int) -> None:
        """Write world b's observation row (module docstring: view, facing, inventory, sleeping, EVs)."""
        sim = self._sims[b]
        cw, player = sim._world, sim._player
        px, py = int(player.pos[0]), int(player.pos[1])
        ox, oy = LOCAL[0] // 2, LOCAL[1] // 2
        ids = np.zeros(LOCAL, dtype=np.int64)
        x0, y0 = px - ox, py - oy
        A = self.size
        xa, xb, ya, yb = max(0, x0), min(A, x0 + LOCAL[0]), max(0, y0), min(A, y0 + LOCAL[1])
        ids[xa - x0: xb - x0, ya - y0: yb - y0] = cw._mat_map[xa:xb, ya:yb]
        sub = cw._obj_map[xa:xb, ya:yb]
        objs = cw._objects
        for i, j in zip(*np.nonzero(sub)):
            ids[xa - x0 + i, ya - y0 + j] = self._class_id[type(objs[sub[i, j]])]
        row = self._obs[b]
        V = self.view_features
        np.take(self._eye, ids.reshape(-1), axis=0, out=self._view_buf)
        row[:V] = self._view_buf.reshape(-1)
        row[V: V + 4] = 0.0
        row[V + self._facings.index(tuple(int(v) for v in player.facing))] = 1.0
        k = V + 4
        inv = player.inventory
        row[k: k + len(self.inventory_names)] = [inv[n] for n in self.inventory_names]
        row[k: k + len(self.inventory_names)] /= self._inv_max
        k += len(self.inventory_names)
        row[k] = float(player.sleeping)
        row[self.n_features:] = self._bits[b]

    def obs(self) -> np.ndarray:
        return self._obs.copy()

    # ------------------------------------------------------------- the protocol's readers
    @property
    def items(self) -> np.ndarray:
        """(B, n) bool EVs (achievements done this episode)."""
        return self._bits.copy()

    @property
    def t(self) -> np.ndarray:
        return self._t.copy()

    @property
    def last_action(self) -> np.ndarray:
        return self._last_action.copy()

    @property
    def acted_on_object(self) -> np.ndarray:
        """(B,) bool: the last action was an operation (do, place_*, make_*) of a living player."""
        return self._acted.copy()

    @property
    def dead(self) -> np.ndarray:
        """(B,) bool: the player died this episode (the episode is over; the world is frozen)."""
        return self._dead.copy()

    def ev(self) -> np.ndarray:
        return np.concatenate([self._bits.astype(np.int64), self._last_action[:, None]], axis=1)

    # ------------------------------------------------------------- read-outs for controllers, tests and the app
    def inventory(self, b: int) -> dict[str, int]:
        """World b's inventory as Crafter counts it."""
        return dict(self._sims[b]._player.inventory)

    def achievements(self, b: int) -> dict[str, int]:
        """World b's achievement counters as Crafter counts them."""
        return dict(self._sims[b]._player.achievements)

    def player_pos(self, b: int) -> tuple[int, int]:
        """World b's player cell (Crafter's x, y)."""
        p = self._sims[b]._player.pos
        return int(p[0]), int(p[1])

    def player_facing(self, b: int) -> tuple[int, int]:
        f = self._sims[b]._player.facing
        return int(f[0]), int(f[1])

    def materials(self, b: int) -> np.ndarray:
        """(size, size) Crafter material ids of world b (read-only view; ``material_names`` names them)."""
        m = self._sims[b]._world._mat_map.view()
        m.setflags(write=False)
        return m

    @property
    def material_names(self) -> tuple[str | None, ...]:
        """Material id -> name (0 is None: outside the map)."""
        cw = self._sims[0]._world
        return tuple(cw._mat_names[i] for i in range(len(cw._mat_names)))

    def occupied(self, b: int) -> np.ndarray:
        """(size, size) bool: a creature, arrow, plant or the player stands on the cell."""
        return self._sims[b]._world._obj_map > 0

    def nearby_materials(self, b: int, distance: int = 1) -> tuple[str, ...]:
        """Materials within ``distance`` of world b's player, as Crafter's ``make`` checks ``nearby``."""
        sim = self._sims[b]
        return tuple(m for m in sim._world.nearby(sim._player.pos, distance)[0] if m is not None)

    # ------------------------------------------------------------- state and picture
    def get_state(self) -> dict[str, np.ndarray]:
        """A summary of the worlds (EVs, clock, last action, deaths, player cells, maps): enough to draw or
        compare them. Decision: the creatures' and the random state's internals are not exported, so a
        state cannot be restored; :meth:`set_state` says so."""
        return {"items": self.items, "t": self.t, "last_action": self.last_action, "dead": self.dead,
                "pos": np.array([self.player_pos(b) for b in range(self.num_envs)], dtype=np.int64),
                "materials": np.stack([self._sims[b]._world._mat_map.copy() for b in range(self.num_envs)])}

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        raise NotImplementedError("a Crafter world cannot be restored from a state (its creatures and random "
                                  "state live inside the crafter package); start a new episode with reset()")

    def render(self, i: int = 0) -> np.ndarray:
        """World i as Crafter draws it (64 × 64 RGB, uint8): only when asked, never while stepping."""
        return self._sims[i].render()


__all__ = ["CrafterWorld", "derive_graph", "crafter_graph", "requirement_table", "ev_entries", "check_params",
           "generated_map", "KEYS", "DEFAULT_GOAL", "DEFAULT_OPTIONS", "DEFAULT_MAX_STEPS", "DEFAULT_SIZE",
           "DEFAULT_WORLDS", "CREATURES", "MIN_SIZE", "MAX_SIZE", "MAX_WORLDS", "MAX_WORLD_SEED", "CRAFTER_VERSION",
           "INSTALL_HINT"]
