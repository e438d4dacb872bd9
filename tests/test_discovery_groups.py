"""Indistinguishable subgoals: items one action always makes together are a group, and edges
out of them are scored per group, not as discoverable edges one by one."""

import numpy as np

from hrc.discovery import collect_interventions, get_method
from hrc.discovery.groups import indistinguishable_groups
from hrc.envs import load_recipe_book, make_batched, oracle_controller
from hrc.graphs import discoverable_parents

TWINS = "hrc/data/hard/twin_products.json"


def test_identical_columns_form_a_group_and_unseen_ones_do_not():
    x = np.array([[0, 0, 0, 0, 1], [1, 1, 0, 0, 1], [1, 1, 0, 0, 0]], dtype=np.uint8)
    xn = np.array([[1, 1, 0, 0, 1], [1, 1, 0, 0, 1], [1, 1, 0, 0, 1]], dtype=np.uint8)
    # columns 0 and 1 agree everywhere; 2 and 3 are never on (unseen, not "the same item");
    # column 4 differs from both
    assert indistinguishable_groups(x, xn) == ((0, 1),)
    xn2 = xn.copy()
    xn2[0, 1] = 0      # one row tells them apart
    assert indistinguishable_groups(x, xn2) == ()


def test_the_truth_knows_twins_from_the_recipes():
    book = load_recipe_book(TWINS)
    g = book.subgoal_graph()
    flour, bran, bread = g.index("flour"), g.index("bran"), g.index("bread")
    assert book.twin_groups() == ((flour, bran),)
    assert load_recipe_book("hrc/data/mining.json").twin_groups() == ()
    # flour -> bread is a true edge but no data can tell flour from bran: not discoverable
    assert flour in g.parents[bread]
    assert flour not in discoverable_parents(g, book.twin_groups()).parents[bread]
    assert flour in discoverable_parents(g).parents[bread]          # without twins it would count


def test_discovery_reports_the_group_and_scores_its_edges_per_group():
    w = make_batched(f"recipes:{TWINS}", num_envs=64, seed=0)
    g = w.subgoal_graph
    oracle, rng = oracle_controller(w), np.random.default_rng(0)
    data = collect_interventions(w, oracle, [], 32, 50, rng).data
    data = data.concat(collect_interventions(w, oracle, list(range(g.n)), 32, 50, rng).data)
    r = get_method("ssd").fit(data)
    flour, bran, bread = g.index("flour"), g.index("bran"), g.index("bread")
    assert r.groups == ((flour, bran),)
    assert r.to_dict()["groups"] == [["flour", "bran"]]
    # identical columns: whichever twin the fit names, bread's flour parent is never told apart
    twins = w.book.twin_groups()
    cmp = r.compare(g, twins)
    assert cmp["discoverable"]["shd"] == 0
    assert cmp["groups"] == [{"group": ["flour", "bran"], "children_true": ["bread"],
                              "children_estimated": ["bread"], "missing": 0, "extra": 0}]
    # scoring the twins one by one (no twins given) charges an edge no data can decide
    # (on this seed SSD names bran: one missing + one extra edge for a coin the data cannot flip)
    named = set(r.graph.parents[bread]) & {flour, bran}
    assert len(named) == 1
    assert r.compare(g)["discoverable"]["shd"] == (0 if flour in named else 2)


def test_a_twin_of_an_intervened_member_counts_as_held():
    # IS = {grain, salt, flour}: bran was made with flour in every row, so whichever twin the fit
    # names as bread's parent, bread is reachable, and its hierarchy parent is the twin in IS
    w = make_batched(f"recipes:{TWINS}", num_envs=64, seed=0)
    g = w.subgoal_graph
    grain, salt, flour, bran, bread = (g.index(n) for n in ("grain", "salt", "flour", "bran", "bread"))
    oracle, rng = oracle_controller(w), np.random.default_rng(0)
    data = collect_interventions(w, oracle, [], 32, 50, rng).data
    data = data.concat(collect_interventions(w, oracle, list(range(g.n)), 32, 50, rng).data)
    r = get_method("ssd").fit(data)
    assert bran in r.graph.parents[bread]        # on this seed the fit names the twin outside IS
    held = {grain, salt, flour}
    assert bread in r.reachable(held)
    assert set(r.held_parents(bread, held)) == {flour, salt}
    # without the group, bread would wait for an intervention on bran that only repeats flour's rows
    from dataclasses import replace
    assert bread not in replace(r, groups=()).reachable(held)
    assert bread in r.reachable(held | {bran}) and r.held_parents(bread, held | {bran}) == tuple(sorted((bran, salt)))


def test_a_twin_of_a_source_is_a_source():
    from hrc.discovery.groups import with_held_twins
    assert with_held_twins({0, 3}, ((1, 2), (3, 4))) == {0, 3, 4}
    assert with_held_twins({0}, ((1, 2),)) == {0}              # a group with no source stays out
    assert with_held_twins(set(), ((1, 2),)) == frozenset()


def test_the_loop_finds_bread_without_intervening_on_the_twin():
    # IS = {grain, salt, flour}: bran is on in every row flour is, so it is a source too and the
    # rows stay clean; bread is found in flour's own sampling and the loop never intervenes on bran
    from hrc.engine import HRCConfig, HRCEngine
    eng = HRCEngine(HRCConfig(env=f"recipes:{TWINS}", discovery="ssd", rule="oracle-hybrid", seed=0,
                              budget=200_000))
    while not eng.finished and eng.names.index("bread") not in eng.state.hierarchy:
        eng.step()
    assert [eng.names[i] for i in eng.state.intervened] == ["grain", "salt", "flour"]
