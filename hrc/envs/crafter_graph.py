"""The ground truth of the ``crafter`` world, derived from Crafter's own requirement table
(``crafter/data.yaml`` as the package loads it). See docs/crafter.md.

**EVs (subgoals).** One binary variable per achievement that the requirement table describes, under
Crafter's own achievement names: ``collect_X`` for every ``collect`` entry (what it receives:
``collect_wood`` from a tree, ``collect_drink`` from water, ``collect_sapling`` from grass, ...),
``place_X`` for every ``place`` entry and ``make_X`` for every ``make`` entry; 17 in Crafter 1.8.3.
EV i is on once the player's achievement counter is positive. Decision: achievements, not the
inventory, are the EVs, because Crafter consumes what it uses (a table costs two wood, a pickaxe one)
and HRC needs persistent subgoals (docs/method.md §2 "Persistence"): an inventory bit turns off again,
an achievement never does within an episode. "A table is nearby" is ``place_table`` for the same
reason, and because the world generator never puts a table or a furnace on the map, placing one is
the only way to have one nearby (an arrow can break a placed table while ``place_table`` stays on: a
rare failure of the mechanism, like activation noise). The achievements that the table does not describe
(``defeat_zombie``, ``defeat_skeleton``, ``eat_cow``, ``eat_plant``, ``wake_up``: creatures, plant
growth, sleep) are not subgoals; the player can still do them.

**Ground truth.** :func:`derive_graph` reads the table: the parents of an EV are the EVs that produce
what its entry needs (``require`` of a collect, ``uses`` of a place or make, and the ``nearby``
materials of a make, produced by the place entry of that material). A requirement with one producer
is an AND input; an EV whose single requirement has several producers is an OR over them; an AND of
ORs cannot be a subgoal graph (docs/method.md §9 "Worlds") and is refused. Crafter 1.8.3 has one
producer per requirement, so every non-root node is an AND. The discoverable parents follow from the
graph (:func:`hrc.graphs.discoverable_parents`); there are no twins, since every EV has its own
action.

"""

from __future__ import annotations

import collections
import functools
from typing import Any, Mapping

from hrc.envs.crafter_options import DEFAULT_GOAL, crafter_modules
from hrc.graphs import GraphError, SubgoalGraph


def requirement_table() -> dict[str, Any]:
    """Crafter's own table (``crafter/data.yaml`` as the package loads it): actions, materials, items,
    collect, place, make, achievements."""
    constants = crafter_modules()[0]
    return {k: getattr(constants, k) for k in ("actions", "materials", "walkable", "items", "collect", "place",
                                                 "make", "achievements")}


def ev_entries(table: Mapping[str, Any]) -> dict[str, tuple[str, str, Mapping[str, Any]]]:
    """EV name -> (section, entry key, entry) for every table entry whose achievement Crafter counts,
    in Crafter's achievement order."""
    found: dict[str, tuple[str, str, Mapping[str, Any]]] = {}
    for material, info in table["collect"].items():
        for item in info.get("receive", {}):
            found[f"collect_{item}"] = ("collect", material, info)
    for name, info in table["place"].items():
        found[f"place_{name}"] = ("place", name, info)
    for name, info in table["make"].items():
        found[f"make_{name}"] = ("make", name, info)
    return {name: found[name] for name in table["achievements"] if name in found}


def _requirements(section: str, info: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(kind, name) pairs an entry needs: ``item`` held or ``material`` nearby."""
    if section == "collect":
        return [("item", k) for k in info.get("require", {})]
    reqs = [("item", k) for k in info.get("uses", {})]
    return reqs + [("material", m) for m in info.get("nearby", ())]


def derive_graph(table: Mapping[str, Any] | None = None, goal: str | None = None) -> SubgoalGraph:
    """The ground-truth subgoal graph of a requirement table (Crafter's own by default); see the module
    docstring for the rules."""
    table = requirement_table() if table is None else table
    entries = ev_entries(table)
    names = tuple(entries)
    producers: dict[tuple[str, str], list[str]] = collections.defaultdict(list)
    for ev, (section, key, info) in entries.items():
        if section == "collect":
            for item in info.get("receive", {}):
                producers[("item", item)].append(ev)
        elif section == "make":
            producers[("item", key)].append(ev)
        elif info.get("type") == "material":
            producers[("material", key)].append(ev)
    initial = {k: v.get("initial", 0) for k, v in table["items"].items()}
    edges: list[tuple[str, str]] = []
    types: dict[str, str] = {}
    for ev, (section, _, info) in entries.items():
        alternatives = []
        for kind, name in _requirements(section, info):
            sources = [p for p in producers.get((kind, name), []) if p != ev]
            if not sources:
                if kind == "item" and initial.get(name, 0) <= 0:
                    raise GraphError(f"crafter table: {ev} needs {name}, which nothing in the table produces")
                continue   # held from the start, or a material the world generator provides
            alternatives.append(sources)
        several = [a for a in alternatives if len(a) > 1]
        if several and len(alternatives) > 1:
            raise GraphError(f"crafter table: {ev} needs all of {alternatives}, an AND of ORs, which a subgoal "
                             f"graph cannot express")
        types[ev] = "or" if several else "and"
        edges += [(src, ev) for alt in alternatives for src in alt]
    goal = DEFAULT_GOAL if goal is None else goal
    if goal not in names:
        raise ValueError(f"unknown crafter goal {goal!r}; valid goals: {', '.join(names)}")
    return SubgoalGraph.from_edges(names, sorted(set(edges)), goal, types)


@functools.lru_cache(maxsize=1)
def crafter_graph() -> SubgoalGraph:
    """Crafter's derived graph with the default goal (cached: the table is fixed per installed package)."""
    return derive_graph()


__all__ = ["requirement_table", "ev_entries", "derive_graph", "crafter_graph"]
