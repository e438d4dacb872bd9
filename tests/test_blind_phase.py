"""The blind-phase counters (hrc.engine.blind_phase) on a hand-made event stream, and on a real run."""

from hrc.engine.blind_phase import BLIND_COLUMNS, blind_phase_statistics


def ev(kind: str, sampling: int = 0, training: int = 0, **kw) -> dict:
    return {"kind": kind, "probes_by_phase": {"sampling": sampling, "exploration": 0, "training": training,
                                              "evaluation": 999}, **kw}


def hand_made_run() -> list[dict]:
    """Goal g, ancestors {a, b}; distractor d. Two choices blind (a, d), the goal appears in the sampling
    after the second; then one more choice (b) and one off the ancestry (d2)."""
    return [
        ev("InterventionSampled", 100, goal_in_data=False),
        ev("SubgoalsTrained", 100, 50, results=[{"subgoal": "a", "chunk_probes": 30},
                                                {"subgoal": "d", "chunk_probes": 20}]),
        ev("InterventionChosen", 100, 50, chosen="a", goal_in_data=False),
        ev("InterventionSampled", 200, 50, goal_in_data=False),
        ev("InterventionChosen", 200, 50, chosen="d", goal_in_data=False),
        ev("RecoveryStarted", 300, 50, goal_in_data=True),                 # the goal appears here: 350 probes
        ev("SubgoalsTrained", 300, 90, results=[{"subgoal": "d2", "chunk_probes": 25},
                                                {"subgoal": "g", "chunk_probes": 15}]),
        ev("InterventionChosen", 300, 90, chosen="b", goal_in_data=True),
        ev("InterventionChosen", 300, 90, chosen="d2", goal_in_data=True),
        ev("InterventionSampled", 400, 90, goal_in_data=True),
    ]


def test_counters_of_a_hand_made_run():
    got = blind_phase_statistics(hand_made_run(), {"a", "b"}, "g")
    assert got == {"probes_until_goal_seen": 350,       # sampling 300 + training 50, evaluation left out
                   "choices_until_goal_seen": 2,
                   "off_ancestry_before_goal_seen": 1,  # d
                   "off_ancestry_after_goal_seen": 1,   # d2
                   "ece_defined_fraction": 0.5,         # b and d2 of four choices
                   "training_probes_off_ancestry_before": 20,   # d (a is an ancestor)
                   "training_probes_off_ancestry_after": 25}    # d2 (the goal's own training does not count)
    assert tuple(got) == BLIND_COLUMNS


def test_a_goal_never_seen_and_events_without_the_field():
    never = [e for e in hand_made_run() if e["kind"] != "RecoveryStarted"]
    for e in never:
        if "goal_in_data" in e:
            e["goal_in_data"] = False
    got = blind_phase_statistics(never, {"a", "b"}, "g")
    assert got["probes_until_goal_seen"] is None and got["choices_until_goal_seen"] == 4
    assert got["ece_defined_fraction"] == 0.0 and got["training_probes_off_ancestry_after"] == 0
    old = [{k: v for k, v in e.items() if k != "goal_in_data"} for e in hand_made_run()]
    assert set(blind_phase_statistics(old, {"a"}, "g").values()) == {None}   # recorded before the field existed


def test_a_real_run_records_when_the_goal_enters_d():
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.policies import PolicyConfig

    eng = HRCEngine(HRCConfig(env="minicraft", seed=0, num_envs=8, samples_per_iteration=16, delta=20,
                              budget=30_000, policy=PolicyConfig(replay_capacity=5_000, replay_capacity_high=1_000)))
    events = [e.to_dict() for e in eng.run()]
    sampled = [e for e in events if e["kind"] in ("InterventionSampled", "RecoveryStarted")]
    flags = [e["goal_in_data"] for e in sampled]
    assert flags == sorted(flags)                      # once in D, the goal stays in D
    assert flags[-1] == eng.goal_seen()
    stats = blind_phase_statistics(events, {"wood", "stone", "pickaxe"}, "gold ore")
    chosen = [e for e in events if e["kind"] == "InterventionChosen"]
    assert stats["choices_until_goal_seen"] == sum(not e["goal_in_data"] for e in chosen)
    trained = [r for e in events if e["kind"] == "SubgoalsTrained" for r in e["results"]]
    per_subgoal = sum(st.probes for st in eng.state.stats.values())
    assert sum(r["chunk_probes"] for r in trained) == per_subgoal
    # an attempt cut off by the budget spends probes that no subgoal's record receives
    assert per_subgoal <= eng.state.probes["training"] <= per_subgoal + 8 * eng.config.policy.step_limit * 8
