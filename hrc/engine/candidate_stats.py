"""The training record of one subgoal in the engine loop (docs/method.md §3: "train policies for R")."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass
class CandidateStats:
    """What the loop knows of one subgoal's training; the success window decides acceptance.

    ``window``: outcomes of the last ``HRCConfig.success_window`` attempts (the success ratio is
    their mean); ``attempts`` / ``probes``: over the whole run; ``round_*``: in the current
    iteration's training round (reset when the round ends); ``round_start_ratio``: the ratio when
    the round began (a candidate that rose by ``recovery.min_improvement`` is kept, not set aside).
    """

    window: list[bool] = field(default_factory=list)
    attempts: int = 0
    probes: int = 0
    round_attempts: int = 0
    round_probes: int = 0
    round_start_ratio: float = 0.0

    @property
    def ratio(self) -> float:
        return sum(self.window) / len(self.window) if self.window else 0.0

    def record(self, success: bool, window: int) -> None:
        """One finished attempt: into the window (keeping the last ``window``) and the counters."""
        self.window = (self.window + [bool(success)])[-window:]
        self.attempts += 1
        self.round_attempts += 1

    def new_round(self) -> None:
        self.round_attempts = self.round_probes = 0

    def to_dict(self) -> dict:
        return asdict(self)
