"""Intervention sampling on the real batched worlds, and discovery on what it collects."""

import numpy as np
import pytest

from hrc.discovery import collect_interventions, get_method
from hrc.envs import make_batched, oracle_controller
from hrc.graphs import discoverable_parents


def collect(world, iv, seed=0, **kw):
    kw.setdefault("n_samples", 32)
    kw.setdefault("delta", 20)
    return collect_interventions(world, oracle_controller(world), iv, rng=np.random.default_rng(seed), **kw)


def test_minecraft_random_play_finds_only_the_roots():
    # HRC's first iteration on 2D-Minecraft: IS = {}, pure random play. Wood and stone are
    # children of A; random play sometimes makes a stick after picking wood, and the
    # stick must NOT be declared a child of A (wood is not intervened).
    w = make_batched("minecraft", num_envs=64, seed=1)
    c = collect(w, [], n_samples=256, delta=50)
    assert c.probes["reach"] == 0 and c.probes["exploration"] > 0
    stick = w.subgoal_graph.index("stick")
    assert c.data.activations()[stick] > 0       # the trap is really in the data
    for method in ("ssd", "ssd-l0"):
        r = get_method(method).fit(c.data)
        assert r.edges() == [("A", "stone"), ("A", "wood")], method
        assert stick not in r.found


def test_collector_counts_probes_and_keeps_object_transitions():
    w = make_batched("minicraft", num_envs=16, seed=0)
    c = collect(w, [w.subgoal_graph.index("pickaxe")], n_samples=16, delta=10, chain=1)
    assert c.trajectories == 16 and c.failed == 0
    assert c.probes["reach"] > 0
    # exploration probes = delta per trajectory (the episode is long enough), kept ⊆ explored
    assert c.probes["exploration"] == 16 * 10
    assert 0 < c.kept <= c.probes["exploration"]
    assert c.data.intervened == frozenset({w.subgoal_graph.index("pickaxe")})
    # every kept row starts with the pickaxe held: recorded only after the intervention
    assert c.data.x_t[:, w.subgoal_graph.index("pickaxe")].all()


def test_collector_is_deterministic_and_validates():
    w = make_batched("minicraft", num_envs=8, seed=0)
    a = collect(w, [0, 1], seed=3)
    b = collect(w, [0, 1], seed=3)
    assert (a.data.x_t == b.data.x_t).all() and (a.data.action == b.data.action).all()
    assert a.probes == b.probes
    with pytest.raises(ValueError, match="out of range"):
        collect(w, [9])
    with pytest.raises(ValueError, match="n_samples"):
        collect(w, [0], n_samples=0)
    with pytest.raises(ValueError, match="Generator"):
        collect_interventions(w, oracle_controller(w), [0], 4, 4, rng=0)


def test_replay_records_trajectories():
    w = make_batched("minicraft", num_envs=4, seed=0)
    c = collect(w, [2], n_samples=4, delta=5, record=2)
    assert len(c.replay) == 2 and c.replay[0]["target"] == "pickaxe"
    steps = c.replay[0]["steps"]
    assert steps[0]["phase"] == "reach" and steps[-1]["phase"] == "explore" and "agent" in steps[0]


def synthetic_data(spec, n_samples=64):
    w = make_batched(spec, num_envs=64, seed=0)
    g = w.subgoal_graph
    data = collect(w, [], n_samples=n_samples).data.concat(collect(w, range(g.n), n_samples=n_samples, seed=1).data)
    return g, data


@pytest.mark.parametrize("method", ["ssd", "ssd-l0"])
def test_synthetic_tree_recovers_the_graph(method):
    # noisy synthetic A-SCM (ρ = 0.1) over the b=2, d=4 tree, every node intervened: in a
    # tree every edge is discoverable, so the whole true graph must come back
    g, data = synthetic_data("tree:b=2,d=4,noise=0.1")
    r = get_method(method).fit(data)
    assert set(r.graph.edges) == set(g.edges)
    assert r.found == frozenset(range(g.n))


def test_exact_l0_recovers_a_mixed_semi_er_graph():
    # mixed AND/OR semi-ER graph with an OR node of six parents (x10): the exact L0 search
    # finds exactly the discoverable graph. (The L1 relaxation does not: an additive
    # logistic model explains "any of six parents" by their common ancestor x0 — the gap
    # the exact solver closes, docs/method.md §6.)
    g, data = synthetic_data("semi-er:n=12,c=1,seed=2,noise=0.1")
    r = get_method("ssd-l0").fit(data)
    assert set(r.graph.edges) == set(discoverable_parents(g).edges)
    assert r.graph.types[g.index("x10")] == "or" and r.graph.types[g.index("x6")] == "and"


AND3 = "recipes:hrc/data/hard/and3_branches.json"


def test_three_parent_and_across_branches_is_discovered_by_default():
    # lantern = AND(plank, brick, glass), each parent on its own branch. The default growing
    # chain holds all three together before random steps make a lantern; holding at most two
    # (chain=2) never makes one, so its parents cannot be found.
    w = make_batched(AND3, num_envs=64, seed=0)
    g = w.subgoal_graph
    every = list(range(g.n))
    data = collect(w, [], n_samples=32, delta=50).data
    full = data.concat(collect(w, every, n_samples=32, delta=50, seed=1).data)
    two = data.concat(collect(w, every, n_samples=32, delta=50, seed=1, chain=2).data)
    lantern = g.index("lantern")
    want = {g.index(p) for p in ("plank", "brick", "glass")}
    assert set(get_method("ssd").fit(full).graph.parents[lantern]) == want
    assert lantern not in get_method("ssd").fit(two).found     # the failure the default fixes


def test_one_segment_holds_any_number_of_interventions():
    # the engine's plan: one segment with every IS member achieved in turn, then Δ random
    # steps; with the oracle every trajectory holds all three parents when exploring starts
    from hrc.sampling.sampler import ControllerReacher, sample_plans

    w = make_batched(AND3, num_envs=16, seed=0)
    g = w.subgoal_graph
    seg = tuple(g.index(p) for p in ("plank", "brick", "glass"))
    out = sample_plans(w, ControllerReacher(w, oracle_controller(w), np.random.default_rng(0)), [[seg]] * 16, 5)
    assert out.trajectories == 16 and out.reached_all == 16 and out.failed == 0
    assert out.explore_probes == 16 * 5
    assert out.x_t[:, list(seg)].all()       # every kept row has the three held
