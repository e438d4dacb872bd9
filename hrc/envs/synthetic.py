"""Batched synthetic A-SCM world over any subgoal graph (docs/method.md §2, §5, §7).

One action per node: action i means "try to activate X_i". With θ_i the AND (OR) of the
parents' values at time t (roots: θ = 1, they are children of the action ``A``):

* if θ_i = 1, X_i turns on with probability 1 − ρ (``noise`` ρ: the XOR noise fails the activation);
* if θ_i = 0, X_i turns on with probability ``false_rate`` (the XOR noise fires; default 0);
* persistence: a node that is on stays on for the rest of the episode; the noise can
  fail or delay an activation but never turns a node off. All other nodes keep their values.

Decision: only the persistent variant is implemented (docs/method.md §2 makes the
non-persistent one optional). Decision: the default step limit is
max(100, 2·n): the oracle needs at most n activations, each succeeding with
probability 1 − ρ, so 2·n leaves room for ρ up to about 1/2 on the deepest goals.

Decision: the default noise is ρ = 0.1 (docs/method.md §2 only needs ρ < 1/2; values ≥ 1/2 are
refused) and the default false-activation rate is 0.

The observation is the n item bits as float32. ``acted_on_object`` is always true:
every action addresses a node.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from hrc.graphs import SubgoalGraph
from hrc.graphs.activation import can_turn_on
from hrc.envs.protocol import FullyObservedDefaults, checked_actions

DEFAULT_NOISE = 0.1
DEFAULT_FALSE_RATE = 0.0
MIN_MAX_STEPS = 100
STEPS_PER_NODE = 2
PADDED_TABLE_LIMIT = 1 << 22
"""Largest padded parent table (n × widest in-degree entries) before the CSR path is used."""


def default_max_steps(n: int) -> int:
    return max(MIN_MAX_STEPS, STEPS_PER_NODE * n)


class BatchedSyntheticWorld(FullyObservedDefaults):
    """B synthetic A-SCM worlds over ``graph`` (see the module docstring); a
    :class:`~hrc.envs.protocol.BatchedWorld`."""

    def __init__(self, graph: SubgoalGraph, num_envs: int = 1, seed: int | None = None, *,
                 goal: str | int | None = None, noise: float = DEFAULT_NOISE,
                 false_rate: float = DEFAULT_FALSE_RATE, max_steps: int | None = None,
                 rng: np.random.Generator | None = None) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        for label, v in (("noise", noise), ("false_rate", false_rate)):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not 0.0 <= v < 0.5:
                raise ValueError(f"{label} must be a probability in [0, 0.5), got {v!r}")
        self.subgoal_graph = graph.with_goal(goal) if goal is not None else graph
        self.goal = self.subgoal_graph.goal
        self.num_envs = int(num_envs)
        self.n_subgoals = graph.n
        self.n_actions = graph.n
        self.action_names = tuple(f"activate {name}" for name in graph.names)
        self.obs_dim = graph.n
        self.ev_names = graph.names
        self.noise = float(noise)
        self.false_rate = float(false_rate)
        if max_steps is None:
            max_steps = default_max_steps(graph.n)
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.max_steps = int(max_steps)
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        n = graph.n
        # parents padded to the widest node; pad index n is always off, n+1 always on, so the
        # AND (all) / OR (any) of a padded row is the node's condition. Roots pad with "on".
        # A graph with a very wide node would make that table huge: it then uses the
        # compressed (CSR) parent lists and counts the parents that are on instead.
        width = max(1, max((len(p) for p in graph.parents), default=1))
        self._padded = n * width <= PADDED_TABLE_LIMIT
        if self._padded:
            table = np.empty((n, width), dtype=np.int64)
            for i, ps in enumerate(graph.parents):
                pad = n + 1 if (graph.types[i] == "and" or not ps) else n
                table[i] = list(ps) + [pad] * (width - len(ps))
            self._parent_table = table
        self._degree = np.array([len(p) for p in graph.parents], dtype=np.int64)
        self._ptr = np.concatenate([[0], np.cumsum(self._degree)]).astype(np.int64)
        self._flat_parents = np.array([p for ps in graph.parents for p in ps], dtype=np.int64)
        self._is_and = graph.is_and | np.array([not p for p in graph.parents])
        B = self.num_envs
        self._state = np.zeros((B, n + 2), dtype=bool)
        self._state[:, n + 1] = True
        self._t = np.zeros(B, dtype=np.int64)
        self._last_action = np.full(B, -1, dtype=np.int64)
        self._rows = np.arange(B)
        # plain-Python copies for the single-world fast path (step_one)
        self._py_parents = [list(ps) for ps in graph.parents]
        self._py_and = [bool(x) for x in self._is_and]
        self.reset()

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None, idx=None) -> np.ndarray:
        if seed is not None:
            self.seed(seed)
        n = self.n_subgoals
        sel = slice(None) if idx is None else np.asarray(idx, dtype=np.int64).reshape(-1)
        self._state[sel, :n] = False
        self._t[sel] = 0
        self._last_action[sel] = -1
        if self.num_envs == 1:
            self._sync_fast_path()
        return self.obs()

    def _sync_fast_path(self) -> None:
        self._py_on = self._state[0, : self.n_subgoals].tolist()
        self._obs0 = self._state[0, : self.n_subgoals].astype(np.float32)
        self._py_t = int(self._t[0])

    def step_one(self, action: int) -> tuple[np.ndarray, bool, int]:
        """World 0 of a B = 1 world in plain Python (the single Gymnasium env's lean path).

        Same mechanism and the same generator draws (one uniform per step) as :meth:`step`;
        returns (obs (n,) float32, whether node ``action`` is now on, t).
        """
        if self.num_envs != 1:
            raise RuntimeError("step_one is the B = 1 fast path; use step() for batches")
        a = int(action)
        on = self._py_on
        ps = self._py_parents[a]
        if not ps:
            cond = True
        elif self._py_and[a]:
            cond = all(on[p] for p in ps)
        else:
            cond = any(on[p] for p in ps)
        u = self._rng.random(1)[0]
        if not on[a] and (u < 1.0 - self.noise if cond else u < self.false_rate):
            on[a] = True
            self._state[0, a] = True
            self._obs0[a] = 1.0
        self._py_t += 1
        self._t[0] = self._py_t
        self._last_action[0] = a
        return self._obs0.copy(), on[a], self._py_t

    def activatable(self, nodes: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Whether node ``nodes[b]``'s AND/OR condition holds in world ``rows[b]``."""
        rows = self._rows if rows is None else rows
        if self._padded:
            vals = self._state[rows[:, None], self._parent_table[nodes]]
            return np.where(self._is_and[nodes], vals.all(axis=1), vals.any(axis=1))
        deg = self._degree[nodes]
        total = int(deg.sum())
        which = np.repeat(np.arange(len(nodes)), deg)
        offset = np.arange(total) - np.repeat(np.cumsum(deg) - deg, deg)
        parents = self._flat_parents[np.repeat(self._ptr[nodes], deg) + offset]
        on = np.bincount(which, weights=self._state[rows[which], parents], minlength=len(nodes))
        return can_turn_on(on, deg, self._is_and[nodes])

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = checked_actions(actions, self.num_envs, self.n_actions)
        cond = self.activatable(a)
        u = self._rng.random(self.num_envs)
        turns_on = np.where(cond, u < 1.0 - self.noise, u < self.false_rate)
        self._state[self._rows, a] |= turns_on
        self._t += 1
        self._last_action = a.copy()
        if self.num_envs == 1:
            self._sync_fast_path()
        items = self.items
        return items.astype(np.float32), items, self._t.copy()

    def obs(self) -> np.ndarray:
        return self._state[:, : self.n_subgoals].astype(np.float32)

    @property
    def items(self) -> np.ndarray:
        return self._state[:, : self.n_subgoals].copy()

    def items_of(self, idx: np.ndarray) -> np.ndarray:
        """(R, n) bool node values of the worlds in ``idx`` (no copy of the others)."""
        return self._state[idx, : self.n_subgoals]

    @property
    def t(self) -> np.ndarray:
        return self._t.copy()

    @property
    def acted_on_object(self) -> np.ndarray:
        return np.ones(self.num_envs, dtype=bool)

    @property
    def last_action(self) -> np.ndarray:
        return self._last_action.copy()

    def ev(self) -> np.ndarray:
        return np.concatenate([self.items.astype(np.int64), self._last_action[:, None]], axis=1)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"items": self.items, "t": self._t.copy(), "last_action": self._last_action.copy()}

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        B, n = self.num_envs, self.n_subgoals
        try:
            items = np.asarray(state["items"], dtype=bool).reshape(B, n)
            t = np.asarray(state.get("t", np.zeros(B)), dtype=np.int64).reshape(B)
            last = np.asarray(state.get("last_action", np.full(B, -1)), dtype=np.int64).reshape(B)
        except (KeyError, ValueError) as e:
            raise ValueError(f"state does not fit this world ({B} worlds, {n} nodes): {e}") from None
        self._state[:, :n] = items
        self._t, self._last_action = t.copy(), last.copy()
        if self.num_envs == 1:
            self._sync_fast_path()

    def render(self, i: int = 0) -> np.ndarray:
        from hrc.envs.render import render_synthetic
        return render_synthetic(self, i)
