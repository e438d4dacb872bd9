"""One Crafter world stepped without its picture, and the cache of generated maps.

The stepping is ``crafter.Env.step``'s (its methods are borrowed, not copied) minus the drawing, which
dominates Crafter's step time; :func:`generated_map` keeps each generated map once per process because
a generation costs seconds (docs/crafter.md, "Worlds and speed").
"""

from __future__ import annotations

import functools

import numpy as np

from hrc.envs.crafter_options import crafter_modules
from hrc.limits import CRAFTER_MAP_CACHE_SIZE

VIEW = (9, 9)                # Crafter's default view: 9 × 7 of terrain above a 9 × 2 inventory strip
_NIGHT_NOISE_SHAPE = (63, 49)   # Crafter's 64-pixel picture: 9 x 7 terrain cells of 7 x 7 pixels


class _Sim:
    """One Crafter world stepped as ``crafter.Env.step`` steps it, without drawing the observation.

    Crafter's own methods (time of day, chunk balancing, the picture) are borrowed from ``crafter.Env``
    so the dynamics are the package's; :meth:`step` is ``Env.step`` without ``_obs()`` and without the
    semantic map of its info dict.
    """

    def __init__(self, area: int, creatures: bool) -> None:
        import crafter
        constants, engine, objects, _ = crafter_modules()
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
        _, _, objects, _ = crafter_modules()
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
        _, _, objects, worldgen = crafter_modules()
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
        _, engine, _, _ = crafter_modules()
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


__all__ = ["generated_map"]
