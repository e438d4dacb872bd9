"""The Crafter world on the crafter package (skipped without it): the derived truth on a hand-checked
subset, EVs against the package's own counters, exact dynamics, determinism, deaths, the observation and
the scripted controller (docs/crafter.md)."""

from __future__ import annotations

import numpy as np
import pytest

crafter = pytest.importorskip("crafter")

from hrc.envs import ground_truth_graph, make_batched  # noqa: E402
from hrc.envs.crafter_oracle import CrafterOracle  # noqa: E402
from hrc.envs.crafter_world import (_Sim, crafter_graph, derive_graph, generated_map,  # noqa: E402
                                    requirement_table)
from hrc.envs.protocol import BatchedWorld  # noqa: E402
from hrc.graphs import GraphError, discoverable_parents  # noqa: E402

SMALL = "crafter:size=24,worlds=2,max_steps=120"


def _parents(g, name):
    return {g.names[p] for p in g.parents[g.index(name)]}


def test_the_pinned_package_is_installed():
    from importlib.metadata import version
    assert version("crafter") == "1.8.3"


def test_derived_graph_on_a_hand_checked_subset():
    g = ground_truth_graph("crafter:goal=collect_stone")
    assert g.goal_name == "collect_stone" and g.n == 17
    # read off data.yaml by hand: a tree needs nothing; a table uses wood; the wood pickaxe uses wood and
    # needs a table nearby; stone and coal need the wood pickaxe; iron the stone pickaxe; diamond the iron one
    assert _parents(g, "collect_wood") == set() and _parents(g, "collect_drink") == set()
    assert _parents(g, "place_table") == {"collect_wood"}
    assert _parents(g, "make_wood_pickaxe") == {"collect_wood", "place_table"}
    assert _parents(g, "collect_stone") == _parents(g, "collect_coal") == {"make_wood_pickaxe"}
    assert _parents(g, "make_stone_pickaxe") == {"collect_wood", "collect_stone", "place_table"}
    assert _parents(g, "collect_iron") == {"make_stone_pickaxe"}
    assert _parents(g, "place_furnace") == {"collect_stone"}
    assert _parents(g, "make_iron_pickaxe") == {"collect_wood", "collect_coal", "collect_iron", "place_table",
                                                 "place_furnace"}
    assert _parents(g, "collect_diamond") == {"make_iron_pickaxe"}
    assert _parents(g, "place_plant") == {"collect_sapling"}
    assert all(t == "and" for t in g.types)     # one producer per requirement in Crafter 1.8.3
    assert ground_truth_graph("crafter").goal_name == "collect_diamond"


def test_discoverable_parents_drop_what_another_parent_implies():
    # a placed table implies wood was collected, so persistent data can never show wood's own edge into
    # the pickaxe; the stone pickaxe's wood and table are implied by the stone (which needed the wood pickaxe)
    d = discoverable_parents(crafter_graph())
    assert _parents(d, "make_wood_pickaxe") == {"place_table"}
    assert _parents(d, "make_stone_pickaxe") == {"collect_stone"}
    assert _parents(d, "collect_stone") == {"make_wood_pickaxe"}
    assert _parents(d, "place_table") == {"collect_wood"}


def test_the_graph_follows_the_table_not_a_typed_list():
    table = requirement_table()
    changed = {**table, "make": {**table["make"], "stone_pickaxe": {**table["make"]["stone_pickaxe"],
                                                                      "nearby": ["table", "furnace"]}}}
    g = derive_graph(changed, goal="collect_iron")
    assert _parents(g, "make_stone_pickaxe") == {"collect_wood", "collect_stone", "place_table", "place_furnace"}
    # a table whose furnace needs the pickaxe that needs the furnace is refused as a cycle
    loop = {**table, "make": {**table["make"], "wood_pickaxe": {**table["make"]["wood_pickaxe"],
                                                                  "nearby": ["table", "furnace"]}}}
    with pytest.raises(GraphError, match="cycle"):
        derive_graph(loop, goal="collect_stone")


def test_the_world_generator_places_no_station():
    # why "a table nearby" is read as place_table: only placing puts one on the map
    names = [None] + list(requirement_table()["materials"])    # the world's material ids
    for seed in (0, 1):
        mats = generated_map(24, seed).materials
        assert np.isin(mats, [names.index("tree"), names.index("grass")]).any()
        assert not np.isin(mats, [names.index("table"), names.index("furnace")]).any()


def test_it_is_a_batched_world_with_crafter_actions():
    w = make_batched(SMALL, 3, seed=0)
    assert isinstance(w, BatchedWorld)
    assert w.n_actions == 17 and w.action_names[5] == "do" and w.ev_names == crafter_graph().names
    assert w.book is None and w.hidden_names == () and w.obs_dim == w.n_features + w.n_subgoals


def test_stepping_reproduces_crafter_env_without_drawing(monkeypatch):
    # same world seed, same actions: the render-free step equals crafter.Env's step for step (the
    # creature order of a despawn is by cell on both sides; Crafter's own follows memory addresses)
    monkeypatch.setattr(crafter.Env, "_balance_object", _Sim._balance_object)
    env = crafter.Env(area=(24, 24), seed=5)
    env.reset()
    sim = _Sim(24, creatures=True)
    sim.generate(hash((5, 1)) % (2**31 - 1))
    drawn = []
    draw = crafter.engine.LocalView.__call__
    monkeypatch.setattr(crafter.engine.LocalView, "__call__", lambda *a, **k: drawn.append(1) or draw(*a, **k))
    rng = np.random.default_rng(5)
    for t in range(200):
        a = int(rng.integers(17))
        _, _, done, info = env.step(a)
        calls = len(drawn)
        sim.step(a)
        assert len(drawn) == calls, "the world drew a picture while stepping"
        assert info["inventory"] == sim._player.inventory and info["achievements"] == sim._player.achievements
        assert tuple(info["player_pos"]) == tuple(sim._player.pos)
        if done:
            break
    assert t > 20


def test_an_ev_turns_on_exactly_when_the_package_counts_the_achievement():
    w = make_batched("crafter:size=32,worlds=2,creatures=off", 2, seed=1)
    oracle = CrafterOracle(w, seed=1)
    goal = w.ev_names.index("make_wood_pickaxe")
    before = [w.inventory(b) for b in range(2)]
    seen_on = set()
    for _ in range(60):
        _, items, _ = w.step(oracle.act(np.arange(2), goal))
        for b in range(2):
            ach, inv = w.achievements(b), w.inventory(b)
            assert items[b].tolist() == [ach[n] > 0 for n in w.ev_names]
            for name in ("collect_wood", "place_table", "make_wood_pickaxe"):
                i = w.ev_names.index(name)
                if items[b, i] and (b, name) not in seen_on:   # the step it turned on
                    seen_on.add((b, name))
                    if name == "collect_wood":
                        assert inv["wood"] == before[b]["wood"] + 1
                    elif name == "place_table":
                        assert inv["wood"] == before[b]["wood"] - 2 and "table" in w.nearby_materials(b)
                    else:
                        assert inv["wood_pickaxe"] == 1 and "table" in w.nearby_materials(b)
            before[b] = inv
    assert {name for _, name in seen_on} == {"collect_wood", "place_table", "make_wood_pickaxe"}


def test_operations_are_do_place_and_make():
    w = make_batched(SMALL, 17, seed=0)
    w.step(np.arange(17))
    ops = {w.action_names[a] for a in np.flatnonzero(w.acted_on_object)}
    assert ops == {a for a in w.action_names if a == "do" or a.startswith(("place_", "make_"))}


def test_same_seed_same_run_and_another_seed_another():
    def run(seed):
        w = make_batched(SMALL, 3, seed=seed)
        rng = np.random.default_rng(0)
        out = [w.obs()]
        for _ in range(80):
            out.append(w.step(rng.integers(17, size=3))[0])
        return np.stack(out), w.get_state()
    (a, sa), (b, sb), (c, _) = run(3), run(3), run(4)
    assert np.array_equal(a, b) and all(np.array_equal(sa[k], sb[k]) for k in sa)
    assert not np.array_equal(a, c)


def test_world_seed_fixes_the_maps_whatever_the_run_seed():
    a = make_batched("crafter:size=24,worlds=3,world_seed=9", 1, seed=0)
    b = make_batched("crafter:size=24,worlds=3,world_seed=9", 1, seed=1)
    assert a.map_seeds == b.map_seeds
    assert make_batched("crafter:size=24,worlds=3", 1, seed=0).map_seeds != make_batched(
        "crafter:size=24,worlds=3", 1, seed=1).map_seeds


def test_a_death_ends_the_episode_and_freezes_the_world():
    w = make_batched(SMALL, 2, seed=0)
    w._sims[1]._player.health = 0     # as a zombie or lava would leave it
    _, items, t = w.step(np.array([0, 0]))
    assert w.dead.tolist() == [False, True]
    assert t.tolist() == [1, w.max_steps]          # the clock every caller reads says: over
    frozen = w.obs()[1].copy()
    _, items2, t2 = w.step(np.array([5, 5]))
    assert np.array_equal(w.obs()[1], frozen) and not w.acted_on_object[1] and t2[1] == w.max_steps + 1
    w.reset(idx=[1])
    assert not w.dead[1] and w.t[1] == 0


def test_observation_is_the_local_semantic_view_inventory_and_evs():
    w = make_batched("crafter:size=24,worlds=1,creatures=off", 1, seed=0)
    obs = w.obs()[0]
    view = obs[: w.view_features].reshape(9, 7, w.n_classes)
    assert (view.sum(axis=2) == 1).all()
    ids = view.argmax(axis=2)
    assert w.class_names[ids[4, 3]] == "player"         # the centre of the 9 x 7 view
    x, y = w.player_pos(0)
    mats = w.materials(0)
    assert ids[0, 0] == mats[x - 4, y - 3]             # a corner, as the semantic map numbers it
    inv = obs[w.view_features + 4: w.view_features + 4 + 16]
    assert inv[w.inventory_names.index("health")] == 1.0 and inv[w.inventory_names.index("wood")] == 0.0
    assert obs[w.n_features:].tolist() == [0.0] * w.n_subgoals


def test_render_draws_crafters_picture_on_request():
    w = make_batched(SMALL, 1, seed=0)
    img = w.render(0)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8 and img.std() > 0


def test_the_oracle_reaches_stone():
    w = make_batched("crafter:size=32,worlds=2,creatures=off", 4, seed=2)
    oracle = CrafterOracle(w, seed=2)
    goal = w.ev_names.index("collect_stone")
    for _ in range(w.max_steps):
        _, items, _ = w.step(oracle.act(np.arange(4), goal))
        if items[:, goal].all():
            break
    # every prerequisite was made on the way, in the order the graph demands
    assert items[:, goal].sum() >= 3


TINY_RUN = ["--env", "crafter:goal=collect_wood,size=16,worlds=1,max_steps=40,creatures=off", "--discovery", "ssd",
            "--seed", "0", "--budget", "2000", "--quiet",
            "--set", "num_envs=4", "--set", "samples_per_iteration=4", "--set", "delta=10",
            "--set", "attempts_per_iteration=24", "--set", "train_chunk_attempts=12", "--set", "eval_episodes=4",
            "--set", "policy.replay_capacity=2000", "--set", "policy.replay_capacity_high=500"]


def test_a_tiny_hrc_run_on_crafter_writes_every_run_file(tmp_path):
    import json

    from hrc.cli import main

    out = tmp_path / "run"
    assert main(["run", *TINY_RUN, "--out", str(out)]) == 0
    assert {"events.jsonl", "curve.csv", "summary.json", "checkpoint"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    # the run knew the world it ran on, and spent probes on it
    assert summary["config"]["env"].startswith("crafter:")
    kinds = [json.loads(line)["kind"] for line in (out / "events.jsonl").read_text().splitlines()]
    assert "InterventionSampled" in kinds and "GraphUpdated" in kinds


def test_the_oracle_gathers_for_the_station_the_make_and_a_spare_before_placing():
    w = make_batched("crafter:size=16,worlds=1,creatures=off", 1, seed=0)
    o = CrafterOracle(w, seed=0)
    spare = {"wood": 1}          # what make_wood_pickaxe uses, held once more when it is reached
    plan = lambda wood, near: o.subtask("make_wood_pickaxe", {"wood": wood}, near, spare)  # noqa: E731
    # a table costs 2 wood, the pickaxe 1, the spare 1: the table is placed only once 4 are held,
    # so placing it never spends what the pickaxe needs
    assert plan(0, set()) == plan(3, set()) == "collect_wood"
    assert plan(4, set()) == "place_table"
    assert plan(1, {"table"}) == "collect_wood" and plan(2, {"table"}) == "make_wood_pickaxe"
    # a collect needs its tool first, and the tool its own chain
    assert o.subtask("collect_stone", {"wood": 0}, set()) == "collect_wood"
    assert o.subtask("collect_stone", {"wood": 1}, {"table"}) == "make_wood_pickaxe"
    assert o.subtask("collect_stone", {"wood_pickaxe": 1}, set()) == "collect_stone"


def test_a_run_records_every_option_resolved_and_no_other_world_is_built_over_the_graph():
    from hrc.envs import make_env, world_args

    family, graph, kw = world_args("crafter:size=24")
    assert family == "crafter" and graph is crafter_graph()
    assert kw == {"goal": "collect_diamond", "max_steps": 250, "size": 24, "world_seed": None, "creatures": "on",
                  "worlds": 16}
    # Crafter has no Gymnasium view: asking for one must fail, not give a synthetic world over Crafter's graph
    with pytest.raises(ValueError, match="no Gymnasium env"):
        make_env("crafter:size=24")


def test_drawing_a_picture_does_not_change_the_game():
    # Crafter's night picture draws noise from the game's random state; render() must leave it as it was
    w = make_batched("crafter:size=24,worlds=1,creatures=off,max_steps=400", 1, seed=4)
    for _ in range(170):
        w.step(np.zeros(1, dtype=np.int64))
    game = w._sims[0]._world
    assert game.daylight < 0.5 and not w.dead[0]          # night: the picture draws its noise
    before = game.random.get_state()
    w.render(0)
    after = game.random.get_state()
    assert before[2] == after[2] and np.array_equal(before[1], after[1])


def test_creatures_off_means_none_at_the_start_and_none_spawn():
    w = make_batched("crafter:size=24,worlds=1,creatures=off", 1, seed=0)
    for _ in range(60):
        w.step(np.zeros(1, dtype=np.int64))          # noop: only the player could be on the map
    assert int(w.occupied(0).sum()) == 1


def test_worlds_zero_generates_a_new_map_at_every_reset():
    w = make_batched("crafter:size=16,worlds=0", 1, seed=0)
    first = w.materials(0).copy()
    w.reset()
    assert w.map_seeds == () and not np.array_equal(first, w.materials(0))
