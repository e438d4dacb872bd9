"""RecoveryConfig.step_limit_growths: a subgoal whose finisher keeps failing after a recovery gets a longer primitive
step limit (hidden ingredients must be fetched within it), and nothing else changes."""

import numpy as np
import pytest

from hrc.engine import HRCConfig, HRCEngine, recovery
from hrc.engine.config import RecoveryConfig
from hrc.policies import PolicyConfig


def tiny(recovery: dict | None = None, **kw) -> HRCEngine:
    """A small Mini-Craft engine; ``recovery`` holds RecoveryConfig settings."""
    return HRCEngine(HRCConfig(env="minicraft", seed=0, num_envs=8, samples_per_iteration=8, delta=10,
                               recovery=RecoveryConfig(**(recovery or {})),
                               policy=PolicyConfig(replay_capacity=5_000, replay_capacity_high=1_000), **kw))


def stuck(eng: HRCEngine, recovered: bool = True) -> int:
    """Wood intervened; stone pickaxe... the world's last non-goal subgoal failing its rounds with wood held."""
    s = eng.state
    i = eng.n - 2
    s.intervened, s.controllable, s.reachable = [0], [], [i]
    s.hierarchy = {0: (), i: (0,)}
    s.failed_rounds = {i: 1}
    s.recovered_with = {i: [0]} if recovered else {}
    return i


def test_a_subgoal_stuck_after_its_recovery_gets_twice_the_step_limit_up_to_the_limit():
    eng = tiny(dict(step_limit_growths=2, rounds=2))
    i = stuck(eng)
    base = eng.config.policy.step_limit
    for want in (2 * base, 4 * base, 4 * base):           # two growths, then no more
        eng.state.failed_rounds[i] = 1
        recovery.queue_recovery(eng.state, eng.config, [i])   # its second failed round since the estimate
        assert eng.state.step_limits[i] == want and i in eng.state.reachable
    assert eng.state.failed_rounds[i] == 2                 # the last round was not reset: growths are spent
    eng.step()                                            # the next phase runs under the grown limit
    h = eng.runner.primitive_step_limit
    assert h[i] == 4 * base and (np.delete(h, i) == base).all()   # every other subgoal keeps policy.step_limit


def test_no_growth_before_a_recovery_or_with_no_growths_allowed():
    eng = tiny(dict(step_limit_growths=2, rounds=2))
    i = stuck(eng, recovered=False)
    assert recovery.queue_recovery(eng.state, eng.config, [i]) and eng.state.step_limits == {}  # the recovery first
    off = tiny(dict(step_limit_growths=0, rounds=2))
    j = stuck(off)
    recovery.queue_recovery(off.state, off.config, [j])
    assert off.state.step_limits == {}


def test_no_setting_resolves_differently_when_the_world_hides_evs():
    plain, hiding = tiny(), tiny(env_options={"hidden": ["stone"]})
    a, b = plain.config.to_dict(), hiding.config.to_dict()
    a.pop("env_options"), b.pop("env_options")
    assert a == b
    from hrc.policies.memory import EpisodeMemory
    assert isinstance(plain.runner.world, EpisodeMemory) and isinstance(hiding.runner.world, EpisodeMemory)


def test_grown_step_limits_survive_a_checkpoint_and_the_option_is_validated(tmp_path):
    eng = tiny(dict(step_limit_growths=1))
    eng.state.step_limits = {3: 30}
    eng.save(tmp_path / "ck")
    back = HRCEngine.load(tmp_path / "ck")
    assert back.state.step_limits == {3: 30}
    back.step()
    assert back.runner.primitive_step_limit[3] == 30
    for bad in (-1, 7):
        with pytest.raises(ValueError, match="recovery.step_limit_growths"):
            HRCConfig(recovery=RecoveryConfig(step_limit_growths=bad)).validate()


def test_a_primitive_frame_ends_at_its_own_step_limit():
    """A level-0 attempt of a subgoal with a grown step limit runs longer before it counts as failed."""
    eng = tiny()
    runner, goal = eng.runner, eng.n - 1
    steps = {}
    for h in (3, 9):
        runner.primitive_step_limit[:] = eng.config.policy.step_limit
        runner.primitive_step_limit[goal] = h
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
    eng = tiny(dict(rounds=2))                         # the default: on-failure
    assert eng.config.recovery.episode_memory == "on-failure" and eng.memory is not None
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
    state = eng.memory.get_state()
    state["episode_memory"][:] = 1.0                   # a record of every object and action
    eng.memory.set_state(state)
    assert (eng.memory.obs()[:, cols] == 1).all()      # the record, kept all along, is visible now


def test_memory_modes_on_and_off():
    assert tiny(dict(episode_memory="off")).memory is None
    on = tiny(dict(episode_memory="on"))
    on.step()
    assert on.memory.enabled
    with pytest.raises(ValueError, match="episode_memory must be one of on-failure, on, off"):
        HRCConfig(recovery=RecoveryConfig(episode_memory="auto")).validate()
