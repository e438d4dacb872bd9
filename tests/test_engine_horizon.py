"""HRCConfig.stuck_horizon_growths: a subgoal whose finisher keeps failing after a recovery gets a longer primitive
horizon (hidden ingredients must be fetched within it), and nothing else changes."""

import numpy as np
import pytest

from hrc.engine import HRCConfig, HRCEngine, recovery
from hrc.policies import PolicyConfig


def tiny(**kw) -> HRCEngine:
    return HRCEngine(HRCConfig(env="minicraft", seed=0, num_envs=8, samples_per_iteration=8, delta=10,
                               policy=PolicyConfig(replay_capacity=5_000, replay_capacity_high=1_000), **kw))


def stuck(eng: HRCEngine, recovered: bool = True) -> int:
    """Wood intervened; stone pickaxe... the world's last non-goal subgoal failing its rounds with wood held."""
    s = eng.state
    i = eng.n - 2
    s.intervened, s.controllable, s.candidates = [0], [], [i]
    s.hierarchy = {0: (), i: (0,)}
    s.failed_rounds = {i: 1}
    s.recovered_with = {i: [0]} if recovered else {}
    return i


def test_a_subgoal_stuck_after_its_recovery_gets_twice_the_horizon_up_to_the_limit():
    eng = tiny(stuck_horizon_growths=2, recovery_rounds=2)
    i = stuck(eng)
    base = eng.config.policy.horizon
    for want in (2 * base, 4 * base, 4 * base):           # two growths, then no more
        eng.state.failed_rounds[i] = 1
        recovery.queue_recovery(eng.state, eng.config, [i])   # its second failed round since the estimate
        assert eng.state.horizons[i] == want and i in eng.state.candidates
    assert eng.state.failed_rounds[i] == 2                 # the last round was not reset: growths are spent
    eng._apply_horizons()
    h = eng.runner.primitive_horizon
    assert h[i] == 4 * base and (np.delete(h, i) == base).all()   # every other subgoal keeps policy.horizon


def test_no_growth_before_a_recovery_or_with_no_growths_allowed():
    eng = tiny(stuck_horizon_growths=2, recovery_rounds=2)
    i = stuck(eng, recovered=False)
    assert recovery.queue_recovery(eng.state, eng.config, [i]) and eng.state.horizons == {}  # the recovery comes first
    off = tiny(stuck_horizon_growths=0, recovery_rounds=2)
    j = stuck(off)
    recovery.queue_recovery(off.state, off.config, [j])
    assert off.state.horizons == {}


def test_no_setting_resolves_differently_when_the_world_hides_evs():
    plain, hiding = tiny(), tiny(env_options={"hidden": ["stone"]})
    a, b = plain.config.to_dict(), hiding.config.to_dict()
    a.pop("env_options"), b.pop("env_options")
    assert a == b
    from hrc.policies.memory import EpisodeMemory
    assert isinstance(plain.runner.world, EpisodeMemory) and isinstance(hiding.runner.world, EpisodeMemory)


def test_grown_horizons_survive_a_checkpoint_and_the_option_is_validated(tmp_path):
    eng = tiny(stuck_horizon_growths=1)
    eng.state.horizons = {3: 30}
    eng.save(tmp_path / "ck")
    back = HRCEngine.load(tmp_path / "ck")
    assert back.state.horizons == {3: 30}
    back._apply_horizons()
    assert back.runner.primitive_horizon[3] == 30
    for bad in (-1, 7):
        with pytest.raises(ValueError, match="stuck_horizon_growths"):
            HRCConfig(stuck_horizon_growths=bad).validate()


def test_a_primitive_frame_ends_at_its_own_horizon():
    """A level-0 attempt of a subgoal with a grown horizon runs longer before it counts as failed."""
    eng = tiny()
    runner, goal = eng.runner, eng.n - 1
    steps = {}
    for h in (3, 9):
        runner.primitive_horizon[:] = eng.config.policy.horizon
        runner.primitive_horizon[goal] = h
        seen = []
        runner.run_attempts(lambda k, left=[8]: _take(left, k, goal), lambda g, ok, t: seen.extend(t.tolist()),
                            learn=False, explore_goals=np.zeros(eng.n, dtype=bool), evaluation=True)
        steps[h] = max(seen)
    assert steps[3] <= 3 and steps[9] > 3


def _take(left, k, goal):
    m = min(k, left[0])
    left[0] -= m
    return np.full(m, goal, dtype=np.int64)


def test_episode_memory_is_shown_once_a_candidates_recovery_is_due():
    eng = tiny(recovery_rounds=2)                      # the default: on-failure
    assert eng.config.episode_memory == "on-failure" and eng.memory is not None
    eng.step()                                         # the first sampling, memory hidden
    assert not eng.memory.enabled and not eng.state.memory_shown
    cols = slice(eng.world.obs_dim, eng.memory.obs_dim)
    assert (eng.memory.obs()[:, cols] == 0).all()
    i = stuck(eng, recovered=False)
    eng.state.failed_rounds[i] = 0
    assert not recovery.queue_recovery(eng.state, eng.config, [i])  # one failed round of two: no recovery due, nothing shown
    assert not eng.state.memory_shown
    assert recovery.queue_recovery(eng.state, eng.config, [i])  # its second failed round: the recovery is due
    assert eng.state.memory_shown
    eng.step()                                         # step() shows the memory from now on
    assert eng.memory.enabled
    eng.memory._mem[:] = 1.0
    assert (eng.memory.obs()[:, cols] == 1).all()      # the record, kept all along, is visible now


def test_memory_modes_on_and_off():
    assert tiny(episode_memory="off").memory is None
    on = tiny(episode_memory="on")
    on.step()
    assert on.memory.enabled
    with pytest.raises(ValueError, match="episode_memory must be one of on-failure, on, off"):
        HRCConfig(episode_memory="auto").validate()
