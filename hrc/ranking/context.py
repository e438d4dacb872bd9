"""The state one call of :func:`hrc.ranking.rules.rank` shares with the rule it runs: the resolved inputs,
the tie-break chains every rule ends in, and the sentence that says how a choice was made."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from hrc.graphs import SubgoalGraph
from hrc.ranking.ece import draw_uniforms, estimate_effects
from hrc.ranking.result import RankOptions
from hrc.ranking.ties import Criterion


@dataclass
class RankContext:
    rule: str
    graph: SubgoalGraph
    model: Any
    goal: int
    cs: list[int]
    intervened: frozenset[int]
    g: dict[int, float] | None
    rng: np.random.Generator
    opts: RankOptions
    accepted: dict[int, int]          # subgoal -> position in the acceptance order

    def name(self, i: int) -> str:
        return self.graph.names[i]

    def set_name(self, s: Sequence[int]) -> str:
        return self.name(s[0]) if len(s) == 1 else "{" + ", ".join(self.name(i) for i in s) + "}"

    def effects(self, treatments):
        return estimate_effects(self.model, self.goal, self.intervened, treatments, self.opts.n_rollouts,
                                self.opts.horizon, self.rng, self.opts.max_batch_elements)

    def shortest_path_chain(self, h: Mapping[int, float]) -> list[Criterion]:
        """Lowest f, then the tie-break's tail (``lowest-g``: lowest g; ``first-accepted``: first accepted)."""
        return [Criterion("lowest f = g + h", lambda x: self.g[x] + h[x],
                          when_all_infinite="no estimated path from any candidate to the goal")] + self.tail()

    def fallback_chain(self, h: Mapping[int, float]) -> list[Criterion]:
        """When the rule's own score cannot decide: ``lowest-g``: f → g; ``first-accepted``: first accepted."""
        if self.opts.tie_break == "first-accepted":
            return self.tail()
        return self.shortest_path_chain(h)

    def tail(self) -> list[Criterion]:
        if self.opts.tie_break == "first-accepted":
            return [Criterion("first accepted", lambda x: self.accepted[x])]
        return [Criterion("lowest g", lambda x: self.g[x])]

    def skip_rollouts(self) -> bool:
        """ECE undefined (goal not in the data): draw the rollouts' uniforms anyway and estimate nothing."""
        if self.opts.goal_in_data:
            return False
        # drawn and discarded: a ranking consumes the same randomness whatever the data holds
        draw_uniforms(self.rng, self.opts.horizon, self.opts.n_rollouts, self.graph.n)
        return True


def fallback_name(ctx: RankContext) -> str:
    return "the first accepted candidate" if ctx.opts.tie_break == "first-accepted" else "shortest-path"


def sentence(prefix: str, steps: list[str], chosen: str) -> str:
    if not steps:
        return f"{prefix}: a unique best candidate, no tie to break → chose {chosen}"
    return f"{prefix}: " + ", then ".join(steps) + f" → chose {chosen}"
