"""What HRC knew at a given moment, rebuilt from event dicts alone.

The engine emits events (``event.to_dict()``; keys listed in the package contract) and writes the
same dicts to ``events.jsonl``. Folding the first k+1 of them gives the state the page shows at
event k, so a live run, a recorded run and "the page as it was then" are one code path.

Decision: the controllable set shown is ``SubgoalsTrained.controllable`` minus the intervention set
(CS in Algorithm 1 holds the trained subgoals not yet intervened on), whether the engine lists all
controllable subgoals or CS only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

from hrc.engine.events import (PHASES, Evaluated, Finished, GraphUpdated, InterventionChosen,  # noqa: F401
                               InterventionSampled, RecoveryStarted, SubgoalsTrained)
from hrc.engine.metrics import SUCCESS_THRESHOLD as SUCCESS_TARGET, first_crossing  # the one definition

ACTION = "A"

# The event kinds and probe phases are the engine's (one home: hrc.engine.events, no torch).
KIND_CHOSEN = InterventionChosen.kind
KIND_SAMPLED = InterventionSampled.kind
KIND_GRAPH = GraphUpdated.kind
KIND_TRAINED = SubgoalsTrained.kind
KIND_EVALUATED = Evaluated.kind
KIND_FINISHED = Finished.kind
KIND_RECOVERY = RecoveryStarted.kind


@dataclass
class Snapshot:
    """The state shown on the Explore page at one event (``index``; -1 before any event)."""

    index: int = -1
    n_events: int = 0
    iteration: int = 0
    probes: int = 0
    probes_by_phase: dict[str, int] = field(default_factory=lambda: {p: 0 for p in PHASES})
    reference_probes: int | None = None
    intervened: list[str] = field(default_factory=list)
    controllable: list[str] = field(default_factory=list)
    reachable: list[str] = field(default_factory=list)
    levels: dict[str, int] = field(default_factory=dict)
    edges: list[tuple[str, str]] = field(default_factory=list)
    edge_scores: dict[str, float] = field(default_factory=dict)
    shd_true: dict[str, Any] | None = None
    shd_discoverable: dict[str, Any] | None = None
    last_choice: dict | None = None
    last_ranked_choice: dict | None = None
    """The latest choice that ranked its candidates (a choice following a hybrid plan ranks nothing)."""
    last_sampling: dict | None = None
    last_training: dict | None = None
    last_eval: dict | None = None
    finished: dict | None = None
    event: dict | None = None

    @property
    def goal_success(self) -> float | None:
        return None if self.last_eval is None else float(self.last_eval.get("success", 0.0))

    def goal_status(self, goal: str | None) -> str:
        """One word for the status strip: reached / controllable / reachable / not yet."""
        if self.goal_success is not None and self.goal_success >= SUCCESS_TARGET:
            return "reached"
        if goal is not None and (goal in self.controllable or goal in self.intervened):
            return "controllable"
        if goal is not None and goal in self.reachable:
            return "reachable"
        return "not yet"


def _names(value: Any) -> list[str]:
    if not value:
        return []
    return [str(v) for v in value]


def build_snapshot(events: Sequence[dict], upto: int | None = None) -> Snapshot:
    """Fold events[0..upto] (inclusive; default: all) into a :class:`Snapshot`."""
    last = len(events) - 1 if upto is None else min(int(upto), len(events) - 1)
    snap = Snapshot(index=last, n_events=len(events))
    controllable_all: list[str] = []
    for ev in events[: last + 1]:
        kind = ev.get("kind")
        snap.iteration = int(ev.get("iteration", snap.iteration) or 0)
        snap.probes = int(ev.get("probes", snap.probes) or 0)
        phases = ev.get("probes_by_phase")
        if isinstance(phases, dict):
            snap.probes_by_phase = {p: int(phases.get(p, 0) or 0) for p in PHASES}
        if ev.get("reference_probes") is not None:
            snap.reference_probes = int(ev["reference_probes"])
        if kind == KIND_CHOSEN:
            snap.last_choice = ev
            if ev.get("candidates"):
                snap.last_ranked_choice = ev
            # Algorithm 1: IS = IS ∪ {x} the moment x is chosen (sampling with it comes next).
            chosen = ev.get("chosen")
            if chosen and chosen not in snap.intervened:
                snap.intervened = snap.intervened + [str(chosen)]
        elif kind == KIND_SAMPLED:
            snap.last_sampling = ev
            snap.intervened = _names(ev.get("intervention_set"))
        elif kind == KIND_GRAPH:
            snap.edges = [(str(s), str(t)) for s, t in ev.get("edges", [])]
            snap.edge_scores = dict(ev.get("edge_scores") or {})
            snap.shd_true = ev.get("shd_true")
            snap.shd_discoverable = ev.get("shd_discoverable")
            snap.reachable = _names(ev.get("reachable"))
            snap.levels = {str(k): int(v) for k, v in (ev.get("levels") or {}).items()}
        elif kind == KIND_TRAINED:
            snap.last_training = ev
            controllable_all = _names(ev.get("controllable"))
        elif kind == KIND_EVALUATED:
            snap.last_eval = ev
        elif kind == KIND_FINISHED:
            snap.finished = ev
    is_set = set(snap.intervened)
    snap.controllable = [c for c in controllable_all if c not in is_set]
    # Reachable = candidates being trained: not already intervened on or controllable.
    taken = is_set | set(snap.controllable)
    snap.reachable = [r for r in snap.reachable if r not in taken]
    snap.event = events[last] if last >= 0 else None
    return snap


# ------------------------------------------------------------------------- series for the curves
def goal_success_points(events: Iterable[dict]) -> list[tuple[int, float]]:
    """(system probes, goal success ratio) at every evaluation."""
    return [(int(e.get("probes", 0)), float(e.get("success", 0.0)))
            for e in events if e.get("kind") == KIND_EVALUATED]


def training_points(events: Iterable[dict]) -> list[dict]:
    """One row per subgoal training result: iteration, probes, subgoal, success, accepted."""
    rows = []
    for e in events:
        if e.get("kind") != KIND_TRAINED:
            continue
        for r in e.get("results", []) or []:
            rows.append({"iteration": int(e.get("iteration", 0)), "probes": int(e.get("probes", 0)),
                         "subgoal": str(r.get("subgoal")), "success": float(r.get("success", 0.0)),
                         "accepted": bool(r.get("accepted", False))})
    return rows


def phase_points(events: Iterable[dict]) -> list[dict]:
    """Cumulative probes by phase after every event (for a stacked area chart)."""
    rows = []
    for k, e in enumerate(events):
        phases = e.get("probes_by_phase")
        if not isinstance(phases, dict):
            continue
        row = {"event": k, "probes": int(e.get("probes", 0))}
        row.update({p: int(phases.get(p, 0) or 0) for p in PHASES})
        rows.append(row)
    return rows


def shd_points(events: Iterable[dict]) -> list[dict]:
    """SHD against the true and the discoverable-parent graph after every discovery step."""
    rows = []
    for e in events:
        if e.get("kind") != KIND_GRAPH:
            continue
        t, d = e.get("shd_true") or {}, e.get("shd_discoverable") or {}
        rows.append({"iteration": int(e.get("iteration", 0)), "probes": int(e.get("probes", 0)),
                     "shd_true": t.get("shd"), "shd_discoverable": d.get("shd"),
                     "missing": t.get("missing"), "extra": t.get("extra")})
    return rows


def probes_to_success(points: Sequence[tuple[int, float]], target: float = SUCCESS_TARGET) -> int | None:
    """First system-probe count at which the goal success ratio reaches ``target`` (None: never)."""
    hit = first_crossing(points, target)
    return None if hit is None else int(hit)


# ------------------------------------------------------------------------- the timeline's words
def _fmt_set(names: Sequence[str], limit: int = 4) -> str:
    names = list(names)
    if not names:
        return "∅"
    shown = ", ".join(names[:limit])
    return "{" + shown + (f", +{len(names) - limit}" if len(names) > limit else "") + "}"


def describe_event(ev: dict) -> str:
    """One short sentence for the timeline."""
    kind = ev.get("kind", "?")
    if kind == KIND_CHOSEN:
        if ev.get("chosen_by") == "user" and ev.get("rule_pick") not in (None, "", ev.get("chosen")):
            return f"you chose to intervene on {ev.get('chosen')} ({ev.get('rule', 'rule?')} would pick {ev['rule_pick']})"
        if ev.get("chosen_by") == "user":
            return f"you chose to intervene on {ev.get('chosen')} (as {ev.get('rule', 'rule?')} would)"
        return f"chose to intervene on {ev.get('chosen')} ({ev.get('rule', 'rule?')})"
    if kind == KIND_SAMPLED:
        iset = _names(ev.get("intervention_set"))
        what = f"do({', '.join(iset)})" if iset else "random actions only"
        return f"sampled {ev.get('trajectories', '?')} trajectories with {what}"
    if kind == KIND_GRAPH:
        added = [f"{s}→{t}" for s, t in ev.get("added", [])]
        shd = (ev.get("shd_true") or {}).get("shd")
        reach = _names(ev.get("reachable"))
        bits = [f"+{len(added)} edges" + (f" ({', '.join(added[:3])}{'…' if len(added) > 3 else ''})" if added else "")]
        if reach:
            bits.append(f"reachable {_fmt_set(reach)}")
        if shd is not None:
            bits.append(f"SHD {shd}")
        return "graph updated: " + " · ".join(bits)
    if kind == KIND_TRAINED:
        res = ev.get("results", []) or []
        ok = [r.get("subgoal") for r in res if r.get("accepted")]
        return f"trained {len(res)} subgoal(s); now controllable: {_fmt_set(ok) if ok else 'none new'}"
    if kind == KIND_EVALUATED:
        return f"evaluated goal {ev.get('goal')}: success {float(ev.get('success', 0)):.2f}"
    if kind == KIND_RECOVERY:
        stuck, n = _names(ev.get("subgoals")), ev.get("trajectories", "?")
        if ev.get("purpose") == "pregoal":
            return (f"before choosing: the goal has not appeared in the data yet; sampled {n} trajectories "
                    f"holding IS and a random half of CS, to look for it")
        if not stuck:
            return (f"nothing reachable: sampled {n} more trajectories holding {_fmt_set(_names(ev.get('held')))}, "
                    f"to refit discovery")
        return (f"recovery: {_fmt_set(stuck)} kept failing with their estimated parents; "
                f"sampled {n} more trajectories to refit discovery")
    if kind == KIND_FINISHED:
        return f"finished: {ev.get('reason')}"
    return str(kind)


KIND_ICONS = {KIND_CHOSEN: "➜", KIND_SAMPLED: "⚄", KIND_GRAPH: "⬡", KIND_TRAINED: "✚",
              KIND_EVALUATED: "◆", KIND_FINISHED: "⚑", KIND_RECOVERY: "↻"}
"""Plain symbols that DejaVu Sans draws: Debian's Chromium has no emoji font (emoji are empty boxes)."""
