"""2D-Minecraft's ``reference`` layout (the published code's map): counts, reachability, Gymnasium."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hrc.engine import HRCConfig, HRCEngine
from hrc.envs import builtin_book, make_batched, oracle_controller
from hrc.envs.crafting import REFERENCE_LAYOUTS

MINING = builtin_book("mining")
# Book order: workspace, furnace, jewelershop, wood, stone, coal, iron ore, silver ore,
# gold ore, diamond. The published map: 4 of each station and 3 of each resource of the
# diamond task; jewelershop, silver ore and gold ore are absent.
REFERENCE_COUNTS = [4, 4, 0, 3, 3, 3, 3, 0, 0, 3]


def _counts(world, i: int) -> list[int]:
    obj = world.object_grid(i).ravel()
    return np.bincount(obj[obj >= 0], minlength=world.n_objects).tolist()


@pytest.mark.parametrize("goal", ["diamond", "iron"])
def test_reference_map_holds_exactly_the_diamond_task_objects(goal):
    w = make_batched(f"minecraft:layout=reference,goal={goal}", 16, seed=3)
    for i in range(16):                       # every fresh layout, whatever the goal
        assert _counts(w, i) == REFERENCE_COUNTS
        assert w.object_grid(i).ravel()[w.agent_cells[i]] == -1     # the agent still starts on a free cell
    # The placed types are exactly those the diamond recipes use (the table is not a guess).
    placed = {o for o, c in zip(MINING.object_names, REFERENCE_COUNTS) if c}
    assert placed == set(MINING.objects_needed("diamond")) == set(REFERENCE_LAYOUTS["mining"])
    w.reset()
    assert _counts(w, 0) == REFERENCE_COUNTS


def test_oracle_reaches_diamond_on_reference_maps():
    n_worlds = 200   # 200 random reference layouts and start cells
    w = make_batched("minecraft:layout=reference,goal=diamond", n_worlds, seed=11)
    oracle = oracle_controller(w)
    reached = np.zeros(n_worlds, dtype=bool)
    for _ in range(w.max_steps):
        _, items, _ = w.step(oracle.act(np.arange(n_worlds), w.goal))
        reached |= items[:, w.goal]
    assert reached.all(), f"{int((~reached).sum())} reference maps missed diamond"


def test_check_env_passes_on_the_reference_layout():
    env = gym.make("hrc/Minecraft2D-v0", goal="diamond", layout="reference", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_reference_layout_through_the_engine_config():
    engine = HRCEngine(HRCConfig(env="minecraft", goal="iron", env_options={"layout": "reference"},
                                 num_envs=4, seed=0))
    assert _counts(engine.world, 0) == REFERENCE_COUNTS


def test_counts_override_and_refusals():
    w = make_batched("minecraft:layout=reference", 1, seed=0, counts={"wood": 1})
    assert _counts(w, 0) == [4, 4, 0, 1, 3, 3, 3, 0, 0, 3]
    # A goal whose recipes use objects the reference map lacks cannot be reached: refused.
    with pytest.raises(ValueError, match="places no gold ore, which goal 'gold' needs"):
        make_batched("minecraft:layout=reference,goal=gold", 1)
    # Only 2D-Minecraft has a published map.
    with pytest.raises(ValueError, match="layout 'reference' is defined for the books mining only"):
        make_batched("minicraft:layout=reference", 1)
