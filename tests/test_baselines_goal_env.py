"""The goal-conditioned view used by DQN + HER, and the flat final-goal task used by PPO."""

import numpy as np
import pytest

from hrc.baselines.goal_env import (GOAL_REWARD, STEP_REWARD, FinalGoalReward, GoalConditionedView,
                                    goal_reached, goal_vector)
from hrc.envs import make_env


def _random_rollout(env, seed, steps):
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        out.append((obs, info, reward, terminated))
        if terminated or truncated:
            break
    return out


def test_goal_fields_match_the_evs():
    env = GoalConditionedView(make_env("minecraft", goal="iron"))
    u = env.unwrapped
    n = len(u.ev_names)
    assert env.observation_space["achieved_goal"].shape == (n,)
    obs, info = env.reset(seed=3)
    iron = u.ev_names.index("iron")
    # desired_goal is the one-hot of the goal item, in EV column order.
    assert np.flatnonzero(obs["desired_goal"]).tolist() == [iron]
    rng = np.random.default_rng(0)
    saw_items = False
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(6)))
        # achieved_goal is exactly the item bits of the EV vector (EV = items + last action).
        np.testing.assert_array_equal(obs["achieved_goal"], info["ev"][:n].astype(np.float32))
        np.testing.assert_array_equal(obs["achieved_goal"], info["items"].astype(np.float32))
        assert env.observation_space.contains(obs)
        saw_items |= bool(info["items"].any())
        if terminated or truncated:
            obs, info = env.reset()
    # 300 random steps on the 10x10 map pick up wood or stone at least once (else the test proves nothing).
    assert saw_items


def test_compute_reward_is_vectorised():
    env = GoalConditionedView(make_env("minicraft"))
    n = len(env.unwrapped.ev_names)
    desired = np.tile(goal_vector(n, [1, 2]), (5, 1))
    achieved = np.array([[0, 0, 0, 0], [0, 1, 1, 0], [1, 1, 1, 1], [0, 1, 0, 0], [1, 0, 1, 0]], np.float32)
    reward = env.compute_reward(achieved, desired, [{}] * 5)
    assert reward.shape == (5,)
    # Reached = every desired item held (extra items do not matter: the backpack only grows).
    np.testing.assert_array_equal(reward, [STEP_REWARD, GOAL_REWARD, GOAL_REWARD, STEP_REWARD, STEP_REWARD])
    assert env.compute_reward(achieved[1], desired[1], {}) == GOAL_REWARD
    np.testing.assert_array_equal(goal_reached(achieved, desired), reward == GOAL_REWARD)


def test_step_reward_agrees_with_compute_reward_and_ends_at_the_goal():
    env = GoalConditionedView(make_env("minicraft"))
    for seed in range(30):
        for obs, info, reward, terminated in _random_rollout(env, seed, 200)[1:]:
            assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
            assert terminated == (reward == GOAL_REWARD)


def test_final_goal_reward_is_one_exactly_when_the_goal_item_arrives():
    env = FinalGoalReward(make_env("minicraft", goal="wood"))
    wood = env.unwrapped.ev_names.index("wood")
    successes = 0
    for seed in range(40):
        for obs, info, reward, terminated in _random_rollout(env, seed, 100)[1:]:
            assert reward == float(info["items"][wood])
            assert terminated == bool(info["items"][wood])
            successes += int(reward)
    # Wood is one pickup away on a 4x4 interior: random walks get it in many of 40 episodes.
    assert successes >= 5


def test_bad_goal_vectors_are_refused():
    with pytest.raises(ValueError, match="outside"):
        goal_vector(4, 7)
    with pytest.raises(ValueError, match="at least one"):
        goal_vector(4, [])
