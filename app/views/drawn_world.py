"""A subgoal graph drawn as a table (one row per subgoal: name, AND/OR type, parents) and the
graph-file data it stands for.

The table becomes node-link JSON, the format of graph files (:mod:`hrc.graphs.io`), and is
validated by the same reader, :func:`hrc.graphs.io.graph_from_json`: a drawn world gets exactly
the messages a graph file gets (unknown parent, cycle, no path from A, missing goal, ...), and
what is saved is a graph file that ``graph:PATH`` and the Explore upload read back unchanged.
"""

from __future__ import annotations

import json
from typing import Iterable

ACTION = "A"
"""The action variable's node name in graph files (hrc.graphs.model.ACTION; not imported here so
the app's router does not load the graph package before the first paint)."""

LABEL = "drawn world"
EXAMPLE = [
    {"subgoal": "wood", "type": "and", "parents": "A"},
    {"subgoal": "stone", "type": "and", "parents": "A"},
    {"subgoal": "stick", "type": "and", "parents": "wood"},
    {"subgoal": "axe", "type": "and", "parents": "stick, stone"},
    {"subgoal": "tool", "type": "or", "parents": "axe, stick"},
    {"subgoal": "house", "type": "and", "parents": "tool, wood"},
]
"""The table a new drawing starts from: two roots, an AND with two parents and an OR."""
EXAMPLE_GOAL = "house"


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float) and v != v:  # NaN: an empty cell of a data editor
        return ""
    return str(v).strip()


def split_parents(cell) -> list[str]:
    """"a, b" → ["a", "b"]; blanks dropped. "A" is the action variable (a root subgoal)."""
    return [p.strip() for p in _cell(cell).replace(";", ",").split(",") if p.strip()]


def table_to_node_link(rows: Iterable[dict], goal: str | None) -> dict:
    """Node-link graph data for the table (rows without a name are ignored; nothing is checked
    here: :func:`graph_from_table` validates with the graph-file reader)."""
    nodes: list[dict] = [{"id": ACTION}]
    edges: list[dict] = []
    for row in rows:
        name = _cell(row.get("subgoal"))
        if not name:
            continue
        node = {"id": name, "type": _cell(row.get("type")).lower() or "and"}
        nodes.append(node)
        for p in split_parents(row.get("parents")):
            edges.append({"source": p, "target": name})
    return {"directed": True, "multigraph": False, "graph": {"goal": goal} if goal else {},
            "nodes": nodes, "edges": edges}


def graph_from_table(rows: Iterable[dict], goal: str | None):
    """The SubgoalGraph of the table, or GraphError with the graph-file reader's message."""
    from hrc.graphs.io import graph_from_json

    return graph_from_json(table_to_node_link(rows, goal), LABEL)


def graph_file_bytes(graph) -> bytes:
    """The graph file (node-link JSON, as ``hrc graph --out x.json`` writes it)."""
    return json.dumps(graph.to_dict(), indent=1).encode("utf-8")


def rows_of(graph) -> list[dict]:
    """The table of an existing graph (to edit a loaded world)."""
    parents = {n: [] for n in graph.names}
    for s, t in graph.edge_names(include_action=True):
        parents[t].append(s)
    return [{"subgoal": n, "type": graph.types[i], "parents": ", ".join(parents[n])}
            for i, n in enumerate(graph.names)]
