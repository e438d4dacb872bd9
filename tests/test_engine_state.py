"""EngineState: the loop state's one home and its JSON codec, every field typed."""

import json
from dataclasses import fields

import pytest

from hrc.engine import CandidateStats, EngineState
from hrc.engine.state import World

WORLD = World(4, ("a", "b", "c", "d"))


def busy_state() -> EngineState:
    """A state with every kind of value set away from its default."""
    return EngineState(
        phase="train", iteration=3, intervened=[0, 1], controllable=[2], hierarchy={0: (), 1: (0,), 2: (0, 1)},
        reachable=[3], set_aside={3: (2,)}, stats={3: CandidateStats(window=[True, False], attempts=2, probes=40,
                                                                      round_attempts=2, round_probes=40,
                                                                      round_start_ratio=0.25)},
        g_costs={0: 1.0, 1: 2.0, 2: 5.0}, cum_cost=5.0, plan=[2], probes={"sampling": 10, "exploration": 20,
                                                                         "training": 30, "evaluation": 5},
        round_attempts=7, stall_rounds=1, goal_extra_used=0, success=0.5, finish_reason=None,
        edges=[("A", "a"), ("a", "b")], trained_order=["a", "b", "c"], failed_rounds={3: 2},
        recovered_with={3: [0, 1, 2]}, recovery_queue=[3], recovery_held=[2], empty_recoveries={(0, 1): 1},
        step_limits={3: 30}, deferred=[3], demanded=[1], memory_shown=True,
        blind_samplings={(0, 1, 2): 1}, blind_sampling_due=True)


def test_every_field_round_trips_through_json():
    state = busy_state()
    assert all(getattr(state, f.name) != getattr(EngineState(), f.name) for f in fields(EngineState)
               if f.name not in ("goal_extra_used", "finish_reason")), "busy_state must move every field"
    back = EngineState.from_json(json.loads(json.dumps(state.to_json())), WORLD)
    assert back == state
    assert back.training_probes == 60 and back.total_probes == 65
    assert back.level(2) == 2 and back.level(3) == -1 and back.held_set() == [0, 1, 2]


def test_a_field_added_later_takes_its_default_and_a_core_field_is_required():
    data = busy_state().to_json()
    legacy = {f.name for f in fields(EngineState) if f.metadata["codec"].legacy}
    assert {"failed_rounds", "memory_shown", "step_limits"} <= legacy
    old = {k: v for k, v in data.items() if k not in legacy}       # a checkpoint without the recovery fields
    back = EngineState.from_json(old, WORLD)
    assert back.failed_rounds == {} and back.memory_shown is False and back.intervened == [0, 1]
    with pytest.raises(KeyError, match="controllable"):
        EngineState.from_json({k: v for k, v in data.items() if k != "controllable"}, WORLD)


@pytest.mark.parametrize("key, value, words", [
    ("intervened", [0, 9], "not a subgoal index of this world"),
    ("controllable", [0], "both intervened on and controllable"),
    ("hierarchy", {"0": [1], "1": [0]}, "cycle"),
    ("phase", "dream", "not one of"),
    ("success", 1.5, "must lie in"),
    ("stats", {"3": {"window": [1], "attempts": 1, "probes": 1, "colour": 2}}, "unknown fields colour"),
    ("edges", [["a", "zz"]], "not a pair of this world's node names"),
    ("empty_recoveries", [[[0], 1, 2]], "expected \\[held subgoal indices, rounds\\]"),
    ("step_limits", {"3": 0}, "must be ≥ 1"),
])
def test_bad_values_are_refused_naming_the_field(key, value, words):
    data = busy_state().to_json()
    data[key] = value
    with pytest.raises(ValueError, match=words) as err:
        EngineState.from_json(data, WORLD)
    assert "\n" not in str(err.value)
