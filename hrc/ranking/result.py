"""What a ranking is asked and what it answers: :class:`RankOptions` (the rules' keyword options, each
bounded by hrc.limits), :class:`CandidateScore` (one controllable subgoal's numbers, as the decision
read them) and :class:`RankResult` (the choice, its plan and the sentence saying how it was made).
The rules themselves are in :mod:`hrc.ranking.rules` and :mod:`hrc.ranking.hybrid`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, Sequence

import numpy as np

import hrc.limits as limits
from hrc.ranking.ece import DEFAULT_HORIZON, DEFAULT_N_ROLLOUTS, MAX_BATCH_ELEMENTS

DEFAULT_MAX_ENUMERATE = 10
"""Hybrid: enumerate every subset while at most this many controllable subgoals have a path
to the goal (2^10 − 1 = 1023 subsets); beyond, the greedy search of :func:`hrc.ranking.hybrid.greedy_chain`."""

TIE_BREAKS = ("lowest-g", "first-accepted")
"""Fallback chains when the rule's own score cannot decide (see :mod:`hrc.ranking.rules`)."""
UNDEFINED_ECE = "the goal has not appeared in the data yet"
"""The exact wording used when ECE toward the goal is undefined (docs/method.md §4)."""
H_WEIGHTED_PATH = "weighted path to the goal"
H_NODES_ON_PATHS = "nodes on the paths from S to the goal"


@dataclass(frozen=True)
class RankOptions:
    """Tunable knobs of the ranking rules (passed to :func:`rank` as keyword options)."""

    n_rollouts: int = DEFAULT_N_ROLLOUTS
    """Monte-Carlo rollouts per ECE estimate (per candidate, per branch)."""
    horizon: int = DEFAULT_HORIZON
    """Δ: model steps rolled after the intervention."""
    max_enumerate: int = DEFAULT_MAX_ENUMERATE
    """Hybrid: exhaustive subset search up to this many relevant controllable subgoals."""
    min_effect: float = 0.0
    """An ECE estimate counts as non-zero when strictly above this."""
    max_batch_elements: int = MAX_BATCH_ELEMENTS
    """Memory bound of one rollout block (rollouts × nodes)."""
    tie_break: str = "lowest-g"
    """Fallback chain: ``lowest-g`` (f = g + h, then g, then seeded random) or ``first-accepted``
    (the published stable sort: the first accepted candidate)."""
    goal_in_data: bool = True
    """False when the goal has never turned on in the data: ECE toward it is undefined."""

    def __post_init__(self) -> None:
        # every bound lives in hrc.limits, so the engine's config validation and the rule agree
        _check_int("n_rollouts", self.n_rollouts, 2, limits.MAX_RANK_ROLLOUTS)
        _check_int("horizon", self.horizon, 1, limits.MAX_RANK_HORIZON)
        _check_int("max_enumerate", self.max_enumerate, 1, limits.MAX_RANK_ENUMERATE)
        _check_int("max_batch_elements", self.max_batch_elements, 1, limits.MAX_RANK_BATCH_ELEMENTS)
        if not (isinstance(self.min_effect, (int, float)) and math.isfinite(self.min_effect)
                and 0 <= self.min_effect < 1):
            raise ValueError(f"min_effect must be a number in [0, 1), got {self.min_effect!r}")
        if self.tie_break not in TIE_BREAKS:
            raise ValueError(f"unknown tie_break {self.tie_break!r}; valid: {', '.join(TIE_BREAKS)}")
        if not isinstance(self.goal_in_data, bool):
            raise ValueError(f"goal_in_data must be True or False, got {self.goal_in_data!r}")

    @classmethod
    def from_kwargs(cls, options: Mapping[str, Any]) -> "RankOptions":
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise ValueError(f"unknown ranking option(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
        return cls(**options)


@dataclass(frozen=True)
class CandidateScore:
    """The scores of one controllable subgoal.

    ece / ece_se: ECE estimate and its Monte-Carlo standard error (``ece``: ECE({x}, {});
    ``hybrid``: ECE(subset, CS∖subset)); None where the rule did not estimate it (``random``,
    ``shortest-path``, or the goal not yet in the data).
    g, h, f: exactly the numbers the decision read, f = g + h. ``h_kind`` says which h:
    ``weighted path to the goal`` (shortest-path, ece, random, and hybrid when no subset has an
    effect and it falls back to shortest-path) or ``nodes on the paths from S to the goal``
    (hybrid ranking subsets; g is then g(S)). h = f = inf where there is no estimated path.
    subset: the subset the numbers are for (``hybrid``: the best subset containing the subgoal);
    score: what the rule ranked by first: ``ece``: ECE (None when undefined); ``shortest-path``:
    f; ``hybrid``: g(S) + h(S) (inf = not eligible), or f when it fell back to shortest-path;
    None for random.

    Decision (serialisation): :meth:`to_dict` writes every infinite or missing number as
    JSON null (never the string "inf"), and ``has_path`` (h finite) says which null means
    "no estimated path".
    """

    subgoal: int
    ece: float | None
    ece_se: float | None
    g: float | None
    h: float
    subset: tuple[int, ...]
    score: float | None
    f: float | None = None
    h_kind: str = H_WEIGHTED_PATH

    def to_dict(self, names: Sequence[str] | None = None) -> dict:
        """JSON-able; with ``names``, subgoals are names; non-finite numbers become None."""
        name = (lambda i: names[i]) if names is not None else (lambda i: int(i))
        return {"subgoal": name(self.subgoal), "ece": _finite(self.ece), "ece_se": _finite(self.ece_se),
                "g": _finite(self.g), "h": _finite(self.h), "f": _finite(self.f),
                "has_path": bool(math.isfinite(self.h)), "h_kind": self.h_kind,
                "subset": [name(i) for i in self.subset], "score": _finite(self.score)}


@dataclass(frozen=True)
class RankResult:
    rule: str
    chosen: int
    candidates: list[CandidateScore]
    tie_break: str
    plan: list[int]
    notes: list[str] = field(default_factory=list)
    ece_defined: bool = True
    """False when the goal has never appeared in the data (ECE toward it undefined)."""

    def to_dict(self, names: Sequence[str] | None = None) -> dict:
        name = (lambda i: names[i]) if names is not None else (lambda i: int(i))
        return {"rule": self.rule, "chosen": name(self.chosen),
                "candidates": [c.to_dict(names) for c in self.candidates],
                "tie_break": self.tie_break, "plan": [name(i) for i in self.plan], "notes": list(self.notes),
                "ece_defined": self.ece_defined}


def _check_int(name: str, v: Any, lo: int, hi: int) -> None:
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not lo <= v <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)
