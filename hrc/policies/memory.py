"""Episode memory: the agent's own record of the operations it performed this episode.

With some subgoals hidden (world option ``hidden=``), the level-0 policy of a visible child of a
hidden item has to make that item without seeing it: its observation is the same before and
after it picked the hidden item up, so a memoryless policy cannot tell "fetch it" from "go on
to the station" (measured, Mini-Craft ``hidden=stone``, seed 0: the pickaxe's policy stayed at
success 0.0–0.06 over 1000 attempts with any level-0 step limit 15, 30 or 60).

:class:`EpisodeMemory` wraps the world the *agent* steps (runner and learner) and appends to
every observation one flag per (operation, map-object type): "this episode, I did this
operation while standing on an object of this type". It is built only from what the agent
already has: its own actions, ``acted_on_object`` and the ``under`` flags of its observation;
it never reads the world's hidden state. Reset with the episode.

Decision: memory keys are (pickup, transform) × the K object types of a crafting world (the
``under`` flag of type k is observation column 5·k + 4, see :mod:`hrc.envs.crafting`); a world
without map objects (the synthetic world) gets one flag per primitive action taken. Everything
else (``items``, ``ev()``, the discovery data, the rewards) passes through unchanged, so
discovery never sees the memory.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

PICKUP, TRANSFORM = 4, 5  # hrc.envs.crafting.ACTION_NAMES


class EpisodeMemory:
    """``world`` as the agent steps it, with the episode-memory flags appended to its observation."""

    def __init__(self, world) -> None:
        self.inner = world
        self._crafting = world.book is not None  # a crafting world: map objects to stand on
        self.n_memory = 2 * int(world.n_objects) if self._crafting else int(world.n_actions)
        self.obs_dim = int(world.obs_dim) + self.n_memory
        self._mem = np.zeros((world.num_envs, self.n_memory), dtype=np.float32)
        self.enabled = True
        """False: the flags are kept but the policies see zeros in their place (RecoveryConfig.episode_memory
        "on-failure" before its trigger), so enabling it mid-episode shows the whole episode's record."""

    def __getattr__(self, name: str):  # world-specific members (e.g. a crafting world's ``under``)
        return getattr(self.inner, name)

    def _with_memory(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs, self._mem if self.enabled else np.zeros_like(self._mem)], axis=1)

    def reset(self, seed: int | None = None, idx=None) -> np.ndarray:
        obs = self.inner.reset(seed=seed, idx=idx)
        rows = slice(None) if idx is None else np.asarray(idx, dtype=np.int64).reshape(-1)
        self._mem[rows] = 0.0
        return self._with_memory(obs)

    def step(self, actions):
        obs, items, t = self.inner.step(actions)
        a = np.asarray(actions, dtype=np.int64)
        acted = np.asarray(self.inner.acted_on_object, dtype=bool)
        if self._crafting:
            n_obj = self.n_memory // 2
            under = obs[:, 4:5 * n_obj:5] > 0.5          # (B, K): the object types under the agent
            for col, op in ((0, PICKUP), (n_obj, TRANSFORM)):
                hit = acted & (a == op)
                self._mem[:, col:col + n_obj][hit] = np.maximum(self._mem[:, col:col + n_obj][hit], under[hit])
        else:
            self._mem[np.arange(len(a)), a] = 1.0
        return self._with_memory(obs), items, t

    def obs(self) -> np.ndarray:
        return self._with_memory(self.inner.obs())

    def get_state(self) -> dict[str, np.ndarray]:
        state = dict(self.inner.get_state())
        state["episode_memory"] = self._mem.copy()
        return state

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        state = dict(state)
        mem = state.pop("episode_memory", None)
        self.inner.set_state(state)
        self._mem = np.zeros_like(self._mem) if mem is None else np.array(mem, dtype=np.float32)


def _read_through(name: str) -> property:
    return property(lambda self: getattr(self.inner, name), doc=f"The inner world's ``{name}``.")


# The BatchedWorld members the memory does not change, spelled out (not only via __getattr__) so that the
# protocol check (hrc.envs.protocol.BatchedWorld, which may look attributes up statically) sees them.
for _name in ("num_envs", "n_subgoals", "n_actions", "action_names", "ev_names", "max_steps", "subgoal_graph",
              "goal", "hidden_names", "visible", "full_graph", "noise", "book", "counts", "describe_layout",
              "agent_pos", "items", "t", "last_action", "acted_on_object", "ev", "seed", "use_generator",
              "render", "notes_for"):
    setattr(EpisodeMemory, _name, _read_through(_name))
del _name
