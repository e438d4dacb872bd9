"""A batched world whose agent does not observe some subgoals (the world option ``hidden=``).

:class:`HiddenEVWorld` wraps a :class:`~hrc.envs.crafting.BatchedCraftingWorld` or a
:class:`~hrc.envs.synthetic.BatchedSyntheticWorld`. The inner world runs unchanged: a hidden
item still exists, is still made by its recipe (or mechanism) and still gates its children.
What the agent gets is projected: the EV vector (``items``, ``ev()``), the observation (the
hidden items' backpack bits are removed; the direction and wall flags stay) and therefore the
discovery data and the rewards (a goal is judged on the visible items) contain only the
visible subgoals, in their original order. The action space is the inner world's.

``subgoal_graph`` is the graph the agent can hope for, the full truth with the hidden subgoals
marginalised out (:func:`hrc.graphs.hidden.marginalise`); ``full_graph`` is the full truth and
``marginalised`` carries both with the notes on what cannot be discovered.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from hrc.graphs.hidden import Marginalised, marginalise

_PASS_THROUGH = frozenset({
    "layout", "false_rate", "height", "width", "object_names", "n_objects",
    "n_cells", "n_features", "under", "object_grid", "nearest_distance",
})
"""Inner-world attributes outside :class:`~hrc.envs.protocol.BatchedWorld` that do not depend on the
subgoal indexing (read through unchanged); the protocol's own members are set explicitly."""


class HiddenEVWorld:
    """The inner world seen without the ``hidden`` subgoals (full-graph indices); a
    :class:`~hrc.envs.protocol.BatchedWorld`."""

    def __init__(self, world, hidden) -> None:
        self.inner = world
        self.marginalised: Marginalised = marginalise(world.subgoal_graph, hidden)
        self.full_graph = world.subgoal_graph
        self.subgoal_graph = self.marginalised.graph
        self.goal = self.subgoal_graph.goal
        self.hidden_names = self.marginalised.hidden
        self.visible = np.array(self.marginalised.visible, dtype=np.int64)
        self.hidden = np.array([self.full_graph.index(h) for h in self.hidden_names], dtype=np.int64)
        self.ev_names = tuple(self.subgoal_graph.names)
        self.n_subgoals = len(self.visible)
        self.num_envs = world.num_envs
        self.n_actions = world.n_actions
        self.action_names = world.action_names
        self.max_steps = world.max_steps
        # capabilities that do not depend on the subgoal indexing: the inner world's
        self.noise, self.book, self.counts = world.noise, world.book, world.counts
        self.describe_layout = world.describe_layout
        base = world.obs_dim - world.n_subgoals  # the backpack bits are the observation's last n columns
        self._obs_cols = np.concatenate([np.arange(base), base + self.visible]).astype(np.int64)
        self.obs_dim = len(self._obs_cols)

    def __getattr__(self, name: str):
        if name in _PASS_THROUGH:
            return getattr(self.inner, name)
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    # ------------------------------------------------------------- the agent's view
    def reset(self, seed: int | None = None, idx=None) -> np.ndarray:
        return self.inner.reset(seed=seed, idx=idx)[:, self._obs_cols]

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obs, items, t = self.inner.step(actions)
        return obs[:, self._obs_cols], items[:, self.visible], t

    def obs(self) -> np.ndarray:
        return self.inner.obs()[:, self._obs_cols]

    @property
    def items(self) -> np.ndarray:
        """(B, visible) bool: the visible subgoals held."""
        return self.inner.items[:, self.visible]

    @property
    def t(self) -> np.ndarray:
        return self.inner.t

    @property
    def acted_on_object(self) -> np.ndarray:
        return self.inner.acted_on_object

    @property
    def agent_pos(self) -> np.ndarray | None:
        return self.inner.agent_pos

    @property
    def last_action(self) -> np.ndarray:
        return self.inner.last_action

    def ev(self) -> np.ndarray:
        """(B, visible + 1) int64 EV vectors: visible subgoal bits then the last action."""
        return np.concatenate([self.items.astype(np.int64), self.inner.last_action[:, None]], axis=1)

    # ------------------------------------------------------------- the world itself
    def seed(self, seed: int | None) -> None:
        self.inner.seed(seed)

    def use_generator(self, rng: np.random.Generator) -> None:
        self.inner.use_generator(rng)

    def get_state(self) -> dict[str, np.ndarray]:
        """The inner world's full state (hidden items included: the world still holds them)."""
        return self.inner.get_state()

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        self.inner.set_state(state)

    def render(self, i: int = 0) -> np.ndarray:
        return self.inner.render(i)

    def oracle(self):
        """The scripted planner of the inner world, addressed by visible subgoal index."""
        from hrc.envs.oracle import oracle_controller

        inner, visible = oracle_controller(self.inner), self.visible

        class _VisibleTargets:
            def act(self, idx, targets):
                t = np.asarray(targets, dtype=np.int64)
                return inner.act(idx, visible[t])

        return _VisibleTargets()

    def twin_groups(self) -> tuple[tuple[int, ...], ...]:
        """The inner book's twin groups (items one action always makes together) over the visible subgoals:
        a hidden twin drops out, and a group left with one visible member is no longer a group."""
        book = self.inner.book
        if book is None:
            return ()
        pos = {int(f): k for k, f in enumerate(self.visible)}
        groups = (tuple(sorted(pos[i] for i in g if i in pos)) for g in book.twin_groups())
        return tuple(sorted(g for g in groups if len(g) > 1))

    def notes_for(self, reachable: list[str]) -> list[str]:
        """Event notes: who is hidden, the undiscoverable edges, and for each reachable subgoal below a
        hidden one, that its policy must make it unseen (and when its marginal type is approximate)."""
        m = self.marginalised
        out = m.notes()[:1]
        for name in reachable:
            if name in m.makes_hidden:
                out.append(m.policy_note(name))
            if name in m.inexact:
                out.append(m.inexact[name])
        return out


def world_twin_groups(world) -> tuple[tuple[int, ...], ...]:
    """Twin groups (indices of the agent's subgoals) of any batched world: a crafting world's book's,
    a :class:`HiddenEVWorld`'s over its visible subgoals, none for a world without recipes."""
    if isinstance(world, HiddenEVWorld):
        return world.twin_groups()
    return world.book.twin_groups() if world.book is not None else ()
