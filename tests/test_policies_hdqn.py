"""Hierarchical DQN machinery: replay ring buffer, option masks, hindsight relabelling, and
that the batched runner learns a chain on the synthetic A-SCM world."""

import numpy as np
import pytest

from hrc.envs import make_batched
from hrc.policies import HierarchicalDQN, HierarchicalRunner, PolicyConfig, ReplayBuffer


def test_replay_ring_keeps_the_newest_and_round_trips():
    buf = ReplayBuffer(capacity=5, obs_dim=2, n_subgoals=3)
    for k in range(7):  # 7 single transitions into 5 slots: 0 and 1 are overwritten
        buf.add(obs=np.full((1, 2), k, np.float32), next_obs=np.zeros((1, 2), np.float32), goal=np.array([k]),
                action=np.array([0]), reward=np.zeros(1, np.float32), discount=np.ones(1, np.float32),
                next_items=np.zeros((1, 3), bool))
    assert len(buf) == 5
    assert sorted(buf.data["goal"].tolist()) == [2, 3, 4, 5, 6]
    other = ReplayBuffer(5, 2, 3)
    other.load_arrays(buf.state_arrays("r."), "r.")
    assert other.pos == buf.pos and np.array_equal(other.data["obs"], buf.data["obs"])
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 2, 3)


def test_valid_options_follow_and_or_types():
    learner = HierarchicalDQN(obs_dim=3, n_subgoals=3, n_actions=3, cfg=PolicyConfig(), seed=0)
    # node 2 has parents {0, 1}; AND first
    learner.set_hierarchy([(), (), (0, 1)], np.array([0, 0, 1]), np.array([True, True, True]))
    none, one, both = (np.array([[False, False, False]]), np.array([[True, False, False]]),
                       np.array([[True, True, False]]))
    goal = np.array([2])
    assert learner.valid_options(goal, none).tolist() == [[True, True, False, False]]   # parents only, no SELF
    assert learner.valid_options(goal, one).tolist() == [[False, True, False, False]]   # held parent masked
    assert learner.valid_options(goal, both).tolist() == [[False, False, False, True]]  # only SELF left
    learner.set_hierarchy([(), (), (0, 1)], np.array([0, 0, 1]), np.array([True, True, False]))  # OR
    assert learner.valid_options(goal, one).tolist() == [[False, True, False, True]]    # one parent suffices


def _chain_world(num_envs=32, seed=0):
    # x0 -> x1 -> x2 -> x3 (AND chain); synthetic action k tries to turn node k on
    return make_batched("tree:b=1,d=4", num_envs, seed, noise=0.0)


def test_hindsight_relabels_achieved_subgoals():
    world = _chain_world(num_envs=8)
    learner = HierarchicalDQN(world.obs_dim, world.n_subgoals, world.n_actions, PolicyConfig(), seed=0)
    runner = HierarchicalRunner(world, learner, PolicyConfig(), np.random.default_rng(0))
    out = runner.sample([], n_trajectories=8, delta=20, learn=True)
    buf = learner.levels[0].buffer
    assert out.explore_probes == 8 * 20 and out.reach_probes == 0
    # random steps turn x0 on in (nearly) every trajectory; each activation is relabelled as a success for x0
    n = len(buf)
    terminal = buf.data["discount"][:n] == 0
    goal = buf.data["goal"][:n]
    goal_on_after = buf.data["next_items"][:n][np.arange(n), goal]
    # x0 is one random action away from the empty state: it must have been relabelled
    assert 0 in set(goal[terminal].tolist())
    # a transition is terminal exactly when its (relabelled) goal is on after the step: a
    # relabel with the wrong goal, the wrong step or the wrong terminal flag breaks this
    # (synthetic nodes persist and are new when relabelled, so earlier steps have it off)
    assert np.array_equal(terminal, goal_on_after)
    assert (buf.data["reward"][: len(buf)][terminal] == 0).all()
    assert (buf.data["reward"][: len(buf)][~terminal] == -1).all()


def test_runner_learns_a_chain_through_options():
    world = _chain_world(num_envs=32, seed=1)
    g = world.subgoal_graph
    cfg = PolicyConfig(step_limit=4, step_limit_high=3)
    learner = HierarchicalDQN(world.obs_dim, world.n_subgoals, world.n_actions, cfg, seed=1)
    learner.set_hierarchy(list(g.parents), np.array(g.levels()), g.is_and)
    runner = HierarchicalRunner(world, learner, cfg, np.random.default_rng(1))
    results = {i: [] for i in range(4)}
    left = {"n": 600}

    def pick(k):
        m = min(k, left["n"]); left["n"] -= m
        return np.arange(m) % 4

    def report(goals, ok, steps):
        for gi, oi in zip(goals, ok):
            results[int(gi)].append(bool(oi))

    runner.run_attempts(pick, report, learn=True, explore_goals=np.ones(4, bool))
    # After ~150 attempts per subgoal a 4-action chain is easy: the last 50 attempts at the
    # deepest subgoal (3 options deep) should succeed far above chance (random: (1/4)^4-ish).
    assert np.mean(results[3][-50:]) > 0.8
    evals = []
    left["n"] = 64
    runner.run_attempts(lambda k: pick(k) * 0 + 3, lambda g_, ok, s: evals.extend(ok), learn=False,
                        explore_goals=np.zeros(4, bool), evaluation=True)
    assert len(evals) == 64 and np.mean(evals) > 0.8
