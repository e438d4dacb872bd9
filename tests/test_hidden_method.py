"""The method's answers to hidden EVs: episode memory (RecoveryConfig.episode_memory) and the
recovery when nothing is reachable (RecoveryConfig.empty_rounds)."""

import numpy as np
import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.config import RecoveryConfig
from hrc.envs import make_batched
from hrc.policies import PolicyConfig
from hrc.policies.memory import PICKUP, EpisodeMemory


def walk_until_pickup_of(world, name: str, rng, steps: int = 4000):
    """Random steps (pickups made more likely) until env 0 performs pickup on an object of type ``name``;
    returns the observation just before and just after that step."""
    k = list(world.object_names).index(name)
    obs = world.reset()
    for _ in range(steps):
        a = rng.integers(0, world.n_actions, size=world.num_envs)
        under = obs[0, 5 * k + 4] > 0.5
        if under:
            a[0] = PICKUP
        before = obs
        obs, _, _ = world.step(a)
        if under:
            return before, obs
    raise AssertionError(f"never stood on {name}")


def test_memory_records_a_pickup_of_a_hidden_item_the_observation_does_not_show():
    # Mini-Craft with stone hidden: picking stone up changes nothing the agent observes (objects
    # stay, the backpack bit is removed); the memory flag (pickup, stone) is the only trace of it.
    world = EpisodeMemory(make_batched("minicraft", 4, 0, hidden=["stone"]))
    inner = world.inner
    k = list(world.object_names).index("stone")
    assert world.obs_dim == inner.obs_dim + 2 * world.n_objects
    before, after = walk_until_pickup_of(world, "stone", np.random.default_rng(0))
    base = inner.obs_dim
    assert np.array_equal(before[0, :base], after[0, :base])        # the world's view: no change at all
    assert before[0, base + k] == 0 and after[0, base + k] == 1      # the memory: stone was picked up
    changed = np.flatnonzero(after[0, base:] != before[0, base:])
    assert changed.tolist() == [k]                                   # and nothing else was recorded
    assert world.items.shape[1] == 3 and world.ev().shape[1] == 4    # EVs and discovery data are untouched
    world.reset(idx=[0])
    assert world.obs()[0, base:].sum() == 0                          # a new episode forgets


def test_memory_state_round_trips():
    world = EpisodeMemory(make_batched("minicraft", 4, 0))
    walk_until_pickup_of(world, "wood", np.random.default_rng(1))
    state = world.get_state()
    mem = world.obs()[:, world.inner.obs_dim:].copy()
    assert mem.sum() >= 1
    world.reset()
    world.set_state(state)
    assert np.array_equal(world.obs()[:, world.inner.obs_dim:], mem)


def test_memory_in_a_world_without_objects_records_the_actions_taken():
    world = EpisodeMemory(make_batched("tree:b=2,d=2", 2, 0))
    assert world.n_memory == world.n_actions
    world.reset()
    world.step(np.array([1, 0]))
    mem = world.obs()[:, world.inner.obs_dim:]
    assert mem[0, 1] == 1 and mem[1, 0] == 1 and mem.sum() == 2


def test_engine_policies_see_the_memory_and_discovery_does_not():
    eng = HRCEngine(HRCConfig(env="minicraft", seed=0, num_envs=8, recovery=RecoveryConfig(episode_memory="on")))
    assert eng.learner.obs_dim == eng.world.obs_dim + 2 * eng.world.n_objects
    assert eng.runner.world.items.shape[1] == eng.n     # the runner's EVs are the world's


def nothing_reachable(**recovery) -> HRCEngine:
    # The state in which Mini-Craft with the pickaxe hidden ended "controllable set empty" (seed 0):
    # wood and stone intervened, no candidate reachable, nothing controllable, nothing set aside.
    # ``recovery``: RecoveryConfig settings.
    eng = HRCEngine(HRCConfig(env="minicraft", env_options={"hidden": ["pickaxe"]}, seed=0, num_envs=8,
                              samples_per_iteration=8, delta=10, policy=PolicyConfig(replay_capacity=5_000,
                              replay_capacity_high=1_000), recovery=RecoveryConfig(**recovery)))
    eng.state.intervened, eng.state.controllable, eng.state.reachable, eng.state.set_aside = [0, 1], [], [], {}
    eng.state.stall_rounds = eng.config.recovery.max_stall_rounds
    return eng


def after_evaluation(eng: HRCEngine) -> str:
    """The phase the engine goes to after one evaluate step from its current state."""
    eng.state.phase = "evaluate"
    assert eng.step().kind == "Evaluated"
    return eng.state.phase


def test_nothing_reachable_triggers_recovery_sampling_before_the_run_ends():
    eng = nothing_reachable(empty_rounds=2, empty_max_rounds=2)
    for _ in range(2):   # two recoveries for this held set, then the run ends as before
        assert after_evaluation(eng) == "recover"
        n_rows = len(eng.data_a)
        ev = eng.step()
        assert ev.kind == "RecoveryStarted" and ev.subgoals == [] and ev.held == ["wood", "stone"]
        assert len(eng.data_a) > n_rows and eng.state.phase == "discover"   # more data, then a refit
        # exploration went on to the episode's end (recovery.empty_delta 0), far past Δ = 10 per trajectory
        assert ev.explore_probes > ev.trajectories * 4 * eng.config.delta
    assert after_evaluation(eng) == "finish" and eng.state.finish_reason == "controllable set empty"


def test_a_recovery_for_failing_subgoals_keeps_delta():
    eng = nothing_reachable()
    eng.state.recovery_queue = [2]   # gold ore failed training: the ordinary recovery, Δ random steps
    eng.state.phase = "recover"
    ev = eng.step()
    assert ev.subgoals == ["gold ore"] and ev.explore_probes <= ev.trajectories * eng.config.delta


def with_gold_ore_turning_on(eng, times: int) -> None:
    width = eng.data_x.shape[1]
    x, xn = np.zeros((times, width), dtype=eng.data_x.dtype), np.zeros((times, width), dtype=eng.data_x.dtype)
    x[:, :2] = xn[:, :2] = 1
    xn[:, 2] = 1                                   # gold ore: off -> on with wood and stone held
    eng.data_x, eng.data_xn = np.concatenate([eng.data_x, x]), np.concatenate([eng.data_xn, xn])
    eng.data_a = np.concatenate([eng.data_a, np.zeros(times, dtype=eng.data_a.dtype)])


@pytest.mark.parametrize("times,more", [(3, True), (25, False), (0, False)])
def test_recoveries_go_on_while_a_child_has_too_few_positives_to_decide(times, more):
    # after the 2 default rounds: 3 activations are too few for SSD to decide (go on), 25 are enough
    # (stop), none give nothing to decide (stop)
    eng = nothing_reachable(empty_rounds=2, empty_min_positives=20)
    eng.state.empty_recoveries = {(0, 1): 2}
    with_gold_ore_turning_on(eng, times)
    assert (after_evaluation(eng) == "recover") is more
    eng = nothing_reachable(empty_max_rounds=2)
    eng.state.empty_recoveries = {(0, 1): 2}
    with_gold_ore_turning_on(eng, 3)
    assert after_evaluation(eng) == "finish"      # the cap holds whatever the evidence


def test_without_empty_recovery_the_run_ends_at_once():
    eng = nothing_reachable(empty_rounds=0)
    with_gold_ore_turning_on(eng, 3)                # undecided evidence does not matter: 0 disables
    assert after_evaluation(eng) == "finish"


def test_empty_recoveries_survive_a_checkpoint(tmp_path):
    eng = nothing_reachable()
    eng.state.empty_recoveries = {(0, 1): 1}
    back = HRCEngine.load(eng.save(tmp_path / "ck"))
    assert back.state.empty_recoveries == {(0, 1): 1}


def test_recovery_empty_rounds_is_validated():
    with pytest.raises(ValueError, match="recovery.empty_rounds"):
        HRCConfig(recovery=RecoveryConfig(empty_rounds=-1)).validate()


def test_a_checkpoint_from_before_episode_memory_resumes_without_it(tmp_path):
    # a version-2 checkpoint without episode_memory (every retired setting at today's behaviour): its
    # networks were built on the observation alone, so a resume must not add the memory inputs
    import json

    from tests.test_engine_migration import TODAYS_RETIRED, flat

    eng = HRCEngine(HRCConfig(env="tree:b=2,d=2", seed=0, num_envs=8, eval_episodes=8,
                              recovery=RecoveryConfig(episode_memory="off"),
                              policy=PolicyConfig(replay_capacity=5_000, replay_capacity_high=1_000)))
    eng.step()
    ck = eng.save(tmp_path / "ck")
    state_path = next(p for p in [ck / "state.json", ck.parent / "ck" / "state.json"] if p.is_file())
    state = json.loads(state_path.read_text())
    state["config"] = flat(state["config"])
    del state["config"]["episode_memory"]
    state["config"].update(TODAYS_RETIRED)
    state["version"] = 2
    state_path.write_text(json.dumps(state))
    back = HRCEngine.load(ck)
    assert back.config.recovery.episode_memory == "off" and back.learner.obs_dim == back.world.obs_dim


def test_twin_groups_of_a_hidden_world_are_over_its_visible_subgoals():
    # flour and bran are made by one action (twins); hiding one of them leaves no group, and hiding
    # another item shifts the indices to the agent's subgoals
    from hrc.envs.hidden_world import world_twin_groups

    spec = "recipes:hrc/data/hard/twin_products.json"
    full = make_batched(spec, 2, 0)
    names = list(full.subgoal_graph.names)
    (group,) = world_twin_groups(full)
    assert sorted(names[i] for i in group) == ["bran", "flour"]
    assert world_twin_groups(make_batched(spec, 2, 0, hidden=["bran"])) == ()
    other = next(n for n in names if n not in ("bran", "flour") and n != full.subgoal_graph.goal_name)
    w = make_batched(spec, 2, 0, hidden=[other])
    (group,) = world_twin_groups(w)
    assert sorted(w.subgoal_graph.names[i] for i in group) == ["bran", "flour"]
