"""Hyperparameters of the goal-conditioned hierarchical DQN (docs/method.md §3).

Reference values (the public code) are quoted per field; where we chose differently the
docstring says why.
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass
class PolicyConfig:
    """Goal-conditioned hierarchical DQN settings (one Q-network per hierarchy level)."""

    hidden: tuple[int, ...] = (128, 128)
    """Hidden layer sizes of every level's MLP (small: the observation is a few dozen flags)."""
    lr: float = 1e-3
    """Adam learning rate. Decision: 1e-3 (reference 1e-4): the small flag-input MLPs with clipped targets train stably at this rate (not measured against 1e-4 on Minecraft)."""
    batch_size: int = 128
    """Minibatch size of every update (reference 128)."""
    gamma: float = 0.9
    """Discount of the level-0 (primitive-action) policies (reference 0.9)."""
    gamma_high: float = 0.95
    """Discount of every higher level (reference 0.95 for the task level; Decision: every option level is some subgoal's task level, so all use it)."""
    step_limit: int = 15
    """Primitive steps a level-0 policy gets to achieve its subgoal (the reference's horizon, 15)."""
    step_limit_high: int = 5
    """Option choices a higher-level policy gets (the reference's higher-level horizon, 5)."""
    eps_explore: float = 0.2
    """epsilon-greedy exploration of the policies being trained (candidates of the reachable set)."""
    eps_option: float = 0.05
    """epsilon of already controllable subgoals when they run as options (nearly greedy: they are tools, not learners)."""
    eps_eval: float = 0.05
    """Decision: epsilon 0.05 at evaluation (a little noise breaks deterministic loops of a greedy policy; on Mini-Craft greedy 0.89 vs 0.93 at 0.05)."""
    subgoal_test_prob: float = 0.2
    """HAC subgoal testing: probability that an option runs greedily; if it then fails the chooser gets -step_limit_high (reference 0.2, penalty -horizon)."""
    hindsight: bool = True
    """Hindsight relabelling: every subgoal newly achieved becomes the goal of the last `step_limit` level-0 steps (reward 0 and terminal on the step that achieved it). Decision: higher levels are not relabelled (their options are masked per goal, so a relabelled choice is often invalid for the new goal)."""
    replay_ratio: float = 8.0
    """Gradient samples per stored on-policy transition (updates = new transitions x ratio / batch). Decision: 8; measured on Minecraft iron (seed 0): ratio 4 needed 525 k probes to success 0.5, ratio 8 338 k."""
    learning_starts: int = 256
    """Transitions a level's buffer needs before it is updated."""
    replay_capacity: int = 200_000
    """Ring-buffer capacity of the level-0 replay (preallocated numpy; ~40 MB for Minecraft)."""
    replay_capacity_high: int = 50_000
    """Ring-buffer capacity of each higher level's replay."""
    target_period: int = 250
    """Updates between hard copies of the online network into the target network (double DQN)."""
    grad_clip: float = 10.0
    """Gradient-norm clip of every update."""
    mask_self_by_type: bool = True
    """Decision: the 'make it yourself' option of an AND subgoal is offered only once all its estimated parents are held (OR: one); held parents are never offered."""

    def validate(self) -> None:
        positive = ("lr", "batch_size", "step_limit", "step_limit_high", "replay_capacity", "replay_capacity_high",
                    "target_period", "replay_ratio", "grad_clip")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"policy.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("gamma", "gamma_high"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"policy.{name} must lie in [0, 1), got {getattr(self, name)!r}")
        for name in ("eps_explore", "eps_option", "eps_eval", "subgoal_test_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"policy.{name} must lie in [0, 1], got {getattr(self, name)!r}")
        if not self.hidden or any(int(h) <= 0 for h in self.hidden):
            raise ValueError(f"policy.hidden must be a non-empty list of positive sizes, got {self.hidden!r}")
        if self.learning_starts < 0:
            raise ValueError(f"policy.learning_starts must be ≥ 0, got {self.learning_starts}")

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PolicyConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown policy setting(s) {sorted(unknown)}; valid: {sorted(known)}")
        d = dict(d)
        if "hidden" in d:
            d["hidden"] = tuple(int(h) for h in d["hidden"])
        return cls(**d)
