"""Crafter (Hafner, ICLR 2022) as a batched HRC world: the ``crafter`` spec.

Built on the ``crafter`` package (the optional extra ``hrc[crafter]``, pinned ``crafter==1.8.3``):
its world generator, its creatures and its player run unchanged; this module steps them without
drawing a picture, reads the subgoals off the player and derives the ground truth from the package's
own requirement table (``crafter/data.yaml``). The package is imported only when a Crafter world or
its graph is asked for, so the rest of the project runs without it. See docs/crafter.md.

**EVs (subgoals).** One binary variable per achievement that the requirement table describes, under
Crafter's own achievement names: ``collect_X`` for every ``collect`` entry (what it receives:
``collect_wood`` from a tree, ``collect_drink`` from water, ``collect_sapling`` from grass, ...),
``place_X`` for every ``place`` entry and ``make_X`` for every ``make`` entry; 17 in Crafter 1.8.3.
EV i is on once the player's achievement counter is positive. Decision: achievements, not the
inventory, are the EVs, because Crafter consumes what it uses (a table costs two wood, a pickaxe one)
and HRC needs persistent subgoals (docs/method.md §2 "Persistence"): an inventory bit turns off again,
an achievement never does within an episode. "A table is nearby" is ``place_table`` for the same
reason, and because the world generator never puts a table or a furnace on the map, placing one is
the only way to have one nearby (an arrow can break a placed table while ``place_table`` stays on: a
rare failure of the mechanism, like activation noise). The achievements that the table does not describe
(``defeat_zombie``, ``defeat_skeleton``, ``eat_cow``, ``eat_plant``, ``wake_up``: creatures, plant
growth, sleep) are not subgoals; the player can still do them.

**Ground truth.** :func:`derive_graph` reads the table: the parents of an EV are the EVs that produce
what its entry needs (``require`` of a collect, ``uses`` of a place or make, and the ``nearby``
materials of a make, produced by the place entry of that material). A requirement with one producer
is an AND input; an EV whose single requirement has several producers is an OR over them; an AND of
ORs cannot be a subgoal graph (docs/method.md §9 "Worlds") and is refused. Crafter 1.8.3 has one
producer per requirement, so every non-root node is an AND. The discoverable parents follow from the
graph (:func:`hrc.graphs.discoverable_parents`); there are no twins, since every EV has its own
action.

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

import collections
import functools
from typing import Any, Mapping

import numpy as np

from hrc.graphs import GraphError, SubgoalGraph
from hrc.envs.protocol import FullyObservedDefaults
from hrc.limits import (CRAFTER_MAP_CACHE_SIZE, CRAFTER_MAX_SIZE, CRAFTER_MAX_STEPS, CRAFTER_MAX_WORLD_SEED,
                        CRAFTER_MAX_WORLDS, CRAFTER_MIN_SIZE, check_count)

CRAFTER_VERSION = "1.8.3"
INSTALL_HINT = "pip install 'hrc[crafter]' (crafter==1.8.3)"
KEYS = ("goal", "max_steps", "size", "world_seed", "creatures", "worlds")
DEFAULT_GOAL = "collect_diamond"
DEFAULT_MAX_STEPS = 250
DEFAULT_SIZE = 64            # Crafter's own area
DEFAULT_WORLDS = 16
MIN_SIZE, MAX_SIZE = CRAFTER_MIN_SIZE, CRAFTER_MAX_SIZE
MAX_WORLDS = CRAFTER_MAX_WORLDS
MAX_WORLD_SEED = CRAFTER_MAX_WORLD_SEED
CREATURES = ("on", "off")
DEFAULT_OPTIONS = {"goal": DEFAULT_GOAL, "max_steps": DEFAULT_MAX_STEPS, "size": DEFAULT_SIZE, "world_seed": None,
                   "creatures": "on", "worlds": DEFAULT_WORLDS}
VIEW = (9, 9)                # Crafter's default view: 9 × 7 of terrain above a 9 × 2 inventory strip
LOCAL = (9, 7)
OPERATION_PREFIXES = ("do", "place_", "make_")
STATE_LIKE = ("collect", "place", "make")
_NIGHT_NOISE_SHAPE = (63, 49)   # Crafter's 64-pixel picture: 9 x 7 terrain cells of 7 x 7 pixels


# ----------------------------------------------------------------------------- options
def check_params(params: Mapping[str, Any]) -> None:
    """The value checks of a ``crafter`` spec's options, made before the package is imported."""
    if "size" in params:
        s = params["size"]
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not MIN_SIZE <= s <= MAX_SIZE:
            raise ValueError(f"crafter size= must be an integer from {MIN_SIZE} to {MAX_SIZE} (the world is "
                             f"size x size cells; Crafter's own is {DEFAULT_SIZE}), got {s!r}")
    if "creatures" in params and params["creatures"] not in CREATURES:
        raise ValueError(f"crafter creatures= must be on or off, got {params['creatures']!r}")
    if "world_seed" in params:
        s = params["world_seed"]
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s <= MAX_WORLD_SEED:
            raise ValueError(f"crafter world_seed= must be an integer from 0 to {MAX_WORLD_SEED}, got {s!r}")
    if "worlds" in params:
        w = params["worlds"]
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or not 0 <= w <= MAX_WORLDS:
            raise ValueError(f"crafter worlds= must be an integer from 0 (a new world every reset) to "
                             f"{MAX_WORLDS}, got {w!r}")


def _crafter():
    """The ``crafter`` package, or a one-line error naming the extra that installs it."""
    try:
        import crafter  # noqa: F401
        from crafter import constants, engine, objects, worldgen
    except ImportError:
        raise ValueError(f"the crafter world needs the crafter package: {INSTALL_HINT}") from None
    return constants, engine, objects, worldgen


# ----------------------------------------------------------------------------- the derived truth
def requirement_table() -> dict[str, Any]:
    """Crafter's own table (``crafter/data.yaml`` as the package loads it): actions, materials, items,
    collect, place, make, achievements."""
    constants = _crafter()[0]
    return {k: getattr(constants, k) for k in ("actions", "materials", "walkable", "items", "collect", "place",
                                                 "make", "achievements")}


def ev_entries(table: Mapping[str, Any]) -> dict[str, tuple[str, str, Mapping[str, Any]]]:
    """EV name -> (section, entry key, entry) for every table entry whose achievement Crafter counts,
    in Crafter's achievement order."""
    found: dict[str, tuple[str, str, Mapping[str, Any]]] = {}
    for material, info in table["collect"].items():
        for item in info.get("receive", {}):
            found[f"collect_{item}"] = ("collect", material, info)
    for name, info in table["place"].items():
        found[f"place_{name}"] = ("place", name, info)
    for name, info in table["make"].items():
        found[f"make_{name}"] = ("make", name, info)
    return {name: found[name] for name in table["achievements"] if name in found}


def _requirements(section: str, info: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(kind, name) pairs an entry needs: ``item`` held or ``material`` nearby."""
    if section == "collect":
        return [("item", k) for k in info.get("require", {})]
    reqs = [("item", k) for k in info.get("uses", {})]
    return reqs + [("material", m) for m in info.get("nearby", ())]


def derive_graph(table: Mapping[str, Any] | None = None, goal: str | None = None) -> SubgoalGraph:
    """The ground-truth subgoal graph of a requirement table (Crafter's own by default); see the module
    docstring for the rules."""
    table = requirement_table() if table is None else table
    entries = ev_entries(table)
    names = tuple(entries)
    producers: dict[tuple[str, str], list[str]] = collections.defaultdict(list)
    for ev, (section, key, info) in entries.items():
        if section == "collect":
            for item in info.get("receive", {}):
                producers[("item", item)].append(ev)
        elif section == "make":
            producers[("item", key)].append(ev)
        elif info.get("type") == "material":
            producers[("material", key)].append(ev)
    initial = {k: v.get("initial", 0) for k, v in table["items"].items()}
    edges: list[tuple[str, str]] = []
    types: dict[str, str] = {}
    for ev, (section, _, info) in entries.items():
        alternatives = []
        for kind, name in _requirements(section, info):
            sources = [p for p in producers.get((kind, name), []) if p != ev]
            if not sources:
                if kind == "item" and initial.get(name, 0) <= 0:
                    raise GraphError(f"crafter table: {ev} needs {name}, which nothing in the table produces")
                continue   # held from the start, or a material the world generator provides
            alternatives.append(sources)
        several = [a for a in alternatives if len(a) > 1]
        if several and len(alternatives) > 1:
            raise GraphError(f"crafter table: {ev} needs all of {alternatives}, an AND of ORs, which a subgoal "
                             f"graph cannot express")
        types[ev] = "or" if several else "and"
        edges += [(src, ev) for alt in alternatives for src in alt]
    goal = DEFAULT_GOAL if goal is None else goal
    if goal not in names:
        raise ValueError(f"unknown crafter goal {goal!r}; valid goals: {', '.join(names)}")
    return SubgoalGraph.from_edges(names, sorted(set(edges)), goal, types)


@functools.lru_cache(maxsize=1)
def crafter_graph() -> SubgoalGraph:
    """Crafter's derived graph with the default goal (cached: the table is fixed per installed package)."""
    return derive_graph()


# ----------------------------------------------------------------------------- one world, no picture
class _Sim:
    """One Crafter world stepped as ``crafter.Env.step`` steps it, without drawing the observation.

    Crafter's own methods (time of day, chunk balancing, the picture) are borrowed from ``crafter.Env``
    so the dynamics are the package's; :meth:`step` is ``Env.step`` without ``_obs()`` and without the
    semantic map of its info dict.
    """

    def __init__(self, area: int, creatures: bool) -> None:
        import crafter
        constants, engine, objects, _ = _crafter()
        self._crafter_env = crafter.Env
        self._view = np.array(VIEW)
        self._size = np.array((64, 64))
        self._area = (area, area)
        self._world = engine.World(self._area, constants.materials, (12, 12))
        self._player = None
        self._step = 0
        self._creatures = creatures
        self._reach = 2 * max(VIEW)
        self._actions = constants.actions
        self._views = None

    # Crafter's own code for these, bound to this object's _world, _player, _step and _view
    def _update_time(self):
        return self._crafter_env._update_time(self)

    def _balance_chunk(self, chunk, objs):
        return self._crafter_env._balance_chunk(self, chunk, objs)

    def _balance_object(self, chunk, objs, cls, material, span_dist, despan_dist, spawn_prob, despawn_prob, ctor,
                        target_fn):
        """``crafter.Env._balance_object`` with one change: the chunk's creatures are listed by cell.

        Crafter lists them from a set of objects, whose order follows memory addresses, so which creature
        a despawn removes differs from process to process; listed by cell, the same seed gives the same
        episode (the count, the odds and the draws are Crafter's)."""
        xmin, xmax, ymin, ymax = chunk
        random = self._world.random
        creatures = sorted((obj for obj in objs if isinstance(obj, cls)), key=lambda o: (int(o.pos[0]), int(o.pos[1])))
        mask = self._world.mask(*chunk, material)
        target_min, target_max = target_fn(len(creatures), mask.sum())
        if len(creatures) < int(target_min) and random.uniform() < spawn_prob:
            xs = np.tile(np.arange(xmin, xmax)[:, None], [1, ymax - ymin])
            ys = np.tile(np.arange(ymin, ymax)[None, :], [xmax - xmin, 1])
            xs, ys = xs[mask], ys[mask]
            i = random.randint(0, len(xs))
            pos = np.array((xs[i], ys[i]))
            empty = self._world[pos][1] is None
            away = self._player.distance(pos) >= span_dist
            if empty and away:
                self._world.add(ctor(pos))
        elif len(creatures) > int(target_max) and random.uniform() < despawn_prob:
            obj = creatures[random.randint(0, len(creatures))]
            away = self._player.distance(obj.pos) >= despan_dist
            if away:
                self._world.remove(obj)

    def start(self, snapshot: "_MapSnapshot", episode_seed: int) -> None:
        """Begin an episode on a copy of a generated map, with a fresh random state ``episode_seed``."""
        _, _, objects, _ = _crafter()
        cw = self._world
        cw.reset(seed=episode_seed)
        cw._mat_map[...] = snapshot.materials
        self._step = 0
        self._update_time()
        self._player = objects.Player(cw, snapshot.center)
        cw.add(self._player)
        if self._creatures:
            for kind, pos in snapshot.creatures:
                if kind == "Cow":
                    cw.add(objects.Cow(cw, pos))
                elif kind == "Zombie":
                    cw.add(objects.Zombie(cw, pos, self._player))
                else:
                    cw.add(objects.Skeleton(cw, pos, self._player))

    def generate(self, seed: int) -> None:
        """Crafter's own reset on world seed ``seed`` (``Env.reset`` without its picture); the episode's
        random state continues from the generation, as in Crafter."""
        _, _, objects, worldgen = _crafter()
        cw = self._world
        cw.reset(seed=seed)
        self._step = 0
        self._update_time()
        center = (cw.area[0] // 2, cw.area[1] // 2)
        self._player = objects.Player(cw, center)
        cw.add(self._player)
        worldgen.generate_world(cw, self._player)
        if not self._creatures:
            for obj in cw.objects:
                if obj is not self._player:
                    cw.remove(obj)

    def step(self, action: int) -> None:
        self._step += 1
        self._update_time()
        player = self._player
        player.action = self._actions[action]
        px, py = int(player.pos[0]), int(player.pos[1])
        reach = self._reach
        for obj in self._world.objects:
            if obj is player:            # Crafter measures the others' distance from where the player now is
                obj.update()
                px, py = int(player.pos[0]), int(player.pos[1])
                continue
            p = obj.pos
            if abs(int(p[0]) - px) + abs(int(p[1]) - py) < reach:   # player.distance(obj) < 2 * max(view)
                obj.update()
        if self._creatures and self._step % 10 == 0:
            for chunk, objs in self._world.chunks.items():
                self._balance_chunk(chunk, objs)
        if self._world.daylight < 0.5:
            # Crafter's picture darkens the night with noise drawn from the game's random state; the same
            # numbers are drawn and dropped, so creatures and saplings follow crafter.Env step for step
            self._world.random.uniform(32, 127, _NIGHT_NOISE_SHAPE)

    def render(self, size=None) -> np.ndarray:
        _, engine, _, _ = _crafter()
        if self._views is None:
            from crafter import constants
            textures = _textures()
            item_rows = int(np.ceil(len(constants.items) / self._view[0]))
            self._local_view = engine.LocalView(self._world, textures, [self._view[0], self._view[1] - item_rows])
            self._item_view = engine.ItemView(textures, [self._view[0], item_rows])
            self._views = True
        # the night noise of Crafter's picture comes from the game's random state: drawing a picture
        # must not change what the game does next, so that state is put back
        state = self._world.random.get_state()
        try:
            return self._crafter_env.render(self, size)
        finally:
            self._world.random.set_state(state)


@functools.lru_cache(maxsize=1)
def _textures():
    from crafter import constants, engine
    return engine.Textures(constants.root / "assets")


class _MapSnapshot:
    """A generated map: materials and the creatures' classes and cells (the player starts at the centre)."""

    __slots__ = ("materials", "creatures", "center")

    def __init__(self, materials: np.ndarray, creatures: tuple, center: tuple[int, int]) -> None:
        self.materials, self.creatures, self.center = materials, creatures, center


@functools.lru_cache(maxsize=CRAFTER_MAP_CACHE_SIZE)
def generated_map(size: int, seed: int) -> _MapSnapshot:
    """Crafter's world ``seed`` at ``size`` × ``size``, generated once per process."""
    sim = _Sim(size, creatures=True)
    sim.generate(seed)
    cw = sim._world
    creatures = tuple((type(o).__name__, (int(o.pos[0]), int(o.pos[1]))) for o in cw.objects if o is not sim._player)
    mats = cw._mat_map.copy()
    mats.setflags(write=False)
    return _MapSnapshot(mats, creatures, (int(sim._player.pos[0]), int(sim._player.pos[1])))


# ----------------------------------------------------------------------------- the batched world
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
        constants, _, objects, _ = _crafter()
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
        a = np.asarray(actions, dtype=np.int64)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
        if a.size and (a.min() < 0 or a.max() >= self.n_actions):
            raise ValueError(f"actions must lie in 0..{self.n_actions - 1}")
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
           "generated_map", "KEYS", "DEFAULT_GOAL", "CRAFTER_VERSION", "INSTALL_HINT"]
