"""The batched-world interface: what the runner, the samplers, the oracle controllers, the renderer,
the gym views and the engine read from a world.

:class:`BatchedWorld` is a runtime-checkable :class:`typing.Protocol`. The crafting world
(:class:`~hrc.envs.crafting.BatchedCraftingWorld`), the synthetic A-SCM world
(:class:`~hrc.envs.synthetic.BatchedSyntheticWorld`) and the partially observed wrapper
(:class:`~hrc.envs.hidden_world.HiddenEVWorld`) implement it; so does the agent's
:class:`~hrc.policies.memory.EpisodeMemory` view.

Capabilities that only some worlds have are real attributes with a neutral value on every world,
not ``hasattr`` probes: a world without map objects has ``book = None``, ``agent_pos = None`` and
``describe_layout = None``; a world whose agent sees every subgoal has ``hidden_names = ()`` and
``full_graph = None``; a world without activation noise (a crafting world) has ``noise = None``.
:class:`FullyObservedDefaults` holds those neutral values for the two base worlds.

Decision: ``describe_layout`` is either a callable (world index -> JSON-able layout) or None, because
the samplers hand it on as an optional callback; ``visible`` is an index array over the full world's
subgoals (``arange(n)`` when nothing is hidden).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Protocol, runtime_checkable

import numpy as np

from hrc.graphs import SubgoalGraph


def checked_actions(actions, num_envs: int, n_actions: int) -> np.ndarray:
    """One action per world as int64, or a ValueError naming what is wrong (every world's ``step``)."""
    a = np.asarray(actions, dtype=np.int64)
    if a.shape != (num_envs,):
        raise ValueError(f"actions must have shape ({num_envs},), got {a.shape}")
    if a.size and (a.min() < 0 or a.max() >= n_actions):
        raise ValueError(f"actions must lie in 0..{n_actions - 1}")
    return a


@runtime_checkable
class BatchedWorld(Protocol):
    """B independent worlds stepped at once (all arrays are indexed by world first)."""

    num_envs: int                      # B
    n_subgoals: int                    # n: the agent's subgoals (EV bits)
    n_actions: int
    action_names: tuple[str, ...]
    obs_dim: int
    ev_names: tuple[str, ...]          # the n subgoal names, EV order
    max_steps: int                     # episode step limit (the caller resets; ``step`` never does)
    subgoal_graph: SubgoalGraph        # the truth the agent can hope to discover
    goal: int
    # ---- optional capabilities, with neutral values on the worlds that lack them
    hidden_names: tuple[str, ...]      # subgoals the agent does not observe
    visible: np.ndarray                # indices (over the full world's subgoals) of the agent's subgoals
    full_graph: SubgoalGraph | None    # the full truth when some subgoals are hidden, else None
    noise: float | None                # synthetic A-SCM activation noise ρ; None without noise
    book: Any                          # the recipe book of a crafting world, else None
    counts: Mapping[str, int] | None   # objects placed per type (crafting), else None
    describe_layout: Callable[[int], dict] | None  # replay layout of world i (crafting), else None
    agent_pos: np.ndarray | None       # (B, 2) agent row, column (crafting), else None

    @property
    def items(self) -> np.ndarray: ...          # (B, n) bool subgoals held
    @property
    def t(self) -> np.ndarray: ...              # (B,) steps since each world's reset
    @property
    def last_action(self) -> np.ndarray: ...    # (B,) last action, -1 after reset
    @property
    def acted_on_object(self) -> np.ndarray: ...  # (B,) bool: the last action addressed an object

    def reset(self, seed: int | None = None, idx=None) -> np.ndarray: ...
    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def obs(self) -> np.ndarray: ...
    def ev(self) -> np.ndarray: ...
    def seed(self, seed: int | None) -> None: ...
    def use_generator(self, rng: np.random.Generator) -> None: ...
    def get_state(self) -> dict[str, np.ndarray]: ...
    def set_state(self, state: Mapping[str, np.ndarray]) -> None: ...
    def render(self, i: int = 0) -> np.ndarray: ...
    def notes_for(self, reachable: list[str]) -> list[str]: ...


class FullyObservedDefaults:
    """The neutral capability values of a world whose agent sees every subgoal (base worlds)."""

    hidden_names: tuple[str, ...] = ()
    full_graph: SubgoalGraph | None = None
    noise: float | None = None
    book: Any = None
    counts: Mapping[str, int] | None = None
    describe_layout: Callable[[int], dict] | None = None
    agent_pos: np.ndarray | None = None
    n_subgoals: int
    _rng: np.random.Generator

    @property
    def visible(self) -> np.ndarray:
        return np.arange(self.n_subgoals)

    def use_generator(self, rng: np.random.Generator) -> None:
        """Draw every later random choice from ``rng`` (a Gymnasium env's ``np_random``)."""
        self._rng = rng

    def notes_for(self, reachable: list[str]) -> list[str]:
        """No notes: nothing is hidden."""
        return []
