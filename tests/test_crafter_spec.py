"""The ``crafter`` spec without the crafter package: parsing, option checks, the missing-extra message,
and the graph derivation rules on hand-made requirement tables (docs/crafter.md)."""

from __future__ import annotations

import sys

import pytest

from hrc.envs import crafter_world
from hrc.envs.crafter_world import derive_graph
from hrc.envs.specs import KINDS, check_env_options, parse_env_spec
from hrc.graphs import GraphError


def test_the_spec_parses_with_every_option():
    es = parse_env_spec("crafter:goal=collect_stone,max_steps=200,size=32,world_seed=3,creatures=off,worlds=4")
    assert "crafter" in KINDS
    assert es.kind == "crafter"
    assert es.params == {"goal": "collect_stone", "max_steps": 200, "size": 32, "world_seed": 3,
                         "creatures": "off", "worlds": 4}
    assert parse_env_spec("crafter,goal=collect_stone").params == {"goal": "collect_stone"}


@pytest.mark.parametrize("spec, words", [
    ("crafter:size=8", "size= must be an integer from 16 to 128"),
    ("crafter:size=big", "size= must be an integer"),
    ("crafter:creatures=maybe", "creatures= must be on or off"),
    ("crafter:world_seed=-1", "world_seed= must be an integer from 0"),
    ("crafter:worlds=5000", "worlds= must be an integer from 0"),
    ("crafter:max_steps=0", "max_steps must be"),
])
def test_bad_values_are_refused_in_one_line_before_the_package_is_needed(spec, words):
    # the same check_env_options path every command takes (hrc run, discover, the app)
    with pytest.raises(ValueError, match=words) as e:
        check_env_options(spec, {})
    assert "\n" not in str(e.value)


def test_unknown_options_and_hidden_are_refused_naming_the_valid_ones():
    # no hidden=: the observation's inventory counts would show a hidden achievement
    for spec in ("crafter:hidden=0.2", "crafter:layout=full"):
        with pytest.raises(ValueError, match="valid: goal, max_steps, size, world_seed, creatures, worlds"):
            parse_env_spec(spec)


def test_without_the_package_the_world_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "crafter", None)   # import crafter now raises ImportError
    crafter_world.crafter_graph.cache_clear()
    try:
        from hrc.envs import ground_truth_graph
        with pytest.raises(ValueError, match=r"hrc\[crafter\]"):
            ground_truth_graph("crafter")
    finally:
        crafter_world.crafter_graph.cache_clear()


def _table(**sections):
    """A requirement table shaped like crafter's data.yaml, with Crafter's wood-to-pickaxe part."""
    base = {
        "items": {"health": {"initial": 9}, "wood": {"initial": 0}, "stone": {"initial": 0},
                  "wood_pickaxe": {"initial": 0}},
        "collect": {"tree": {"require": {}, "receive": {"wood": 1}},
                    "stone": {"require": {"wood_pickaxe": 1}, "receive": {"stone": 1}}},
        "place": {"table": {"uses": {"wood": 1}, "where": ["grass"], "type": "material"}},
        "make": {"wood_pickaxe": {"uses": {"wood": 1}, "nearby": ["table"], "gives": 1}},
        "achievements": ["collect_stone", "collect_wood", "make_wood_pickaxe", "place_table", "eat_cow"],
    }
    for key, value in sections.items():
        base[key] = {**base[key], **value} if isinstance(value, dict) else value
    return base


def test_parents_come_from_require_uses_and_nearby():
    g = derive_graph(_table(), goal="collect_stone")
    parents = {g.names[i]: {g.names[p] for p in ps} for i, ps in enumerate(g.parents)}
    # a make needs what it uses and the station nearby (made by placing it); a collect needs its tool
    assert parents == {"collect_stone": {"make_wood_pickaxe"}, "collect_wood": set(),
                       "make_wood_pickaxe": {"collect_wood", "place_table"}, "place_table": {"collect_wood"}}
    # eat_cow is an achievement the table does not describe: not a subgoal
    assert "eat_cow" not in g.names and set(g.types) == {"and"}


def test_a_requirement_with_two_producers_is_an_or_node_and_an_and_of_ors_is_refused():
    # wood from a tree (collect_wood) or made from a plank (make_wood): the table, whose one requirement
    # is wood, is an OR over the two producers
    or_table = _table()
    or_table["items"]["plank"] = {"initial": 0}
    or_table["collect"] = {"tree": {"require": {}, "receive": {"wood": 1}}}
    or_table["make"] = {"wood": {"uses": {"plank": 1}, "nearby": [], "gives": 1},
                        "plank": {"uses": {}, "nearby": [], "gives": 1}}
    or_table["place"] = {"table": {"uses": {"wood": 1}, "where": ["grass"], "type": "material"}}
    or_table["achievements"] = ["collect_wood", "make_wood", "make_plank", "place_table"]
    g = derive_graph(or_table, goal="place_table")
    t = g.index("place_table")
    assert g.types[t] == "or" and {g.names[p] for p in g.parents[t]} == {"collect_wood", "make_wood"}
    # a second requirement beside the two-producer one would make an AND of ORs
    or_table["place"]["table"]["uses"] = {"wood": 1, "plank": 1}
    with pytest.raises(GraphError, match="AND of ORs"):
        derive_graph(or_table, goal="place_table")


def test_an_item_nothing_produces_makes_the_table_invalid():
    bad = _table()
    bad["make"] = {"wood_pickaxe": {"uses": {"gold": 1}, "nearby": [], "gives": 1}}
    bad["items"]["gold"] = {"initial": 0}
    with pytest.raises(GraphError, match="needs gold, which nothing in the table produces"):
        derive_graph(bad, goal="collect_stone")
