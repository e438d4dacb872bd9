"""The user choice override: preview_choice() and step(choice=...) (HRCEngine): the user can be the rule."""

import copy
import json

import pytest

from hrc.engine import HRCEngine, InterventionChosen
from tests.engine_fixtures import small, stream


def at_choice(engine: HRCEngine, n_choices: int = 0) -> HRCEngine:
    """Step until the engine is in the choose phase with at least two candidates, after n_choices choices."""
    done = 0
    while not engine.finished:
        engine.run("iteration")
        if engine.state.phase == "choose":
            if done >= n_choices and len(engine.state.controllable) >= 2:
                return engine
            engine.step()
            done += 1
    raise AssertionError("the run ended before a choice with two candidates")


def rng_state(engine):
    return json.dumps(engine.rng.bit_generator.state, sort_keys=True)


def test_preview_changes_nothing_and_predicts_the_step():
    eng = at_choice(HRCEngine(small(discovery="ssd")))
    before_state, before_rng, n_events = copy.deepcopy(eng.state), rng_state(eng), len(eng.events)
    preview = eng.preview_choice()
    json.dumps(preview)                                   # JSON-able as is
    # nothing moved: the whole EngineState (the hybrid plan included), the generator, the event log
    assert eng.state == before_state and rng_state(eng) == before_rng
    assert len(eng.events) == n_events
    assert preview["valid_choices"] == [eng.names[i] for i in eng.state.controllable]
    assert {c["subgoal"] for c in preview["candidates"]} == set(preview["valid_choices"])
    assert set(preview["base_rules"]) == {"random", "ece", "shortest-path", "hybrid"}
    assert all(v in preview["valid_choices"] for v in preview["base_rules"].values())
    # the preview is the decision the step then takes (same generator state, same model)
    ev = eng.step()
    assert isinstance(ev, InterventionChosen)
    assert ev.chosen == ev.rule_pick == preview["rule_pick"] and ev.chosen_by == "rule"
    assert ev.tie_break == preview["tie_break"] and ev.candidates == preview["candidates"]


def test_user_choice_overrides_with_the_same_randomness_and_is_recorded():
    a = at_choice(HRCEngine(small(discovery="ssd")))
    b = at_choice(HRCEngine(small(discovery="ssd")))
    rule_pick = a.preview_choice()["rule_pick"]
    other = next(n for n in a.preview_choice()["valid_choices"] if n != rule_pick)
    ev_a = a.step()
    ev_b = b.step(choice=other)
    assert ev_b.chosen == other and ev_b.chosen_by == "user" and ev_b.rule_pick == rule_pick
    assert ev_b.candidates == ev_a.candidates          # the rule was still evaluated, identically
    assert rng_state(a) == rng_state(b)                # ... with the same consumption of the generator
    assert b.state.intervened[-1] == b.names.index(other) and b.names.index(other) not in b.state.controllable
    assert b.state.plan == []                                # deviating from the rule drops its plan


def test_a_run_is_a_function_of_seed_and_choices_and_resumes_exactly(tmp_path):
    def play(engine, stop_after=None):
        made = 0
        while not engine.finished:
            if engine.state.phase == "choose":
                preview = engine.preview_choice()
                others = [n for n in preview["valid_choices"] if n != preview["rule_pick"]]
                engine.step(choice=(others or preview["valid_choices"])[0])   # disagree with the rule
                made += 1
                if stop_after is not None and made == stop_after:
                    return engine
            else:
                engine.step()
        return engine

    one, two = play(HRCEngine(small(discovery="ssd"))), play(HRCEngine(small(discovery="ssd")))
    assert stream(one.events) == stream(two.events)
    assert any(e.chosen_by == "user" and e.chosen != e.rule_pick for e in one.events
               if isinstance(e, InterventionChosen))   # the override really changed something
    part = play(HRCEngine(small(discovery="ssd")), stop_after=2)
    part.save(tmp_path / "ck")
    resumed = HRCEngine.load(tmp_path / "ck")
    assert resumed.state == part.state   # the whole EngineState, the hybrid plan included
    assert stream(play(resumed).events) == stream(one.events)


def test_bad_choices_are_refused_with_one_line_and_nothing_changes():
    eng = at_choice(HRCEngine(small(discovery="ssd")))
    before, before_rng = copy.deepcopy(eng.state), rng_state(eng)
    outside = next(n for i, n in enumerate(eng.names) if i not in eng.state.controllable)
    valid = ", ".join(eng.names[i] for i in eng.state.controllable)
    for bad, words in (("nope", "not a subgoal name or index"), (outside, "not in the controllable set"),
                       (10_000, "not a subgoal name or index"), (True, "not a subgoal name or index")):
        with pytest.raises(ValueError, match=words) as err:
            eng.step(choice=bad)
        assert valid in str(err.value) and "\n" not in str(err.value)
    assert eng.state == before and rng_state(eng) == before_rng
    eng.step()                                         # choose
    with pytest.raises(ValueError, match="only be given when the engine is choosing"):
        eng.step(choice=eng.names[eng.state.controllable[0]] if eng.state.controllable else "x0")
    with pytest.raises(ValueError, match="needs the engine in the choose phase"):
        eng.preview_choice()


def test_choice_by_index_and_the_plan_kept_only_when_the_user_agrees():
    eng = at_choice(HRCEngine(small(discovery="ssd")))
    first, second = eng.state.controllable[0], eng.state.controllable[1]
    eng.state.plan = [first, second]                         # as if a hybrid rule had chosen {first, second}
    preview = eng.preview_choice()
    assert preview["following_plan"] and preview["rule_pick"] == eng.names[first]
    assert preview["candidates"]                       # scored for the user even while a plan is followed
    ev = eng.step(choice=first)                        # agreeing with the plan keeps the rest of it
    assert ev.chosen_by == "user" and ev.rule_pick == ev.chosen == eng.names[first]
    assert eng.state.plan == [second]


def test_recorded_h_and_f_are_the_ones_the_decision_used():
    eng = HRCEngine(small(discovery="ssd"))
    events = [e for e in eng.run("end") if isinstance(e, InterventionChosen)]
    assert events
    for ev in events:
        for c in ev.candidates:
            # infinite h (no estimated path) is null and says so; f = g + h exactly otherwise
            assert (c["h"] is None) == (not c["has_path"])
            assert c["f"] == (None if c["h"] is None else c["g"] + c["h"])
            if "no estimated path from any candidate" in ev.tie_break:
                assert c["h"] is None and c["h_kind"] == "weighted path to the goal"
