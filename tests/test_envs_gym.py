"""Gymnasium envs, spec strings, the oracle controller and the envs CLI."""

from __future__ import annotations

import argparse
import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hrc.envs  # noqa: F401  (registers the ids)
from hrc.envs import (ENV_SPECS, builtin_book, ground_truth_graph, make_batched, make_env, oracle_controller,
                      parse_env_spec)
from hrc.envs import cli as envs_cli
from hrc.graphs import load_graph

REGISTERED = ["hrc/Minecraft2D-v0", "hrc/MiniCraft-v0", "hrc/CraftingWorld-v0", "hrc/SubgoalGraph-v0"]


@pytest.mark.parametrize("env_id", REGISTERED)
def test_check_env_passes_with_warnings_as_errors(env_id):
    for render_mode in (None, "rgb_array"):
        env = gym.make(env_id, render_mode=render_mode)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
        env.close()
        env.close()  # closing twice is fine


@pytest.mark.parametrize("spec", ["minecraft", "minicraft", "tree:b=2,d=3", "semi-er:n=20,c=0.5"])
def test_unwrapped_exposes_graph_names_and_world(spec):
    env = make_env(spec)
    u = env.unwrapped
    assert u.ev_names == u.subgoal_graph.names and u.world.num_envs == 1
    obs, info = env.reset(seed=0)
    assert set(info) >= {"ev", "items"} and info["ev"].dtype == np.int64 and info["ev"][-1] == -1
    assert info["ev"].shape == (len(u.ev_names) + 1,) and info["items"].dtype == bool
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32


def test_reward_iff_goal_and_termination_rules():
    env = make_env("minicraft")
    rng = np.random.default_rng(0)
    goal = env.unwrapped.goal
    for episode in range(30):
        obs, info = env.reset(seed=episode)
        while True:
            obs, r, term, trunc, info = env.step(int(rng.integers(0, 6)))
            assert (r == 1.0) == bool(info["items"][goal]) == term  # reward exactly when the goal is held
            assert "under" in info and (info["under"] is None or info["under"] in builtin_book("minicraft").object_names)
            if term or trunc:
                break
        if trunc:
            assert env.unwrapped.world.t[0] == 60  # Mini-Craft's step limit
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(0)


def test_oracle_in_the_gym_env_gets_reward_one():
    env = make_env("minecraft", goal="diamond")
    u = env.unwrapped
    oracle = oracle_controller(u.world)
    env.reset(seed=5)
    total, steps = 0.0, 0
    while True:
        a = int(oracle.act([0], u.goal)[0])
        _, r, term, trunc, _ = env.step(a)
        total, steps = total + r, steps + 1
        if term or trunc:
            break
    assert term and total == 1.0 and steps <= 100


def test_same_seed_same_episode_in_gym():
    def episode(seed):
        env = make_env("minecraft")
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        out = [np.concatenate([obs, info["ev"]])]
        for _ in range(100):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out.append(np.concatenate([obs, info["ev"]]))
            if term or trunc:
                break
        return np.stack(out)
    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3)[0], episode(4)[0])


def test_batched_and_single_env_agree():
    """The gym env and a batched world of one, same layout and actions, give the same observations."""
    env = make_env("minecraft")
    obs, _ = env.reset(seed=8)
    world = make_batched("minecraft", 1, seed=0)
    world.set_state(env.unwrapped.get_state())
    np.testing.assert_array_equal(world.obs()[0], obs)
    rng = np.random.default_rng(8)
    for _ in range(99):
        a = int(rng.integers(0, 6))
        obs, _, term, trunc, info = env.step(a)
        wobs, items, _ = world.step(np.array([a]))
        np.testing.assert_array_equal(wobs[0], obs)
        np.testing.assert_array_equal(items[0], info["items"])
        if term or trunc:
            break


def test_reset_from_a_stored_state_and_bad_options():
    env = make_env("minecraft")
    env.reset(seed=1)
    for a in (0, 1, 4, 5):
        env.step(a)
    state = env.unwrapped.get_state()
    obs, info = env.reset(options={"state": state})
    assert env.unwrapped.world.t[0] == 4
    with pytest.raises(ValueError, match="unknown reset option 'layout'"):
        env.reset(options={"layout": "task"})


def test_render_rgb_array():
    env = make_env("minecraft", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[1] >= 10 * 32  # 10 cells of 32 pixels
    env.step(0)
    assert not np.array_equal(env.render(), frame)  # at least the step counter changed (0/100 -> 1/100)
    syn = make_env("tree:b=2,d=3", render_mode="rgb_array")
    syn.reset(seed=0)
    assert syn.render().shape[2] == 3
    plain = make_env("minicraft")
    plain.reset(seed=0)
    assert plain.render() is None  # no render_mode: nothing drawn


# ----------------------------------------------------------------- oracle
@pytest.mark.parametrize("layout", ["full", "task"])
def test_oracle_reaches_every_mining_item_within_the_step_limit(layout):
    book = builtin_book("mining")
    n_worlds = 200  # 200 random layouts and start cells per item
    for item in range(len(book.items)):
        w = make_batched("minecraft", n_worlds, seed=100 + item, layout=layout, goal=item)
        oracle = oracle_controller(w)
        reached = np.zeros(n_worlds, dtype=bool)
        for _ in range(w.max_steps):
            _, items, _ = w.step(oracle.act(np.arange(n_worlds), item))
            reached |= items[:, item]
        assert reached.all(), f"{book.items[item]}: {int((~reached).sum())} worlds missed it ({layout})"


def test_oracle_targets_per_world_and_minicraft():
    w = make_batched("minicraft", 50, seed=0)
    oracle = oracle_controller(w)
    targets = np.arange(50) % 4
    for _ in range(60):
        w.step(oracle.act(np.arange(50), targets))
    assert w.items[np.arange(50), targets].all()


@pytest.mark.parametrize("spec", ["tree:b=3,d=4,noise=0", "semi-er:n=80,c=0.5,noise=0", "semi-er:n=80,c=1,types=or,noise=0"])
def test_synthetic_oracle_never_wastes_an_action_without_noise(spec):
    w = make_batched(spec, 4, seed=0)
    oracle = oracle_controller(w)
    g = w.subgoal_graph
    plan = int(oracle.plans[g.goal].sum())  # the goal and the ancestors it needs
    for _ in range(plan):
        w.step(oracle.act(np.arange(4), g.goal))
    assert w.items[:, g.goal].all() and (w.items.sum(1) == plan).all()
    assert plan <= len(g.ancestors(g.goal)) + 1


def test_synthetic_oracle_with_noise():
    w = make_batched("semi-er:n=50,c=0.5", 64, seed=0)
    oracle = oracle_controller(w)
    for _ in range(w.max_steps):
        w.step(oracle.act(np.arange(64), w.subgoal_graph.goal))
    assert w.items[:, w.subgoal_graph.goal].all()


# ----------------------------------------------------------------- specs
def test_spec_parsing_and_errors():
    assert parse_env_spec("tree:b=3,d=4").params == {"b": 3, "d": 4}
    es = parse_env_spec("semi-er:n=50,c=0.5,seed=2,types=and")
    assert es.kind == "semi-er" and es.params == {"n": 50, "c": 0.5, "seed": 2, "types": "and"}
    assert parse_env_spec("graph:/x/y.json,goal=g").params == {"path": "/x/y.json", "goal": "g"}
    with pytest.raises(ValueError, match="valid kinds: minecraft, minicraft, recipes, tree, semi-er, graph"):
        parse_env_spec("atari")
    with pytest.raises(ValueError, match="unknown option 'z' for tree"):
        parse_env_spec("tree:b=3,z=1")
    with pytest.raises(ValueError, match="expected key=value"):
        parse_env_spec("tree:b")
    with pytest.raises(ValueError, match="needs a file path"):
        parse_env_spec("graph:")
    with pytest.raises(ValueError, match="unknown goal 'gem'"):
        make_batched("minecraft:goal=gem")
    with pytest.raises(ValueError, match="unknown option 'colour'"):
        make_batched("minecraft", colour="red")
    assert [s for s, _, _ in ENV_SPECS][:2] == ["minecraft", "minicraft"]


def test_recipes_and_graph_files(tmp_path):
    book_path = tmp_path / "book.json"
    book_path.write_text(json.dumps(builtin_book("minicraft").to_dict()), encoding="utf-8")
    env = make_env(f"recipes:{book_path},goal=pickaxe")
    assert env.unwrapped.subgoal_graph.goal_name == "pickaxe"
    graph_path = tmp_path / "g.json"
    from hrc.graphs import save_graph
    save_graph(ground_truth_graph("tree:b=2,d=3"), graph_path)
    env = make_env(f"graph:{graph_path}")
    assert env.unwrapped.subgoal_graph == load_graph(graph_path)


# ----------------------------------------------------------------- CLI
def _run_cli(argv):
    parser = argparse.ArgumentParser(prog="hrc")
    envs_cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_envs_and_graph(tmp_path, capsys):
    assert _run_cli(["envs"]) == 0
    out = capsys.readouterr().out
    assert "hrc/Minecraft2D-v0" in out and "tree:b=3,d=4" in out and "iron pickaxe" in out
    assert _run_cli(["envs", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["spec"] == "minecraft" and "iron" in rows[0]["goals"]
    for ext in (".json", ".graphml", ".dot"):
        out_file = tmp_path / f"g{ext}"
        assert _run_cli(["graph", "--env", "minecraft", "--goal", "diamond", "--out", str(out_file)]) == 0
        assert out_file.stat().st_size > 0
    g = load_graph(tmp_path / "g.json")
    assert g == builtin_book("mining").subgoal_graph("diamond")
    with pytest.raises(ValueError, match="unknown goal"):
        _run_cli(["graph", "--env", "minecraft", "--goal", "gem", "--out", str(tmp_path / "x.json")])


def test_oracle_uses_an_or_recipe(tmp_path):
    # "plank" can come from wood at the bench or from stone at the bench: an OR node.
    book = {"name": "or-book", "grid": {"height": 7, "width": 7}, "max_steps": 60, "goal": "box",
            "objects": [{"name": "tree", "kind": "resource", "count": 1},
                        {"name": "rock", "kind": "resource", "count": 1},
                        {"name": "bench", "kind": "station", "count": 1}],
            "items": ["wood", "stone", "plank", "box"],
            "recipes": [{"item": "wood", "op": "pickup", "at": "tree", "requires": []},
                        {"item": "stone", "op": "pickup", "at": "rock", "requires": []},
                        {"item": "plank", "op": "transform", "at": "bench", "requires": ["wood"]},
                        {"item": "plank", "op": "transform", "at": "bench", "requires": ["stone"]},
                        {"item": "box", "op": "transform", "at": "bench", "requires": ["plank"]}]}
    path = tmp_path / "or.json"
    path.write_text(json.dumps(book), encoding="utf-8")
    w = make_batched(f"recipes:{path}", 64, seed=0)
    g = w.subgoal_graph
    assert g.types[g.index("plank")] == "or"
    oracle = oracle_controller(w)
    assert oracle.plans[g.index("box")].sum() == 3  # box, plank and one of wood/stone (not both)
    for _ in range(w.max_steps):
        w.step(oracle.act(np.arange(64), g.goal))
    assert w.items[:, g.goal].all()
    assert make_batched("semi-er:n=20,c=0.5", 1, graph_seed=3).subgoal_graph == \
        make_batched("semi-er:n=20,c=0.5,seed=3", 1).subgoal_graph


def test_sprites_are_drawn_for_every_builtin_name_and_saved(tmp_path):
    from PIL import Image

    from hrc.envs.sprites import PICTURES, SIZE, save_sprites, sprite
    for name in ("mining", "minicraft"):
        book = builtin_book(name)
        missing = [n for n in book.items + book.object_names if n not in PICTURES]
        assert not missing, f"no drawing for {missing}"  # the fallback gem is for user books only
    assert sprite("mystery item").shape == (SIZE, SIZE, 3)
    assert not np.array_equal(sprite("mystery item"), sprite("other item"))  # colour from the name
    paths = save_sprites(tmp_path)
    assert len(paths) == len(PICTURES) + 1  # every picture plus the agent
    assert Image.open(paths[0]).size == (4 * SIZE, 4 * SIZE)
