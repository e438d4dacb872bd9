"""Typed events of an HRC run: one per engine step (docs/method.md §3, one phase of Algorithm 1).

Every event carries the common counters (system probes in total and by phase, the
reference-style count, wall seconds since the run started). ``to_dict()`` is JSON-able:
it is the line written to ``events.jsonl`` and what the app renders.

``reference_probes`` counts like the published code: exploration + training steps,
leaving out the steps the policies took to reach the intervened subgoals while
sampling (and evaluation), so figures compare like for like with the published curves.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

PHASES = ("sampling", "exploration", "training", "evaluation")
"""Probe counters: sampling = reaching the interventions, exploration = the Δ random steps,
training = subgoal training attempts, evaluation = evaluation episodes of the final goal."""

FINISH_REASONS = ("goal controllable", "controllable set empty", "budget")


@dataclass
class Event:
    iteration: int
    probes: int
    probes_by_phase: dict[str, int]
    reference_probes: int
    wall: float
    kind: ClassVar[str] = "event"

    def to_dict(self) -> dict[str, Any]:
        d = {"kind": self.kind}
        d.update(asdict(self))
        return d


@dataclass
class InterventionChosen(Event):
    rule: str = ""
    candidates: list[dict] = field(default_factory=list)   # {subgoal, ece, ece_se, g, h, f, has_path, h_kind, subset, score}
    tie_break: str = ""
    chosen: str = ""
    plan: list[str] = field(default_factory=list)
    chosen_by: str = "rule"          # "rule" | "user" (HRCEngine.step(choice=...))
    rule_pick: str = ""              # what the rule chose (equals chosen unless the user overrode it)
    ece_defined: bool = True         # False: the goal has not appeared in the data yet (ECE undefined)
    goal_in_data: bool | None = None  # has the goal turned on in D (a fact of the data, whatever the rule ranks on)
    train_first: bool = False         # reachable_training "on-demand": chosen untrained, intervened on once controllable
    kind: ClassVar[str] = "InterventionChosen"


@dataclass
class InterventionSampled(Event):
    intervention_set: list[str] = field(default_factory=list)
    trajectories: int = 0
    transitions: int = 0            # kept this iteration (acted on an object)
    total_transitions: int = 0      # in D so far
    probes_spent: int = 0
    reach_probes: int = 0
    explore_probes: int = 0
    reached_all: int = 0            # trajectories that held every one of their targets before exploring
    replay: list[dict] = field(default_factory=list)
    reason: str = ""                # why IS was sampled again without a new member (else empty)
    goal_in_data: bool | None = None  # has the goal turned on in D, this sampling's rows included
    kind: ClassVar[str] = "InterventionSampled"


@dataclass
class GraphUpdated(Event):
    method: str = ""
    edges: list[list[str]] = field(default_factory=list)
    added: list[list[str]] = field(default_factory=list)
    removed: list[list[str]] = field(default_factory=list)
    edge_scores: dict[str, float] = field(default_factory=dict)
    shd_true: dict[str, int] = field(default_factory=dict)
    shd_discoverable: dict[str, int] = field(default_factory=dict)
    reachable: list[str] = field(default_factory=list)
    levels: dict[str, int] = field(default_factory=dict)
    fit_seconds: float = 0.0
    shd_marginalised: dict[str, int] = field(default_factory=dict)  # vs the truth with hidden subgoals marginalised out
    hidden: list[str] = field(default_factory=list)                 # subgoals hidden from the agent (world option hidden=)
    hidden_notes: list[str] = field(default_factory=list)           # what hidden subgoals cost (hrc.graphs.hidden)
    groups: list[list[str]] = field(default_factory=list)   # indistinguishable subgoals (identical in all of D)
    kind: ClassVar[str] = "GraphUpdated"


@dataclass
class SubgoalsTrained(Event):
    results: list[dict] = field(default_factory=list)  # {subgoal, attempts, success, probes, chunk_probes, accepted}
    controllable: list[str] = field(default_factory=list)
    round_attempts: int = 0
    kind: ClassVar[str] = "SubgoalsTrained"


@dataclass
class Evaluated(Event):
    goal: str = ""
    episodes: int = 0
    success: float = 0.0
    eval_probes: int = 0
    training_probes: int = 0
    note: str = ""
    kind: ClassVar[str] = "Evaluated"


@dataclass
class RecoveryStarted(Event):
    """Subgoals that kept failing training with their estimated parents: more data was collected
    holding ``held`` (IS ∪ CS) and discovery is refitted next (a GraphUpdated follows); they are re-queued.
    With no ``subgoals``, nothing was reachable and the sampling explored on from the held set.

    ``purpose`` says which sampling of the loop collected the data: "recovery" for the two above,
    "pregoal" for a factorial sampling before a blind choice (RankingConfig.blind_samplings: IS and a
    random half of CS per trajectory, nothing re-queued)."""
    purpose: str = "recovery"
    subgoals: list[str] = field(default_factory=list)
    failed_rounds: dict[str, int] = field(default_factory=dict)     # rounds each ended not controllable
    parents: dict[str, list[str]] = field(default_factory=dict)     # the estimated parents they failed with
    held: list[str] = field(default_factory=list)                   # subgoals the recovery trajectories achieved
    trajectories: int = 0
    transitions: int = 0
    probes_spent: int = 0
    reach_probes: int = 0
    explore_probes: int = 0
    goal_in_data: bool | None = None  # has the goal turned on in D, this sampling's rows included
    kind: ClassVar[str] = "RecoveryStarted"


@dataclass
class Finished(Event):
    reason: str = ""
    kind: ClassVar[str] = "Finished"


EVENT_TYPES = {cls.kind: cls for cls in (InterventionChosen, InterventionSampled, GraphUpdated, SubgoalsTrained,
                                         Evaluated, Finished, RecoveryStarted)}


def event_from_dict(d: dict) -> Event:
    """Rebuild a typed event from its dict (checkpoints, the app)."""
    d = dict(d)
    kind = d.pop("kind", None)
    if kind not in EVENT_TYPES:
        raise ValueError(f"unknown event kind {kind!r}; valid: {', '.join(EVENT_TYPES)}")
    return EVENT_TYPES[kind](**d)
