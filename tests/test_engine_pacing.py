"""Pacing (each candidate its own attempts_per_iteration) and recovery (RecoveryConfig.rounds) of the engine loop."""

import json
import tempfile
from pathlib import Path

import pytest

from hrc.engine import HRCConfig, HRCEngine, InterventionChosen, SubgoalsTrained
from hrc.engine.config import RankingConfig, RecoveryConfig
from hrc.sampling.plans import targeted_plans
from tests.engine_fixtures import small_wide as small

TWINS = "recipes:hrc/data/hard/twin_products.json"


def four_roots(tmp_path) -> str:
    """A synthetic world with four roots and a goal over three of them."""
    nodes = [{"id": "A"}] + [{"id": f"r{i}", "type": "and"} for i in range(4)] + [{"id": "g", "type": "and"}]
    edges = [{"source": "A", "target": f"r{i}"} for i in range(4)] + [{"source": f"r{i}", "target": "g"} for i in range(3)]
    path = tmp_path / "four_roots.json"
    path.write_text(json.dumps({"directed": True, "graph": {"goal": "g"}, "nodes": nodes, "edges": edges}))
    return f"graph:{path}"


def forced_choices(events, budget) -> int:
    """Choices made while a reachable candidate was neither controllable nor done with its round budget."""
    forced, last = 0, None
    for ev in events:
        if isinstance(ev, SubgoalsTrained) and ev.results:
            last = ev
        if isinstance(ev, InterventionChosen) and last is not None:
            forced += any(not r["accepted"] and r["attempts"] < budget for r in last.results)
    return forced


def test_the_rule_chooses_only_after_every_candidate_had_its_round(tmp_path):
    # four roots share the first round, 60 attempts each: a budget shared by all would let the rule
    # run while roots are still training (once on this seed); with a budget per candidate, never
    env = four_roots(tmp_path)
    paced = HRCEngine(small(env=env))
    ev = paced.run(until="intervention")
    assert isinstance(ev[-1], InterventionChosen)
    assert forced_choices(ev, 60) == 0
    assert len(paced.state.controllable) + 1 >= 2   # more than one candidate when the first choice was made


def test_recovery_state_survives_a_checkpoint(tmp_path):
    eng = HRCEngine(small())
    eng.run(until="intervention")
    last = eng.n - 1  # any valid subgoal index: the checkpoint reader refuses indices outside the world
    eng.state.failed_rounds, eng.state.recovered_with = {last: 2}, {last: [0, 1]}
    eng.state.recovery_queue, eng.state.recovery_held = [last], [2]
    back = HRCEngine.load(eng.save(tmp_path / "ck"))
    assert (back.state.failed_rounds, back.state.recovered_with, back.state.recovery_queue, back.state.recovery_held) == \
        ({last: 2}, {last: [0, 1]}, [last], [2])


def twins(recovery_rounds: int) -> HRCEngine:
    # One action makes flour and bran together (identical columns). Without x-alone
    # trajectories (new_only_fraction = 0), bread = AND(flour, salt) is estimated with the
    # single parent bran: its salt parent is missed and bread never trains.
    return HRCEngine(HRCConfig(env=TWINS, discovery="ssd", rule="hybrid", seed=0, budget=250_000, num_envs=32,
                               samples_per_iteration=64, delta=50, attempts_per_iteration=200,
                               train_chunk_attempts=100, eval_episodes=32, ranking=RankingConfig(rollouts=32),
                               goal_extra_attempts=200, new_only_fraction=0.0,
                               recovery=RecoveryConfig(rounds=recovery_rounds)))


@pytest.mark.slow
def test_recovery_refits_a_subgoal_with_a_missing_parent():
    eng = twins(2)
    events = eng.run("end")
    rec = [e for e in events if e.kind == "RecoveryStarted" and e.purpose == "recovery"]   # not a blind-phase sampling
    assert rec and rec[0].subgoals == ["bread"]
    assert "salt" not in rec[0].parents["bread"]               # it failed with the wrong parents
    assert {"salt", "flour", "bran"} <= set(rec[0].held) and rec[0].transitions > 0
    after = next(e for e in events[events.index(rec[0]):] if e.kind == "GraphUpdated")
    assert ["salt", "bread"] in after.edges                   # the refit found the missing parent
    assert eng.state.finish_reason == "goal controllable"


@pytest.mark.slow
def test_resume_at_a_recovery_continues_exactly(tmp_path):
    # stop just before the recovery phase, checkpoint, and compare the next events of the
    # uninterrupted run with the resumed one (timings aside)
    eng = twins(2)
    while eng.state.phase != "recover":
        eng.step()
    back = HRCEngine.load(eng.save(tmp_path / "ck"))
    a = [eng.step().to_dict() for _ in range(4)]
    b = [back.step().to_dict() for _ in range(4)]
    for d in a + b:
        d.pop("wall"), d.pop("fit_seconds", None)
    assert a[0]["kind"] == "RecoveryStarted" and a == b


DISTRACTORS = "recipes:hrc/data/hard/distractors8.json"


def distractors(goal_first_rounds: int) -> HRCEngine:
    # eight roots, the goal (ingot = ore AND coal at the smelter) needs two of them; 150 attempts a
    # round let the roots learn but are too few for the goal, so its rounds end not controllable
    return HRCEngine(HRCConfig(env=DISTRACTORS, discovery="oracle", rule="oracle-hybrid", seed=0, budget=400_000,
                               num_envs=32, samples_per_iteration=32, delta=50, attempts_per_iteration=150,
                               train_chunk_attempts=75, eval_episodes=16, ranking=RankingConfig(rollouts=32),
                               recovery=RecoveryConfig(goal_first_rounds=goal_first_rounds)))


def choices_while_the_goal_trains(eng: HRCEngine, rounds: int, first_only: bool = False) -> list[str]:
    """Step until the goal has ended ``rounds`` training rounds not controllable (or the run ends, or,
    with ``first_only``, one such choice is made); return the choices made once the goal had ended at
    least one of them (it was reachable)."""
    chosen = []
    while not eng.finished and eng.state.failed_rounds.get(eng.goal, 0) < rounds and eng.goal not in eng.state.controllable:
        ev = eng.step()
        if isinstance(ev, InterventionChosen) and eng.state.failed_rounds.get(eng.goal, 0) > 0:
            chosen.append(ev.chosen)
            if first_only:
                break
    return chosen


@pytest.mark.slow
def test_the_reachable_goal_trains_before_any_further_choice():
    # Without goal-first the rule chooses again as soon as the goal's round ends, and with the goal's
    # parents all in IS, every candidate left is off the goal's ancestry (the oracle's 14 choices off
    # the ancestry on this world). With it, no choice is made for recovery.goal_first_rounds rounds.
    ancestry = {"ore", "coal"}
    eager = distractors(0)
    chosen = choices_while_the_goal_trains(eager, 3, first_only=True)
    assert chosen and not set(chosen) & ancestry, chosen       # its parents are held: the choice is off the way
    first = distractors(3)
    assert choices_while_the_goal_trains(first, 2) == []
    # no choice until the goal ended two rounds not controllable, or learned before that
    assert first.state.failed_rounds[first.goal] == 2 or first.goal in first.state.controllable
    assert not first.finished or first.goal in first.state.controllable
    # its first round ended blocked (success at 0, not rising): its targeted recovery ran after that
    # round, not after recovery.rounds (2) of them
    assert first.goal in first.state.recovered_with
    with pytest.raises(ValueError, match="recovery.goal_first_rounds"):
        distractors(-1).config.validate()


def stuck_goal_engine() -> tuple[HRCEngine, list[int], list[int]]:
    """A run whose goal g = AND(r0, r1, r2) is queued for recovery with the estimated parents (r1, r2):
    its AND parent r0 was missed. Returns (engine, held set, estimated parents)."""
    env = four_roots(Path(tempfile.mkdtemp()))
    eng = HRCEngine(small(env=env, discovery="ssd"))
    r = [eng.names.index(f"r{i}") for i in range(4)]
    eng.state.intervened = list(r)
    eng.state.hierarchy[eng.goal] = (r[1], r[2])
    eng.state.recovery_queue = [eng.goal]
    return eng, eng.state.held_set(), [r[1], r[2]]


def test_a_targeted_recovery_holds_the_estimated_parents_and_each_other_member_half_the_time():
    # with the parents held, the missed AND parent r0 is on in about half the trajectories and off in
    # the rest: the contrast SSD needs; every third trajectory leaves one estimated parent out in turn,
    # the contrast that keeps them. 300 plans: each share has a standard error below 0.03.
    eng, held, parents = stuck_goal_engine()
    plans = targeted_plans(eng.state.recovery_queue, eng.state.hierarchy, held, 300, eng.rng)
    assert all(len(p) == 1 for p in plans)
    segments = [p[0] for p in plans]
    assert all(list(s) == [i for i in held if i in s] for s in segments)       # the held set's level order
    full = [s for k, s in enumerate(segments) if k % 3 != 2]
    assert all(set(parents) <= set(s) for s in full)
    for p in parents:                                                           # each left out in turn
        out = [s for k, s in enumerate(segments) if k % 3 == 2 and p not in s]
        assert len(out) == 50 and all(set(parents) - {p} <= set(s) for s in out)
    for i in set(held) - set(parents):
        assert 0.38 <= sum(i in s for s in full) / len(full) <= 0.62
    # the run's one generator draws them: the same seed gives the same plans
    again, held2, _ = stuck_goal_engine()
    assert targeted_plans(again.state.recovery_queue, again.state.hierarchy, held2, 300, again.rng) == plans


def test_what_a_recovery_hands_the_sampler(monkeypatch):
    # a queued candidate gets the targeted plans (its estimated parents held, r0 off beside both in
    # a sizeable share: the contrast SSD needs); with nothing queued (nothing reachable) the recovery
    # holds all of IS ∪ CS, one member alone and all but one member, a third each, and explores on
    # to the episode's end
    seen = {}
    eng, held, parents = stuck_goal_engine()
    real = eng.runner.sample

    def capture(targets, n, delta, **kw):
        seen["plans"], seen["delta"] = kw["plans"], delta
        return real(targets, n, delta, **kw)

    monkeypatch.setattr(eng.runner, "sample", capture)
    eng.state.phase = "recover"
    ev = eng.step()
    assert ev.kind == "RecoveryStarted" and ev.subgoals == ["g"] and ev.parents == {"g": ["r1", "r2"]}
    r0, n = held[0], eng.config.samples_per_iteration
    contrast = [p for p in seen["plans"] if set(parents) <= set(p[0]) and r0 not in p[0]]
    assert len(seen["plans"]) == 3 * n and 0.2 <= len(contrast) / len(seen["plans"]) <= 0.5
    assert seen["delta"] == eng.config.delta
    eng.state.recovery_queue = []
    eng.state.phase = "recover"
    ev = eng.step()
    assert ev.subgoals == [] and seen["delta"] == eng.world.max_steps        # recovery.empty_delta 0
    segments = [p[0] for p in seen["plans"]]
    assert segments[:n] == [tuple(held)] * n
    assert all(len(s) == 1 for s in segments[n:2 * n])
    assert all(len(s) == len(held) - 1 for s in segments[2 * n:])
