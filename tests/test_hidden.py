"""Hidden EVs: marginalisation, the world option, the comparison, and a run that still reaches its goal."""

import numpy as np
import pytest

from hrc.envs import make_batched, oracle_controller
from hrc.envs.specs import ground_truth_graph, hidden_truth
from hrc.graphs import AND, OR, GraphError, SubgoalGraph, discoverable_parents
from hrc.graphs.hidden import choose_hidden, hidden_comparison, marginalise


def g(edges, goal, types):
    names = sorted({n for e in edges for n in e if n != "A"})
    return SubgoalGraph.from_edges(names, edges, goal, types)


def parents(m, node):
    return sorted(m.graph.names[p] for p in m.graph.parents[m.graph.index(node)])


def typ(m, node):
    return m.graph.types[m.graph.index(node)]


# ----------------------------------------------------------------- marginalisation, by hand
def test_and_hidden_into_and_child_takes_its_parents():
    # c = h ∧ s, h = a ∧ b  =>  c = a ∧ b ∧ s, exactly
    m = marginalise(g([("a", "h"), ("b", "h"), ("h", "c"), ("s", "c")], "c", AND), ["h"])
    assert parents(m, "c") == ["a", "b", "s"] and typ(m, "c") == AND
    assert m.inexact == {} and m.graph.names == ("a", "b", "c", "s")  # EV order kept, h gone
    assert set(m.marginal_edges) == {("a", "c"), ("b", "c")}
    assert set(m.lost_edges) == {("a", "h"), ("b", "h"), ("h", "c")}
    assert m.via[("a", "c")] == ("h",)


def test_or_hidden_into_or_child_takes_its_parents():
    # c = h ∨ s, h = a ∨ b  =>  c = a ∨ b ∨ s, exactly
    m = marginalise(g([("a", "h"), ("b", "h"), ("h", "c"), ("s", "c")], "c", OR), ["h"])
    assert parents(m, "c") == ["a", "b", "s"] and typ(m, "c") == OR and m.inexact == {}


def test_or_hidden_into_and_child_is_not_expressible_and_keeps_the_child_type():
    # c = s ∧ (a ∨ b): an AND of ORs. Edges exact (a, b, s all flip c), type kept AND (stricter), noted
    m = marginalise(g([("a", "h"), ("b", "h"), ("h", "c"), ("s", "c")], "c", {"h": OR, "c": AND}), ["h"])
    assert parents(m, "c") == ["a", "b", "s"] and typ(m, "c") == AND
    assert "c" in m.inexact and "AND of ORs" in m.inexact["c"]
    assert m.forms["c"] == "(a ∧ s) ∨ (b ∧ s)"


def test_and_hidden_into_or_child_alone_becomes_and():
    # c = h (OR with one parent), h = a ∧ b  =>  c = a ∧ b: retyped AND, exact
    m = marginalise(g([("a", "h"), ("b", "h"), ("h", "c")], "c", {"h": AND, "c": OR}), ["h"])
    assert parents(m, "c") == ["a", "b"] and typ(m, "c") == AND and m.inexact == {}
    # with another OR parent s: c = s ∨ (a ∧ b), an OR of ANDs: kept OR over a, b, s and noted
    m2 = marginalise(g([("a", "h"), ("b", "h"), ("h", "c"), ("s", "c")], "c", {"h": AND, "c": OR}), ["h"])
    assert parents(m2, "c") == ["a", "b", "s"] and typ(m2, "c") == OR and "OR of ANDs" in m2.inexact["c"]


def test_hidden_root_drops_from_and_child_and_frees_or_child():
    # h is a child of A (always achievable): c = h ∧ s => c = s; d = h ∨ s => d is always true (a root)
    base = [("A", "h"), ("A", "s"), ("h", "c"), ("s", "c"), ("h", "d"), ("s", "d"), ("c", "e"), ("d", "e")]
    m = marginalise(g(base, "e", {"c": AND, "d": OR}), ["h"])
    assert parents(m, "c") == ["s"] and parents(m, "d") == []
    assert ("A", "d") in m.marginal_edges and m.via[("A", "d")] == ("h",)


def test_chains_of_hidden_nodes_compose():
    # a -> h1 -> h2 -> c (all AND), s -> h2: c = a ∧ s
    m = marginalise(g([("a", "h1"), ("h1", "h2"), ("s", "h2"), ("h2", "c")], "c", AND), ["h1", "h2"])
    assert parents(m, "c") == ["a", "s"] and set(m.via[("a", "c")]) == {"h1", "h2"}


def test_nothing_hidden_is_the_identity_and_the_goal_cannot_be_hidden():
    full = ground_truth_graph("minecraft", goal="iron")
    assert marginalise(full, []).graph == full
    with pytest.raises(GraphError, match="final goal 'iron' cannot be hidden"):
        marginalise(full, ["iron"])
    with pytest.raises(ValueError, match="final goal 'iron' cannot be hidden"):
        make_batched("minecraft:goal=iron,hidden=stick+iron")


def test_mining_stick_hidden():
    # stone pickaxe = stick ∧ stone, stick = wood  =>  stone pickaxe = wood ∧ stone; iron pickaxe = wood ∧ iron
    m = hidden_truth("minecraft", goal="iron", hidden="stick")
    assert parents(m, "stone pickaxe") == ["stone", "wood"] and parents(m, "iron pickaxe") == ["iron", "wood"]
    assert m.hidden == ("stick",) and m.graph.n == 17


# ----------------------------------------------------------------- the world option
def test_fraction_rounds_half_up_is_seeded_and_nested():
    full = ground_truth_graph("minecraft", goal="iron")  # 18 items: 17 may be hidden
    ten, twenty = choose_hidden(full, 0.1, 5), choose_hidden(full, 0.2, 5)
    assert len(ten) == 2 and len(twenty) == 3          # ⌊1.7 + ½⌋ = 2, ⌊3.4 + ½⌋ = 3
    assert set(ten) <= set(twenty)                      # one permutation per seed: sets grow with the fraction
    assert choose_hidden(full, 0.2, 5) == twenty        # same seed, same set
    assert full.goal not in twenty
    assert {choose_hidden(full, 0.2, s) for s in range(8)} != {twenty}  # the seed matters
    with pytest.raises(ValueError, match="fraction must lie in"):
        choose_hidden(full, 1.5, 0)
    with pytest.raises(ValueError, match="unknown subgoal 'plank'"):
        make_batched("minecraft:hidden=plank")


def test_hidden_items_leave_every_ev_vector_and_observation():
    w = make_batched("minecraft:goal=iron,hidden=stick+coal", 8, seed=0)
    inner = w.inner
    full = inner.subgoal_graph
    keep = [i for i, n in enumerate(full.names) if n not in ("stick", "coal")]
    assert w.ev_names == tuple(full.names[i] for i in keep) and w.n_subgoals == 16
    assert w.obs_dim == inner.obs_dim - 2
    oracle = oracle_controller(w)
    obs = w.reset()
    for _ in range(60):  # the oracle makes stick and coal (hidden) on the way to iron
        obs, items, _ = w.step(oracle.act(np.arange(8), np.full(8, w.goal)))
        inner_obs = inner.obs()
        cols = list(range(inner.n_features)) + [inner.n_features + i for i in keep]
        assert np.array_equal(obs, inner_obs[:, cols])
        assert np.array_equal(items, inner.items[:, keep]) and np.array_equal(w.ev()[:, :-1], items)
    assert inner.items[:, full.index("stick")].all() and items[:, w.goal].any()  # the world still holds it
    # the synthetic world: the observation is the item bits, so one column per visible node
    s = make_batched("tree:b=2,d=3,hidden=x2", 4, seed=0)
    assert s.obs_dim == 6 and "x2" not in s.ev_names and s.ev().shape == (4, 7)


def test_discovery_data_and_the_comparison_use_the_visible_subgoals():
    from hrc.discovery import get_method
    from hrc.discovery.collect import collect_interventions

    w = make_batched("minecraft:goal=iron,layout=task,hidden=stick", 16, seed=0)
    c = collect_interventions(w, oracle_controller(w), [0, 1], 8, 20, np.random.default_rng(0))
    assert c.data.names == w.ev_names and "stick" not in c.data.names and c.data.x_t.shape[1] == 17
    res = get_method("ssd").fit(c.data, goal=w.goal)
    cmp = res.compare(w.subgoal_graph, full=w.full_graph)
    assert set(cmp) == {"true", "marginalised", "discoverable"}
    # against the full truth the edges through stick always count: they can never be found
    assert {("wood", "stick"), ("stick", "stone pickaxe")} <= {tuple(e) for e in cmp["true"]["missing_edges"]}


def test_hidden_comparison_of_the_marginalised_graph_itself():
    m = hidden_truth("minecraft", goal="iron", hidden="stick+stone pickaxe")
    est = m.graph.edge_names(include_action=True)
    cmp = hidden_comparison(est, m)
    assert cmp["marginalised"]["shd"] == 0  # the marginalised truth is the best reachable estimate
    lost = [e for e in m.lost_edges if e[0] != "A"]
    marg = [e for e in m.marginal_edges if e[0] != "A"]
    assert cmp["true"]["missing"] == len(lost) and cmp["true"]["extra"] == len(marg) > 0
    disc = discoverable_parents(m.graph)
    assert cmp["discoverable"]["shd"] == len(set(m.graph.edges) - set(disc.edges))


def test_the_hidden_set_follows_the_seed_not_the_rule():
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.policies import PolicyConfig

    small = PolicyConfig(replay_capacity=1_000, replay_capacity_high=1_000)
    sets = {rule: HRCEngine(HRCConfig(env="minecraft:goal=iron,hidden=0.2", rule=rule, seed=3, num_envs=2,
                                      policy=small)).world.hidden_names for rule in ("random", "hybrid")}
    assert sets["random"] == sets["hybrid"] == hidden_truth("minecraft:goal=iron,hidden=0.2", 3).hidden


# ----------------------------------------------------------------- the loop on a hidden world
def test_small_synthetic_run_with_one_hidden_node_reaches_the_goal():
    from hrc.engine import GraphUpdated, HRCConfig, HRCEngine
    from hrc.engine.config import RankingConfig
    from hrc.policies import PolicyConfig

    # x0 -> x2 -> x6 (goal) with x2 hidden: the agent sees x0 -> x6 and must activate x2 unseen
    cfg = HRCConfig(env="tree:b=2,d=3,types=and,hidden=x2", discovery="ssd", rule="hybrid", seed=3, budget=40_000,
                    num_envs=16, samples_per_iteration=32, delta=20, attempts_per_iteration=200,
                    train_chunk_attempts=100, eval_episodes=16, ranking=RankingConfig(rollouts=32), goal_extra_attempts=200,
                    policy=PolicyConfig(replay_capacity=20_000, replay_capacity_high=5_000))
    eng = HRCEngine(cfg)
    events = eng.run("end")
    assert events[-1].reason == "goal controllable"
    assert ("x0", "x6") in eng.state.edges  # the marginalised edge, found by SSD
    last = [e for e in events if isinstance(e, GraphUpdated)][-1]
    # against the full truth the hidden x2's edges stay missing; against the marginalised truth they do not count
    assert last.shd_true["shd"] > last.shd_marginalised["shd"]
    assert any("x2" in n for n in last.hidden_notes)


# ----------------------------------------------------------------- the app's truth pane
def test_truth_pane_greys_hidden_nodes_and_dashes_marginalised_edges():
    from app.views import graph_view as G
    from app.views import hidden_style as HS
    from app.views.vis_elements import vis_edge_dict, vis_node_dict

    m = hidden_truth("minecraft", goal="iron", hidden="stick")
    view = HS.with_hidden(G.overlay_view(m.graph, discoverable_parents(m.graph), [], show="truth"), m)
    hidden_nodes = [n for n in view.nodes if n.role == HS.HIDDEN_ROLE]
    assert [n.name for n in hidden_nodes] == ["stick"]
    status = {(e.source, e.target): e.status for e in view.edges}
    assert status[("wood", "stick")] == status[("stick", "stone pickaxe")] == HS.LOST  # the true edges of stick
    # stands for wood -> stick -> stone pickaxe; nothing was discovered, and the truth pane marks a true edge
    # "correct" only once it is discovered, so the marginalised edge is still missing
    assert status[("wood", "stone pickaxe")] == "marginal:missing:stick"
    # the markers survive the cache key, and the drawing greys / dashes exactly those
    again = G.view_from_key(view.key())
    stick = HS.node_dict(vis_node_dict, next(n for n in again.nodes if n.name == "stick"), 0, 0, False)
    assert stick["color"]["background"] == HS.GREY and stick["label"] == "stick (hidden)"
    marg = HS.edge_dict(vis_edge_dict, next(e for e in again.edges if e.status.startswith("marginal")), False)
    assert marg["dashes"] == [12, 6] and "through hidden stick" in marg["title"]
    plain = next(e for e in again.edges if e.status == "missing")  # nothing discovered: every visible true edge is missing
    assert HS.edge_dict(vis_edge_dict, plain, False) == vis_edge_dict(plain, False)  # others untouched


def test_resumed_hidden_run_continues_exactly(tmp_path):
    from hrc.engine import HRCEngine
    from tests.engine_fixtures import small, stream

    # the hidden set is drawn again from the config's seed on load: nothing new to checkpoint
    cfg = small(env="tree:b=2,d=3,types=and,hidden=0.2", budget=8_000)
    whole = HRCEngine(cfg)
    whole.run("end")
    part = HRCEngine(cfg)
    part.run("iteration")
    part.step()
    part.save(tmp_path / "ck")
    resumed = HRCEngine.load(tmp_path / "ck")
    assert resumed.world.hidden_names == whole.world.hidden_names and len(whole.world.hidden_names) == 1
    resumed.run("end")
    assert stream(resumed.events) == stream(whole.events)


@pytest.mark.slow
def test_app_live_run_with_a_hidden_subgoal_greys_it_in_the_truth_pane():
    from pathlib import Path

    from streamlit.testing.v1 import AppTest

    main = str(Path(__file__).resolve().parent.parent / "app" / "main.py")
    at = AppTest.from_file(main, default_timeout=90).run()
    at.selectbox(key="ex_world").set_value("Synthetic tree").run()
    at.number_input(key="ex_tree_d").set_value(3).run()
    at.text_input(key="ex_hidden").set_value("x2").run()
    at.button(key="btn_step").click().run()
    at.button(key="btn_step").click().run()
    assert not at.exception, at.exception
    live = at.session_state["explore_live"]
    assert live.engine.world.hidden_names == ("x2",) and "x2" not in live.engine.names
    assert live.events[1]["kind"] == "GraphUpdated" and live.events[1]["hidden"] == ["x2"]
    pages = [el.proto.srcdoc for el in at.get("iframe") if getattr(el.proto, "srcdoc", "")]
    assert any("x2 (hidden)" in p for p in pages)  # the hidden node is drawn, greyed, in the truth pane (side by side, the default view)
