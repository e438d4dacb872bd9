"""Batched worlds: rules, observation definition, persistence, seeding, state round-trips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hrc.envs import BatchedCraftingWorld, BatchedSyntheticWorld, builtin_book, make_batched
from hrc.envs.crafting import DOWN, LEFT, PICKUP_ACTION, RIGHT, TRANSFORM_ACTION, UP
from hrc.graphs import SubgoalGraph

MINING = builtin_book("mining")


def brute_force_features(world: BatchedCraftingWorld, i: int) -> np.ndarray:
    """The documented observation recomputed directly from the grid (search, no tables)."""
    grid = world.object_grid(i)
    r, c = divmod(int(world.agent_cells[i]), world.width)
    out = []
    for k in range(world.n_objects):
        cells = sorted(zip(*np.nonzero(grid == k)))  # row-major order breaks ties
        if not cells:
            out += [0] * 5
            continue
        nr, nc = min(cells, key=lambda rc: abs(rc[0] - r) + abs(rc[1] - c))
        out += [nc > c, nc < c, nr > r, nr < r, (nr, nc) == (r, c)]
    H, W = world.height, world.width
    out += [r - 1 == 0, r + 1 == H - 1, c - 1 == 0, c + 1 == W - 1]
    out += list(world.items[i])
    return np.array(out, dtype=np.float32)


def test_observation_matches_its_definition_under_random_play():
    w = BatchedCraftingWorld(MINING, 8, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(60):
        obs, _, _ = w.step(rng.integers(0, 6, 8))
        for i in range(8):
            np.testing.assert_array_equal(obs[i], brute_force_features(w, i))
    assert obs.dtype == np.float32 and obs.shape == (8, 5 * 10 + 4 + 18)


def test_layout_full_and_task():
    full = BatchedCraftingWorld(MINING, 4, seed=0)
    for i in range(4):
        cells = full.object_grid(i).ravel()
        counts = np.bincount(cells[cells >= 0], minlength=10)
        assert counts.tolist() == [2, 2, 1, 2, 2, 2, 2, 2, 2, 2]  # the documented defaults
        assert cells[full.agent_cells[i]] == -1  # the agent starts on a free cell
    task = BatchedCraftingWorld(MINING, 4, seed=0, layout="task", goal="iron")
    cells = task.object_grid(0).ravel()
    counts = np.bincount(cells[cells >= 0], minlength=10)
    # iron needs workspace, furnace, wood, stone, coal, iron ore: no jewelershop/silver/gold/diamond
    assert counts.tolist() == [2, 2, 0, 2, 2, 2, 2, 0, 0, 0]
    more = BatchedCraftingWorld(MINING, 1, seed=0, counts={"workspace": 3, "diamond": 0})
    cells = more.object_grid(0).ravel()
    assert np.bincount(cells[cells >= 0], minlength=10)[[0, 9]].tolist() == [3, 0]
    with pytest.raises(ValueError, match="unknown object 'forge'"):
        BatchedCraftingWorld(MINING, 1, counts={"forge": 1})
    with pytest.raises(ValueError, match="layout must be one of"):
        BatchedCraftingWorld(MINING, 1, layout="tiny")


def _put(world: BatchedCraftingWorld, obj: str, rc: tuple[int, int], items=()) -> None:
    """World 0: only one object, at rc, with the agent on it, holding ``items``."""
    state = world.get_state()
    state["objects"][0] = -1
    cell = rc[0] * world.width + rc[1]
    state["objects"][0, cell] = world.object_names.index(obj)
    state["pos"][0] = cell
    state["items"][0] = [name in items for name in world.ev_names]
    world.set_state(state)


def test_recipes_fire_only_with_requirements_and_nothing_is_consumed():
    w = BatchedCraftingWorld(MINING, 1, seed=0)
    idx = {n: i for i, n in enumerate(w.ev_names)}
    _put(w, "workspace", (3, 3), items=("wood",))
    _, items, _ = w.step(np.array([PICKUP_ACTION]))          # pickup at a station: nothing
    assert items[0].sum() == 1 and w.acted_on_object[0]
    _, items, _ = w.step(np.array([TRANSFORM_ACTION]))       # wood -> stick; wood kept
    assert items[0, idx["stick"]] and items[0, idx["wood"]]
    _, items, _ = w.step(np.array([TRANSFORM_ACTION]))       # stone pickaxe still needs stone
    assert not items[0, idx["stone pickaxe"]]
    assert w.object_grid(0)[3, 3] == 0                        # the workspace stays on the map
    # one action uses the backpack *before* the step: wood+stone gives stick, not the pickaxe yet
    _put(w, "workspace", (3, 3), items=("wood", "stone"))
    _, items, _ = w.step(np.array([TRANSFORM_ACTION]))
    assert items[0, idx["stick"]] and not items[0, idx["stone pickaxe"]]
    _, items, _ = w.step(np.array([TRANSFORM_ACTION]))
    assert items[0, idx["stone pickaxe"]]
    _, items, _ = w.step(np.array([UP]))
    assert not w.acted_on_object[0]


def test_walls_block_moves():
    w = BatchedCraftingWorld(MINING, 1, seed=0)
    _put(w, "wood", (1, 1))
    for a in (UP, LEFT):
        w.step(np.array([a]))
        assert w.agent_pos[0].tolist() == [1, 1]
    w.step(np.array([DOWN]))
    w.step(np.array([RIGHT]))
    assert w.agent_pos[0].tolist() == [2, 2]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), book=st.sampled_from(["minecraft", "minicraft"]))
def test_persistence_and_ev_backpack_agreement_under_random_play(seed, book):
    w = make_batched(book, 16, seed=seed)
    rng = np.random.default_rng(seed)
    prev = w.items
    for step in range(1, 81):
        a = rng.integers(0, 6, 16)
        obs, items, t = w.step(a)
        assert (items >= prev).all(), "an item left a backpack (persistence)"
        ev = w.ev()
        np.testing.assert_array_equal(ev[:, :-1], items.astype(np.int64))
        np.testing.assert_array_equal(ev[:, -1], a)
        np.testing.assert_array_equal(obs[:, -w.n_subgoals:], items)
        assert (t == step).all()
        # a gained item's recipe requirements were held before the step
        # and it is made at the object under the agent by this action
        g, under = w.subgoal_graph, w.under()
        for b, i in zip(*np.nonzero(items & ~prev)):
            assert all(prev[b, p] for p in g.parents[i])
            (recipe,) = w.book.recipes_for(g.names[i])
            assert w.object_names[under[b]] == recipe.at
            assert a[b] == (PICKUP_ACTION if recipe.op == "pickup" else TRANSFORM_ACTION)
        prev = items


def test_same_seed_same_episode_and_reset_subset():
    rng = np.random.default_rng(1)
    acts = rng.integers(0, 6, (50, 32))
    runs = []
    for _ in range(2):
        w = make_batched("minecraft", 32, seed=7)
        runs.append([w.step(a)[0] for a in acts])
    np.testing.assert_array_equal(np.stack(runs[0]), np.stack(runs[1]))
    w = make_batched("minecraft", 4, seed=7)
    for a in acts[:5, :4]:
        w.step(a)
    before = w.get_state()
    w.reset(idx=[2])
    after = w.get_state()
    assert after["t"].tolist() == [5, 5, 0, 5] and after["last_action"][2] == -1
    assert not after["items"][2].any()
    np.testing.assert_array_equal(after["objects"][[0, 1, 3]], before["objects"][[0, 1, 3]])


def test_state_round_trip_reproduces_observations():
    w = make_batched("minecraft", 5, seed=2)
    rng = np.random.default_rng(2)
    for _ in range(30):
        w.step(rng.integers(0, 6, 5))
    state, obs = w.get_state(), w.obs()
    other = make_batched("minecraft", 5, seed=99)
    other.set_state(state)
    np.testing.assert_array_equal(other.obs(), obs)
    a = rng.integers(0, 6, 5)
    np.testing.assert_array_equal(other.step(a)[0], w.step(a)[0])
    with pytest.raises(ValueError, match="does not fit"):
        make_batched("minecraft", 2, seed=0).set_state(state)
    bad = dict(state, pos=np.zeros(5, dtype=np.int64))
    with pytest.raises(ValueError, match="outside the interior"):
        other.set_state(bad)


def test_single_world_fast_path_agrees_with_batched_step():
    a_world = make_batched("minecraft", 1, seed=11)
    b_world = make_batched("minecraft", 1, seed=11)
    rng = np.random.default_rng(3)
    for _ in range(300):
        a = int(rng.integers(0, 6))
        obs_fast, bits, t, under = a_world.step_one(a)
        obs_b, items, tb = b_world.step(np.array([a]))
        np.testing.assert_array_equal(obs_fast, obs_b[0])
        np.testing.assert_array_equal(a_world.items, items)
        assert t == tb[0] and under == b_world.under()[0]
        assert a_world.acted_on_object[0] == b_world.acted_on_object[0]


def test_step_rejects_bad_actions():
    w = make_batched("minicraft", 2, seed=0)
    with pytest.raises(ValueError, match="shape"):
        w.step(np.array([0]))
    with pytest.raises(ValueError, match="0..5"):
        w.step(np.array([0, 6]))


# ----------------------------------------------------------------- synthetic world
def chain() -> SubgoalGraph:
    # x0 -> x1 (AND), x0 -> x2, {x1, x2} -> x3 (OR)
    return SubgoalGraph(("x0", "x1", "x2", "x3"), ("and", "and", "and", "or"), ((), (0,), (0,), (1, 2)), 3)


def test_synthetic_mechanism_noise_free():
    w = BatchedSyntheticWorld(chain(), 2, seed=0, noise=0.0)
    _, items, _ = w.step(np.array([1, 3]))       # blocked: parents off, no false activations
    assert not items.any()
    _, items, _ = w.step(np.array([0, 0]))       # the root turns on (child of A)
    assert items[:, 0].all()
    _, items, _ = w.step(np.array([1, 2]))
    _, items, _ = w.step(np.array([3, 3]))       # OR: one parent on is enough
    assert items[:, 3].all() and items[0].tolist() == [True, True, False, True]
    np.testing.assert_array_equal(w.ev()[:, -1], [3, 3])


def test_synthetic_noise_and_false_rate_frequencies():
    n_envs = 20_000
    w = BatchedSyntheticWorld(chain(), n_envs, seed=1, noise=0.2)
    _, items, _ = w.step(np.zeros(n_envs, dtype=np.int64))
    # Bernoulli(0.8) over 20,000 worlds: standard error 0.003, so ±0.015 is a 5-sigma band
    assert abs(items[:, 0].mean() - 0.8) < 0.015
    w = BatchedSyntheticWorld(chain(), n_envs, seed=1, noise=0.0, false_rate=0.3)
    _, items, _ = w.step(np.full(n_envs, 3, dtype=np.int64))   # condition false: XOR noise fires 30 %
    assert abs(items[:, 3].mean() - 0.3) < 0.016
    before = items.copy()
    _, items, _ = w.step(np.full(n_envs, 3, dtype=np.int64))
    assert (items >= before).all()  # persistence: the noise never turns a node off


def test_synthetic_specs_and_defaults():
    w = make_batched("tree:b=3,d=4", 3, seed=0)
    assert w.n_subgoals == 40 and w.n_actions == 40 and w.max_steps == 100 and w.noise == 0.1
    w = make_batched("semi-er:n=60,c=0.5,goal=x30,noise=0,false=0.05", 2, seed=0)
    assert w.subgoal_graph.goal_name == "x30" and w.false_rate == 0.05 and w.max_steps == 120  # max(100, 2n)
    with pytest.raises(ValueError, match=r"noise must be a probability in \[0, 0.5\)"):
        make_batched("tree:b=2,d=3,noise=0.7", 1)
    state = w.get_state()
    w.step(np.array([0, 0]))
    w.set_state(state)
    assert not w.items.any()


def test_synthetic_fast_path_agrees_with_batched_step():
    fast = make_batched("semi-er:n=30,c=0.5,noise=0.3,false=0.1", 1, seed=5)
    slow = make_batched("semi-er:n=30,c=0.5,noise=0.3,false=0.1", 1, seed=5)
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = int(rng.integers(0, 30))
        obs, on, t = fast.step_one(a)
        obs_b, items, tb = slow.step(np.array([a]))
        np.testing.assert_array_equal(obs, obs_b[0])
        assert on == items[0, a] and t == tb[0]


def test_replay_frame_matches_the_live_render():
    from hrc.envs.render import render_replay_frame
    w = make_batched("minecraft", 2, seed=4)
    rng = np.random.default_rng(4)
    for _ in range(40):
        w.step(rng.integers(0, 6, 2))
    layout = w.describe_layout(1)
    frame = render_replay_frame(layout, w.agent_pos[1].tolist(),
                                [n for n, h in zip(w.ev_names, w.items[1]) if h], int(w.t[1]))
    np.testing.assert_array_equal(frame, w.render(1))
    with pytest.raises(ValueError, match="outside the grid interior"):
        render_replay_frame(layout, [0, 0], [], 0)


def test_synthetic_compressed_parent_path_matches_the_padded_table(monkeypatch):
    import hrc.envs.synthetic as synthetic
    padded = make_batched("semi-er:n=60,c=1,noise=0.2,false=0.1", 64, seed=9)
    monkeypatch.setattr(synthetic, "PADDED_TABLE_LIMIT", 0)  # force the CSR path
    compressed = make_batched("semi-er:n=60,c=1,noise=0.2,false=0.1", 64, seed=9)
    assert padded._padded and not compressed._padded
    rng = np.random.default_rng(9)
    for _ in range(150):
        a = rng.integers(0, 60, 64)
        np.testing.assert_array_equal(padded.activatable(a), compressed.activatable(a))
        np.testing.assert_array_equal(padded.step(a)[1], compressed.step(a)[1])
