"""Gymnasium environments: single-world views over the batched cores (B = 1).

There is one implementation of the rules — :class:`~hrc.envs.crafting.BatchedCraftingWorld`
and :class:`~hrc.envs.synthetic.BatchedSyntheticWorld`; these classes add the Gymnasium
API (spaces, seeding, reward, termination, ``info``) around a world of one.
The crafting env steps through the world's plain-Python single-world path
(:meth:`~hrc.envs.crafting.BatchedCraftingWorld.step_one`, same tables as the batch).

Common conventions:

* ``reset(seed=None, options=None)`` seeds ``self.np_random`` (Gymnasium's rule) and the
  world draws every random choice from that generator. ``options`` may hold
  ``{"state": world.get_state()}`` to start from a stored state.
* ``info``: ``ev`` — int64 (n+1,) item bits then the last action (-1 after reset);
  ``items`` — bool (n,); crafting worlds also ``under`` — the name of the object under
  the agent, or None. No timestamps (same seed, same ``info``).
* Decision: stepping an episode that has terminated or been truncated raises
  ``RuntimeError`` (call ``reset()``); Gymnasium leaves this undefined, we make it loud.
* Decision: besides the three ids of the contract, ``hrc/CraftingWorld-v0`` serves
  ``recipes:PATH`` (any recipe book); the ids set no ``max_episode_steps``, because each
  env truncates at its own step limit (no TimeLimit wrapper in the hot loop).
* ``close()`` may be called any number of times.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hrc import GYM_ENVS
from hrc.graphs import SubgoalGraph
from hrc.envs.crafting import BatchedCraftingWorld
from hrc.envs.recipes import RecipeBook, builtin_book, load_recipe_book
from hrc.envs.synthetic import DEFAULT_FALSE_RATE, DEFAULT_NOISE, BatchedSyntheticWorld

RENDER_FPS = 8
FINISHED_MESSAGE = "the episode has ended (terminated or truncated); call reset() before step()"
DEFAULT_SYNTHETIC_SPEC = "tree:b=3,d=4"


def _reset_options(options: dict | None) -> dict | None:
    if options is None:
        return None
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
    unknown = [k for k in options if k != "state"]
    if unknown:
        raise ValueError(f"unknown reset option {unknown[0]!r}; the only option is 'state'")
    return options.get("state")


class _WorldEnv(gym.Env):
    """What every single-world view shares: the render mode check, rendering, state, close."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def _set_render_mode(self, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode

    def _attach_world(self, world) -> None:
        """Mirror the batched core's public attributes and spaces on this single-world view."""
        self.world = world
        self.subgoal_graph: SubgoalGraph = world.subgoal_graph
        self.ev_names = world.ev_names
        self.n_actions = world.n_actions
        self.action_names = world.action_names
        self.goal = world.goal
        self.max_steps = world.max_steps
        self.action_space = spaces.Discrete(self.n_actions)
        self.observation_space = spaces.Box(0.0, 1.0, (world.obs_dim,), np.float32)
        self._finished = True

    def _reset_world(self, seed: int | None, options: dict | None) -> None:
        """The reset every view shares: seed ``np_random`` (Gymnasium's rule), let the world draw
        from it, then start from ``options["state"]`` when given."""
        super().reset(seed=seed)
        state = _reset_options(options)
        self.world.use_generator(self.np_random)
        self.world.reset()
        if state is not None:
            self.world.set_state(state)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render(0)
        return None

    def get_state(self) -> dict[str, np.ndarray]:
        return self.world.get_state()

    def close(self) -> None:
        pass


class CraftingEnv(_WorldEnv):
    """A crafting world defined by a recipe book (docs/method.md §7).

    ## Description
    A grid with a wall border; map objects (stations and resources) on interior cells; an
    agent with a backpack. Picking up a resource or transforming at a station adds the
    recipe's product to the backpack when its required items are held. Nothing is consumed;
    objects stay. Each reset draws a fresh random layout and start cell.

    ## Actions
    ``Discrete(6)``: 0 up, 1 down, 2 left, 3 right, 4 pickup, 5 transform.

    ## Observation
    ``Box(0, 1, (5·K + 4 + n,), float32)``: for each of the K map-object types, 5 flags
    about the nearest object of that type (right, left, below, above, under the agent),
    4 wall flags (wall above, below, left, right of the agent), then the n backpack bits.
    See :mod:`hrc.envs.crafting` for the exact definition.

    ## Rewards
    1 on the step the goal item enters the backpack, else 0.

    ## Termination
    ``terminated`` when the goal item is obtained; ``truncated`` when ``max_steps`` steps
    have been taken without it (Mining 100, Mini-Craft 60).

    ## Arguments
    ``book`` (a RecipeBook, a built-in name "mining"/"minicraft" or a JSON path), ``goal``,
    ``layout`` ("full" | "task" | "reference"), ``counts`` ({object: count}), ``max_steps``, ``render_mode``.

    ## Registered ids
    ``hrc/Minecraft2D-v0`` (Mining book), ``hrc/MiniCraft-v0``, ``hrc/CraftingWorld-v0`` (any book).
    """

    def __init__(self, book: RecipeBook | str = "mining", goal: str | int | None = None, layout: str = "full",
                 counts: dict[str, int] | None = None, max_steps: int | None = None,
                 render_mode: str | None = None) -> None:
        if isinstance(book, str):
            book = builtin_book(book) if book in ("mining", "minicraft") else load_recipe_book(book)
        self._set_render_mode(render_mode)
        self._attach_world(BatchedCraftingWorld(book, 1, goal=goal, layout=layout, counts=counts,
                                                max_steps=max_steps, rng=np.random.default_rng(0)))
        self.book = book
        self._n = self.world.n_subgoals
        self._goal_bit = 1 << self.goal
        self._under_names = (None,) + tuple(book.object_names)
        self._last_bits = -1

    def _refresh_item_cache(self, bits: int) -> None:
        self._last_bits = bits
        self._items = ((bits >> np.arange(self._n)) & 1).astype(bool)
        self._ev = np.append(self._items.astype(np.int64), -1)

    def _info(self, under: int, action: int) -> dict[str, Any]:
        ev = self._ev.copy()
        ev[-1] = action
        return {"ev": ev, "items": self._items.copy(), "under": self._under_names[under + 1]}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reset_world(seed, options)
        self._finished = bool(self.world.items[0, self.goal]) or int(self.world.t[0]) >= self.max_steps
        self._refresh_item_cache(int(self.world.item_bits(0)))
        under = int(self.world.under()[0])
        return self.world.obs()[0], self._info(under, -1)

    def step(self, action):
        if self._finished:
            raise RuntimeError(FINISHED_MESSAGE)
        a = int(action)
        if not 0 <= a < 6:
            raise ValueError(f"action {action!r} is outside Discrete(6)")
        obs, bits, t, under = self.world.step_one(a)
        if bits != self._last_bits:
            self._refresh_item_cache(bits)
        terminated = bool(bits & self._goal_bit)
        truncated = not terminated and t >= self.max_steps
        self._finished = terminated or truncated
        return obs, (1.0 if terminated else 0.0), terminated, truncated, self._info(under, a)


class Minecraft2DEnv(CraftingEnv):
    __doc__ = CraftingEnv.__doc__

    def __init__(self, goal: str | int | None = None, layout: str = "full", counts: dict[str, int] | None = None,
                 max_steps: int | None = None, render_mode: str | None = None) -> None:
        super().__init__("mining", goal, layout, counts, max_steps, render_mode)


class MiniCraftEnv(CraftingEnv):
    __doc__ = CraftingEnv.__doc__

    def __init__(self, goal: str | int | None = None, layout: str = "full", counts: dict[str, int] | None = None,
                 max_steps: int | None = None, render_mode: str | None = None) -> None:
        super().__init__("minicraft", goal, layout, counts, max_steps, render_mode)


class SubgoalGraphEnv(_WorldEnv):
    """The synthetic A-SCM world over a subgoal graph (docs/method.md §2, §7).

    ## Description
    One binary variable per subgoal node; persistence (a node that is on stays on). See
    :mod:`hrc.envs.synthetic` for the exact mechanism.

    ## Actions
    ``Discrete(n)``: action i tries to activate node i. It turns on with probability
    1 − ``noise`` when its AND/OR condition holds (roots: always), and with probability
    ``false_rate`` otherwise.

    ## Observation
    ``Box(0, 1, (n,), float32)``: the node bits.

    ## Rewards
    1 on the step the goal node turns on, else 0.

    ## Termination
    ``terminated`` when the goal node is on; ``truncated`` after ``max_steps`` steps
    (default max(100, 2·n)).

    ## Arguments
    ``graph`` (a SubgoalGraph, or a spec string such as "tree:b=3,d=4", "semi-er:n=50,c=0.5",
    "graph:PATH"), ``goal``, ``noise`` (default 0.1), ``false_rate`` (default 0), ``max_steps``,
    ``render_mode``.

    ## Registered ids
    ``hrc/SubgoalGraph-v0``.
    """

    def __init__(self, graph: SubgoalGraph | str = DEFAULT_SYNTHETIC_SPEC, goal: str | int | None = None,
                 noise: float = DEFAULT_NOISE, false_rate: float = DEFAULT_FALSE_RATE,
                 max_steps: int | None = None, render_mode: str | None = None) -> None:
        if isinstance(graph, str):
            from hrc.envs.specs import ground_truth_graph
            graph = ground_truth_graph(graph)
        self._set_render_mode(render_mode)
        self._attach_world(BatchedSyntheticWorld(graph, 1, goal=goal, noise=noise, false_rate=false_rate,
                                                 max_steps=max_steps, rng=np.random.default_rng(0)))

    def _info(self, obs: np.ndarray, action: int) -> dict[str, Any]:
        items = obs.astype(bool)  # the observation is the node bits
        ev = np.empty(items.size + 1, dtype=np.int64)
        ev[:-1] = items
        ev[-1] = action
        return {"ev": ev, "items": items}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reset_world(seed, options)
        obs = self.world.obs()[0]
        self._finished = bool(obs[self.goal]) or int(self.world.t[0]) >= self.max_steps
        return obs, self._info(obs, int(self.world.last_action[0]))

    def step(self, action):
        if self._finished:
            raise RuntimeError(FINISHED_MESSAGE)
        a = int(action)
        if not 0 <= a < self.n_actions:
            raise ValueError(f"action {action!r} is outside Discrete({self.n_actions})")
        obs, _, t = self.world.step_one(a)
        terminated = bool(obs[self.goal])  # the observation is the node bits
        truncated = not terminated and t >= self.max_steps
        self._finished = terminated or truncated
        return obs, (1.0 if terminated else 0.0), terminated, truncated, self._info(obs, a)


ENV_IDS = {kind: env_id for kind, (env_id, _) in GYM_ENVS.items()}
"""The Gymnasium id of each world kind (from :data:`hrc.GYM_ENVS`)."""


def register_envs() -> None:
    """Register the ids (string entry points, so importing gymnasium stays cheap). Idempotent.

    ``import hrc`` already does this; the table is :data:`hrc.GYM_ENTRY_POINTS`."""
    from hrc import register_gym_ids

    register_gym_ids()


def make_env(spec: str, render_mode: str | None = None, **options) -> gym.Env:
    """A Gymnasium env for a spec string (see :mod:`hrc.envs.specs`), via ``gymnasium.make``."""
    from hrc.envs.specs import parse_env_spec, world_args

    register_envs()
    es = parse_env_spec(spec)
    family, source, kw = world_args(es, **options)
    if family == "crafter":
        raise ValueError(f"{spec!r}: the crafter world has no Gymnasium env; use it batched "
                         f"(hrc.envs.make_batched({spec!r}, num_envs), hrc run --env {spec})")
    if family == "crafting":
        if es.kind == "minecraft":
            return gym.make(ENV_IDS["minecraft"], render_mode=render_mode, **kw)
        if es.kind == "minicraft":
            return gym.make(ENV_IDS["minicraft"], render_mode=render_mode, **kw)
        return gym.make(ENV_IDS["recipes"], book=source, render_mode=render_mode, **kw)
    return gym.make(ENV_IDS["synthetic"], graph=source, render_mode=render_mode, **kw)
