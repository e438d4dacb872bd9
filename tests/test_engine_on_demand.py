"""HRCConfig.reachable_training "on-demand": a reachable subgoal is trained only once the rule chooses it
(then intervened on as soon as it is controllable); the final goal trains as soon as it is reachable."""

import pytest

from hrc.engine import HRCConfig, HRCEngine
from tests.engine_fixtures import assert_resume_is_exact, small_wide


def small(**kw) -> HRCConfig:
    return small_wide(**{"budget": 80_000, "reachable_training": "on-demand", **kw})


def trained_subgoals(events) -> list[str]:
    return [r["subgoal"] for e in events if e.kind == "SubgoalsTrained" for r in e.results if r["attempts"]]


def test_only_chosen_subgoals_and_the_goal_are_trained():
    eng = HRCEngine(small())
    events = eng.run()
    chosen = [e.chosen for e in events if e.kind == "InterventionChosen"]
    goal = eng.names[eng.goal]
    assert set(trained_subgoals(events)) <= set(chosen) | {goal}
    # every chosen subgoal was untrained when chosen (nothing is trained before a choice asks for it)
    assert all(e.train_first for e in events if e.kind == "InterventionChosen")
    # and each is intervened on, in the order chosen, once it is controllable
    assert [eng.names[i] for i in eng.state.intervened] == [c for c in chosen if eng.names.index(c) in
                                                            eng.state.intervened]


def test_training_every_reachable_subgoal_trains_what_was_never_chosen():
    eng = HRCEngine(small(reachable_training="all"))
    events = eng.run()
    chosen = {e.chosen for e in events if e.kind == "InterventionChosen"}
    assert set(trained_subgoals(events)) - chosen - {eng.names[eng.goal]}   # Algorithm 1: all of R, chosen or not
    assert not any(e.train_first for e in events if e.kind == "InterventionChosen")


def test_a_chosen_subgoal_waits_for_its_training_before_the_intervention():
    eng = HRCEngine(small())
    ev = eng.run(until="intervention")[-1]
    x = eng.names.index(ev.chosen)
    assert ev.train_first and eng.state.demanded == [x] and x not in eng.state.intervened
    assert eng.state.phase == "train"
    while x not in eng.state.intervened and not eng.finished:
        eng.step()
    assert x in eng.state.intervened and eng.state.demanded == []


def test_deferred_subgoals_are_valid_user_choices_and_survive_a_checkpoint(tmp_path):
    eng = HRCEngine(small())
    while eng.state.phase != "choose":
        eng.step()
    assert eng.state.deferred and not eng.state.controllable     # the roots wait, untrained
    preview = eng.preview_choice()
    assert set(preview["valid_choices"]) == {eng.names[i] for i in eng.state.deferred}
    pick = eng.state.deferred[-1]
    ev = eng.step(choice=pick)
    assert ev.chosen == eng.names[pick] and ev.chosen_by == "user" and eng.state.demanded == [pick]
    back = HRCEngine.load(eng.save(tmp_path / "ck"))
    assert back.state.deferred == eng.state.deferred and back.state.demanded == [pick]


def test_on_demand_resumes_exactly(tmp_path):
    assert_resume_is_exact(small(budget=40_000), tmp_path)


def test_the_option_is_validated():
    with pytest.raises(ValueError, match="reachable_training"):
        small(reachable_training="lazy").validate()
