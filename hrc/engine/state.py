"""EngineState: the loop state of one HRC run (Algorithm 1 of docs/method.md §3), typed and serialised once.

Everything the loop decides from, beyond the configuration, the world and the learner, lives in
one :class:`EngineState` (``HRCEngine.state``): IS and CS, the hierarchy H, the reachable
set R being trained and its training records, the probe counters, the recovery bookkeeping. A checkpoint
is this dataclass as JSON (:meth:`EngineState.to_json`, :meth:`EngineState.from_json`) plus the
tensors: the intervention data D, the networks and their replay buffers (see
:mod:`hrc.engine.checkpoint`).

Subgoals are indices into the world's subgoal names throughout. Adding state: add one field
with :func:`state_field`, saying how it is written to JSON and how it is read and checked back;
a field added after checkpoints exist passes ``legacy=True`` (an older checkpoint without it
resumes with the default, which must be the behaviour the engine had before the field existed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Callable

from hrc.engine.candidate_stats import CandidateStats
from hrc.engine.events import PHASES as PROBE_PHASES

ENGINE_PHASES = ("choose", "sample", "recover", "discover", "train", "evaluate", "finish", "done")
"""The phases of the loop; ``done`` after the Finished event."""


# =========================================================================== checked reading
def fail(name: str, problem: str) -> None:
    raise ValueError(f"{name} {problem}")


def check_int(v: Any, name: str, lo: int | None = 0, hi: int | None = None) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        fail(name, f"must be an integer, got {v!r}")
    if lo is not None and v < lo:
        fail(name, f"must be ≥ {lo}, got {v}")
    if hi is not None and v >= hi:
        fail(name, f"must be < {hi}, got {v}")
    return int(v)


def check_float(v: Any, name: str, lo: float | None = None, hi: float | None = None) -> float:
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        fail(name, f"must be a finite number, got {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        fail(name, f"must lie in [{lo}, {hi}], got {v}")
    return float(v)


def check_list(v: Any, name: str) -> list:
    if not isinstance(v, list):
        fail(name, f"must be a list, got {type(v).__name__}")
    return v


def check_dict(v: Any, name: str) -> dict:
    if not isinstance(v, dict):
        fail(name, f"must be an object, got {type(v).__name__}")
    return v


@dataclass(frozen=True)
class World:
    """What a field's reader checks values against: the subgoals of the run's world."""

    n: int
    names: tuple[str, ...]


def _index(v: Any, w: World, name: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < w.n:
        fail(name, f"holds {v!r}, which is not a subgoal index of this world (0..{w.n - 1})")
    return int(v)


def _key(k: str, w: World, name: str) -> int:
    if not isinstance(k, str) or not k.isdigit():
        fail(name, f"has key {k!r}, which is not a subgoal index")
    return _index(int(k), w, name)


def _indices(v: Any, w: World, name: str) -> list[int]:
    out = [_index(i, w, name) for i in check_list(v, name)]
    if len(set(out)) != len(out):
        fail(name, f"lists a subgoal twice: {out}")
    return out


# =========================================================================== codecs, by kind of value
@dataclass(frozen=True)
class Codec:
    """How one field is written to JSON (``dump``) and read and checked back (``load``, raising
    ValueError that names the problem); ``legacy``: may be absent (older checkpoints)."""

    dump: Callable[[Any], Any]
    load: Callable[[Any, World, str], Any]
    legacy: bool = False


def state_field(default: Callable[[], Any], dump: Callable[[Any], Any],
                load: Callable[[Any, World, str], Any], legacy: bool = False):
    """A dataclass field of EngineState with its JSON codec."""
    return field(default_factory=default, metadata={"codec": Codec(dump, load, legacy)})


def _same(v):
    return v


def _nonneg_int(v, w, name):
    return check_int(v, name)


def _subgoals(v, w, name):
    return _indices(v, w, name)


def _dump_keyed(d: dict) -> dict:
    return {str(k): v for k, v in d.items()}


def _dump_parents(d: dict) -> dict:
    return {str(k): list(v) for k, v in d.items()}


def _parents_map(v, w, name) -> dict[int, tuple[int, ...]]:
    return {_key(k, w, name): tuple(_indices(ps, w, f"{name}[{k}]")) for k, ps in check_dict(v, name).items()}


def _parents_lists(v, w, name) -> dict[int, list[int]]:
    return {i: list(ps) for i, ps in _parents_map(v, w, name).items()}


def _counts_per_subgoal(v, w, name) -> dict[int, int]:
    return {_key(k, w, name): check_int(x, f"{name}[{k}]") for k, x in check_dict(v, name).items()}


def _step_limits(v, w, name) -> dict[int, int]:
    return {_key(k, w, name): check_int(x, f"{name}[{k}]", 1) for k, x in check_dict(v, name).items()}


def _costs(v, w, name) -> dict[int, float]:
    return {_key(k, w, name): check_float(x, f"{name}[{k}]") for k, x in check_dict(v, name).items()}


def _dump_per_held_set(d: dict) -> list:
    return [[list(k), v] for k, v in d.items()]


def _per_held_set(v, w, name) -> dict[tuple[int, ...], int]:
    """A count per held set, stored as [[held indices], count], ... (held sets are not JSON keys)."""
    out = {}
    for item in check_list(v, name):
        if not isinstance(item, list) or len(item) != 2:
            fail(name, f"holds {item!r}, expected [held subgoal indices, rounds]")
        out[tuple(_indices(item[0], w, name))] = check_int(item[1], f"{name} rounds")
    return out


def _phase(v, w, name) -> str:
    if v not in ENGINE_PHASES:
        fail(name, f"{v!r} is not one of {', '.join(ENGINE_PHASES)}")
    return v


def _bool(v, w, name) -> bool:
    if not isinstance(v, bool):
        fail(name, f"must be true or false, got {v!r}")
    return v


def _ratio(v, w, name) -> float:
    return check_float(v, name, 0, 1)


def _nonneg_float(v, w, name) -> float:
    return check_float(v, name, 0)


def _reason(v, w, name) -> str | None:
    if v is not None and not isinstance(v, str):
        fail(name, f"must be a string or null, got {v!r}")
    return v


def _probes(v, w, name) -> dict[str, int]:
    d = check_dict(v, name)
    if sorted(d) != sorted(PROBE_PHASES):
        fail(name, f"must have exactly the counters {', '.join(PROBE_PHASES)}, got {sorted(d)}")
    return {k: check_int(d[k], f"{name}.{k}") for k in PROBE_PHASES}


def _edges(v, w, name) -> list[tuple[str, str]]:
    known = set(w.names) | {"A"}
    out = []
    for e in check_list(v, name):
        if not isinstance(e, list) or len(e) != 2 or not all(isinstance(x, str) and x in known for x in e):
            fail(name, f"holds {e!r}, which is not a pair of this world's node names")
        out.append((e[0], e[1]))
    return out


def _names(v, w, name) -> list[str]:
    out = check_list(v, name)
    bad = [x for x in out if x not in w.names]
    if bad:
        fail(name, f"names {bad[:3]}, not subgoals of this world")
    return list(out)


def _stats(v, w, name) -> dict[int, CandidateStats]:
    """Per subgoal its CandidateStats; the round fields may be absent (checkpoints before rounds)."""
    known = {f.name for f in fields(CandidateStats)}
    out = {}
    for k, st in check_dict(v, name).items():
        i, where = _key(k, w, name), f"{name}[{k}]"
        st = check_dict(st, where)
        unknown = sorted(set(st) - known)
        if unknown:
            fail(where, f"has unknown fields {', '.join(unknown)}")
        rec = CandidateStats(window=[bool(check_int(int(x) if isinstance(x, bool) else x, f"{where}.window", 0, 2))
                                     for x in check_list(st.get("window"), f"{where}.window")])
        for c in ("attempts", "probes", "round_attempts", "round_probes"):
            if c in st or c in ("attempts", "probes"):
                setattr(rec, c, check_int(st.get(c), f"{where}.{c}"))
        if "round_start_ratio" in st:
            rec.round_start_ratio = check_float(st["round_start_ratio"], f"{where}.round_start_ratio", 0, 1)
        out[i] = rec
    return out


def _no_probes() -> dict[str, int]:
    return {k: 0 for k in PROBE_PHASES}


# =========================================================================== the state
@dataclass
class EngineState:
    """The loop state of one run; see the module docstring. Subgoals are indices."""

    phase: str = state_field(lambda: "sample", _same, _phase)
    """The next phase ``HRCEngine.step`` runs (iteration 0 samples with IS empty)."""
    iteration: int = state_field(int, _same, _nonneg_int)
    intervened: list[int] = state_field(list, list, _subgoals)
    """IS, in the order chosen."""
    controllable: list[int] = state_field(list, list, _subgoals)
    """CS: controllable subgoals not yet intervened on, in the order they were accepted."""
    hierarchy: dict[int, tuple[int, ...]] = state_field(dict, _dump_parents, _parents_map)
    """H: subgoal -> its hierarchy parents (levels derive from it)."""
    reachable: list[int] = state_field(list, list, _subgoals)
    """R: the reachable subgoals being trained this round (the round's candidates)."""
    set_aside: dict[int, tuple[int, ...]] = state_field(dict, _dump_parents, _parents_map)
    """Failed candidates and the parents they failed with (they wait for the estimate to change)."""
    stats: dict[int, CandidateStats] = state_field(dict, lambda d: {str(k): v.to_dict() for k, v in d.items()}, _stats)
    """Per subgoal its training record."""
    g_costs: dict[int, float] = state_field(dict, _dump_keyed, _costs)
    """g(x) of docs/method.md §5: the accumulated cost when x joined CS."""
    cum_cost: float = state_field(float, _same, _nonneg_float)
    plan: list[int] = state_field(list, list, _subgoals)
    """Hybrid: the remaining members of the chosen subset, followed one per iteration."""
    deferred: list[int] = state_field(list, list, _subgoals, legacy=True)
    """HRCConfig.reachable_training "on-demand": reachable subgoals not trained until the rule chooses one."""
    demanded: list[int] = state_field(list, list, _subgoals, legacy=True)
    """A deferred subgoal the rule chose: trained now, intervened on once controllable."""
    probes: dict[str, int] = state_field(_no_probes, dict, _probes)
    """System probes by phase (sampling, exploration, training, evaluation)."""
    round_attempts: int = state_field(int, _same, _nonneg_int)
    stall_rounds: int = state_field(int, _same, _nonneg_int)
    goal_extra_used: int = state_field(int, _same, _nonneg_int)
    """Attempts the goal trained after it joined CS (HRCConfig.goal_extra_attempts)."""
    success: float = state_field(float, _same, _ratio)
    """The final goal's latest evaluated success ratio."""
    finish_reason: str | None = state_field(lambda: None, _same, _reason)
    edges: list[tuple[str, str]] = state_field(list, lambda es: [list(e) for e in es], _edges)
    """The latest estimated edges, by name."""
    trained_order: list[str] = state_field(list, list, _names)
    # recovery (RecoveryConfig.rounds); absent in checkpoints written before recovery existed
    failed_rounds: dict[int, int] = state_field(dict, _dump_keyed, _counts_per_subgoal, legacy=True)
    """Rounds a candidate ended not controllable with its current estimated parents."""
    recovered_with: dict[int, list[int]] = state_field(dict, _dump_parents, _parents_lists, legacy=True)
    """The held set of a candidate's last recovery."""
    recovery_queue: list[int] = state_field(list, list, _subgoals, legacy=True)
    """Candidates whose recovery sampling is next."""
    recovery_held: list[int] = state_field(list, list, _subgoals, legacy=True)
    """CS members held by recovery data (they count as intervened in D)."""
    empty_recoveries: dict[tuple[int, ...], int] = state_field(dict, _dump_per_held_set, _per_held_set, legacy=True)
    """Recoveries with nothing reachable, per held set."""
    memory_shown: bool = state_field(lambda: False, _same, _bool, legacy=True)
    """RecoveryConfig.episode_memory "on-failure": the episode memory is shown to the policies from now on."""
    step_limits: dict[int, int] = state_field(dict, _dump_keyed, _step_limits, legacy=True)
    """Subgoals whose primitive step limit grew (RecoveryConfig.step_limit_growths): subgoal -> steps."""
    blind_samplings: dict[tuple[int, ...], int] = state_field(dict, _dump_per_held_set, _per_held_set, legacy=True)
    """RankingConfig.blind_samplings: factorial samplings made before a blind choice, per held set."""
    blind_sampling_due: bool = state_field(lambda: False, _same, _bool, legacy=True)
    """The next "recover" phase is a blind-phase factorial sampling, not a recovery."""

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict:
        return {f.name: f.metadata["codec"].dump(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_json(cls, data: dict, world: World) -> "EngineState":
        """Read and check a state written by :meth:`to_json`; ValueError (KeyError for a missing
        required field) naming the problem."""
        data = check_dict(data, "state")
        values = {}
        for f in fields(cls):
            codec: Codec = f.metadata["codec"]
            if f.name not in data:
                if not codec.legacy:
                    raise KeyError(f.name)
                continue   # the default: the behaviour before the field existed
            values[f.name] = codec.load(data[f.name], world, f.name)
        state = cls(**values)
        state.check()
        return state

    def check(self) -> None:
        """Relations between fields that each field's reader cannot see alone."""
        both = set(self.intervened) & set(self.controllable)
        if both:
            raise ValueError(f"subgoals {sorted(both)} are both intervened on and controllable")
        seen: dict[int, int] = {}  # 1 = on the stack, 2 = done: a hierarchy must be acyclic (levels recurse)

        def visit(i: int) -> None:
            if seen.get(i) == 2:
                return
            if seen.get(i) == 1:
                raise ValueError(f"hierarchy has a cycle through subgoal {i}")
            seen[i] = 1
            for p in self.hierarchy.get(i, ()):
                visit(p)
            seen[i] = 2

        for i in list(self.hierarchy):
            visit(i)

    # ------------------------------------------------------------------ derived
    @property
    def training_probes(self) -> int:
        """Probes that count toward the budget and the learning curve's x-axis (evaluation excluded)."""
        p = self.probes
        return p["sampling"] + p["exploration"] + p["training"]

    @property
    def total_probes(self) -> int:
        return sum(self.probes.values())

    def level(self, i: int) -> int:
        """Hierarchy level (docs/method.md §2): 0 without parents, else 1 + the max level of the parents; -1 outside H."""
        if i not in self.hierarchy:
            return -1
        ps = self.hierarchy[i]
        return 0 if not ps else 1 + max(self.level(p) for p in ps)

    def held_set(self) -> list[int]:
        """IS ∪ CS in level order: what intervention sampling can hold."""
        return sorted(set(self.intervened) | set(self.controllable), key=lambda i: (self.level(i), i))
