"""Intervention sampling (docs/method.md §3): the one sampler of the project, used by the engine
(:meth:`hrc.policies.runner.HierarchicalRunner.sample`, with the learned policies) and by
``hrc discover`` (:func:`hrc.discovery.collect.collect_interventions`, with any controller, e.g.
the oracle).

A trajectory follows a **plan**: a sequence of *segments*; a segment is a tuple of
intervened subgoals that are achieved in turn (each by its policy or controller; under
persistence each stays on: do(X = 1)), followed by Δ random primitive actions whose
transitions are recorded. :func:`sample_plans` runs any number of such plans on a
batched world, every world at once, refilling a world as soon as its trajectory ends.
A segment may hold *any* number of intervened subgoals.

The plans themselves are built in :mod:`hrc.sampling.plans` (the engine's, the recoveries' and
``hrc discover``'s).

Decision (what is kept): only the random-step transitions, and in crafting worlds only
those where the agent acted on an object (pickup/transform on an object cell, the
world's ``acted_on_object``) — moves never change a subgoal, so they carry no
information about the structure (the public reference code keeps the same rows). In
the synthetic world every action addresses a node and every step is kept.

Decision (episode limits): each segment's reaching gets at most ``world.max_steps``
steps (one episode); a reach that ends without its target (a policy's step limit spent) is
retried within that limit. When the limit is hit the segment's remaining targets are
skipped, its exploration still runs (the rows record the state that was reached, so they
are valid data) and the trajectory counts as ``failed``. Exploration continues past the
episode limit: the batched worlds never auto-reset.

Probes (system probes, docs/method.md §2) are counted per phase: ``reach`` (steps spent achieving
interventions) and ``exploration`` (the random steps, kept or not). A world whose
trajectory is over idles until new work arrives; idle steps are not probes.

Reaching is pluggable (:class:`Reacher`): :class:`ControllerReacher` wraps controllers of
the small protocol ``controller.act(batch_idx, targets) -> actions`` (the oracle; one
controller for all targets or a mapping {subgoal index: controller}); the engine's
runner is itself a reacher (its goal-conditioned hierarchical policies).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np

DEFAULT_DELTA = 50
"""Random steps after each achieved intervention (the public reference value)."""

RANDOM_PLAY = -1
"""Target code of a random-play trajectory (the action root A)."""

MAX_RECORDED_TRAJECTORIES = 1000

Plan = Sequence[Sequence[int]]
"""A trajectory's plan: segments, each a sequence of subgoal indices achieved in turn before Δ random steps."""


class Controller(Protocol):
    def act(self, batch_idx: np.ndarray, targets: np.ndarray) -> np.ndarray: ...


class Reacher(Protocol):
    """What :func:`sample_plans` needs to drive worlds toward intervention targets.

    ``items`` is the (B, n) bool backpack/state of every world after the last step.
    """

    items: np.ndarray

    def reset_envs(self, envs: np.ndarray) -> None:
        """Start fresh episodes in ``envs``."""

    def begin(self, envs: np.ndarray, targets: np.ndarray) -> None:
        """Worlds ``envs`` start pursuing ``targets`` (one subgoal each)."""

    def step(self, reaching: np.ndarray, exploring: np.ndarray) -> np.ndarray:
        """One primitive step of every world: ``reaching`` worlds follow their target, ``exploring`` ones act
        uniformly at random; returns the actions taken (B,)."""

    def ended(self, reaching: np.ndarray, over: np.ndarray) -> np.ndarray:
        """Indices of ``reaching`` worlds whose pursuit ended this step (target achieved, the policy gave up, or
        ``over``: the reach limit is hit, which must end it)."""


@dataclass
class SampledPlans:
    """Raw output of :func:`sample_plans`."""

    x_t: np.ndarray
    x_next: np.ndarray
    action: np.ndarray
    tags: np.ndarray                  # per kept row: the first target of its trajectory (RANDOM_PLAY for A)
    trajectories: int
    reach_probes: int
    explore_probes: int
    reached_all: int                  # segments whose every target was held when exploration began
    failed: int                       # trajectories where some segment hit the reach limit
    replay: list[dict] = field(default_factory=list)   # {"target", "layout", "steps": [{"items", "action", "phase"[, "agent"]}]}


def sample_plans(world, reacher: Reacher, plans: Sequence[Plan], delta: int, *, n_replay: int = 0,
                 describe: Callable[[int], dict] | None = None, progress=None) -> SampledPlans:
    """Run every plan once (see the module docstring); worlds are refilled as trajectories end.

    Every random choice (actions, layouts) is the reacher's and the world's, from their seeded generators.
    """
    B, n = world.num_envs, world.n_subgoals
    plans = [[np.asarray(seg, dtype=np.int64) for seg in p] for p in plans]
    reach_limit = int(world.max_steps)
    traj = np.full(B, -1, dtype=np.int64)          # plan index per world (-1 idle)
    seg = np.zeros(B, dtype=np.int64)
    pos = np.zeros(B, dtype=np.int64)
    explore_left = np.zeros(B, dtype=np.int64)     # > 0 exploring; 0 reaching
    reach_steps = np.zeros(B, dtype=np.int64)
    failed_traj = np.zeros(B, dtype=bool)
    xs, xn, acts, tags = [], [], [], []
    first_target = np.array([(p[0][0] if len(p) and len(p[0]) else RANDOM_PLAY) for p in plans], dtype=np.int64)
    counts = {"reach": 0, "explore": 0, "reached_all": 0, "failed": 0, "done": 0}
    rec: dict[int, dict] = {}
    replay: list[dict] = []
    started = 0

    def enter(b: int) -> None:
        """World b begins (or resumes) the reaching part of its current segment."""
        targets = plans[traj[b]][seg[b]]
        items = reacher.items
        while pos[b] < targets.size and items[b, targets[pos[b]]]:
            pos[b] += 1
        if pos[b] < targets.size:
            reacher.begin(np.array([b]), targets[pos[b]: pos[b] + 1])
            return
        explore_left[b] = delta
        counts["reached_all"] += 1

    def start_segment(b: int) -> bool:
        """Begin world b's current segment; False when a later segment has nothing new to intervene on."""
        targets = plans[traj[b]][seg[b]]
        if seg[b] > 0 and targets.size and reacher.items[b, targets].all():
            return False
        pos[b] = 0
        reach_steps[b] = 0
        explore_left[b] = 0
        enter(b)
        return True

    while True:
        idle = np.flatnonzero(traj < 0)
        k = min(idle.size, len(plans) - started)
        if k > 0:
            envs = idle[:k]
            reacher.reset_envs(envs)
            for b in envs:
                b = int(b)
                traj[b], seg[b], failed_traj[b] = started, 0, False
                if len(rec) + len(replay) < n_replay:
                    rec[b] = {"target": int(first_target[started]), "layout": describe(b) if describe else None,
                              "steps": []}
                started += 1
                start_segment(b)
        active = traj >= 0
        if not active.any():
            break
        exploring = active & (explore_left > 0)
        reaching = active & ~exploring
        counts["reach"] += int(reaching.sum())
        counts["explore"] += int(exploring.sum())
        before = reacher.items.copy()
        actions = reacher.step(reaching, exploring)
        items = reacher.items
        keep = exploring & np.asarray(world.acted_on_object, dtype=bool)
        if keep.any():
            xs.append(before[keep]); xn.append(items[keep]); acts.append(actions[keep])
            tags.append(first_target[traj[keep]])
        for b, r in rec.items():
            step = {"items": [int(i) for i in np.flatnonzero(items[b])], "action": int(actions[b]),
                    "phase": "explore" if exploring[b] else "reach"}
            if world.agent_pos is not None:  # a world with a map (crafting)
                step["agent"] = [int(v) for v in world.agent_pos[b]]
            r["steps"].append(step)
        reach_steps[reaching] += 1
        explore_left[exploring] -= 1
        over = reaching & (reach_steps >= reach_limit)
        for b in reacher.ended(reaching, over).tolist():
            if over[b]:   # the reach limit: skip the segment's remaining targets, explore what was reached
                failed_traj[b] = True
                explore_left[b] = delta
            else:
                enter(b)
        for b in np.flatnonzero(exploring & (explore_left == 0)).tolist():
            seg[b] += 1
            while seg[b] < len(plans[traj[b]]) and not start_segment(b):
                seg[b] += 1
            if seg[b] < len(plans[traj[b]]):
                continue
            counts["done"] += 1
            counts["failed"] += int(failed_traj[b])
            traj[b] = -1
            if b in rec:
                replay.append(rec.pop(b))
            if progress is not None:
                progress.update(1)
    cat = (lambda parts, dt, shape: np.concatenate(parts).astype(dt) if parts else np.zeros(shape, dtype=dt))
    return SampledPlans(cat(xs, np.uint8, (0, n)), cat(xn, np.uint8, (0, n)), cat(acts, np.int64, 0),
                        cat(tags, np.int64, 0), counts["done"], counts["reach"], counts["explore"],
                        counts["reached_all"], counts["failed"], replay)


class ControllerReacher:
    """A :class:`Reacher` over controllers (``act(batch_idx, targets) -> actions``), e.g. the oracle."""

    def __init__(self, world, controllers, rng: np.random.Generator):
        self.world, self.controllers, self.rng = world, controllers, rng
        self.target = np.full(world.num_envs, RANDOM_PLAY, dtype=np.int64)
        self.items = world.items

    def reset_envs(self, envs: np.ndarray) -> None:
        self.world.reset(idx=envs)
        self.items = self.world.items
        self.target[envs] = RANDOM_PLAY

    def begin(self, envs: np.ndarray, targets: np.ndarray) -> None:
        self.target[envs] = targets

    def step(self, reaching: np.ndarray, exploring: np.ndarray) -> np.ndarray:
        world = self.world
        actions = self.rng.integers(world.n_actions, size=world.num_envs).astype(np.int64)
        reach = np.flatnonzero(reaching)
        for tgt in np.unique(self.target[reach]):
            sel = reach[self.target[reach] == tgt]
            actions[sel] = np.asarray(_controller_for(self.controllers, int(tgt)).act(sel, self.target[sel]),
                                      dtype=np.int64)
        _, self.items, _ = world.step(actions)
        return actions

    def ended(self, reaching: np.ndarray, over: np.ndarray) -> np.ndarray:
        got = self.items[np.arange(self.items.shape[0]), np.maximum(self.target, 0)]
        return np.flatnonzero(reaching & (got | over))


def _controller_for(controllers, target: int):
    if isinstance(controllers, Mapping):
        if target not in controllers:
            raise ValueError(f"no controller given for intervened subgoal index {target}")
        return controllers[target]
    return controllers
