"""The vis-network options of one node or edge: its look by role or status, and the arcs that keep edges apart.

Plain dicts in the shape pyvis's ``add_node`` / ``add_edge`` take. Large graphs
(:data:`~app.views.graph_layout.LARGE_GRAPH_NODES` nodes or more) get cheaper shapes and no dashes, so a
500-node canvas redraws fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.views.colors import EDGE_COLORS, EDGE_LABELS, ROLE_COLORS, ROLE_FONT
from app.views.graph_layout import FONT_PX

if TYPE_CHECKING:
    from app.views.graph_view import GraphView, ViewEdge, ViewNode


def vis_node_dict(n: ViewNode, x: float, y: float, big: bool) -> dict:
    """A node's vis options at a fixed x/y: filled by its role, AND a box and OR an ellipse, the goal ringed."""
    if n.kind == "action":
        return {"id": n.name, "label": "A", "shape": "diamond", "size": 14 if not big else 9, "x": x, "y": y,
                "color": {"background": ROLE_COLORS["action"], "border": ROLE_COLORS["action"]},
                "font": {"color": "#1B1B1B", "size": 14}, "title": n.title, "physics": False}
    fill = ROLE_COLORS[n.role]
    border = ROLE_COLORS["goal"] if n.goal else "#5D6D7E"
    d = {"id": n.name, "label": n.name + (" ◎" if n.goal else ""), "x": x, "y": y, "physics": False,
         # Large graphs: square / dot with the label beside (vis skips tiny labels while zoomed out),
         # instead of box / ellipse shapes that must measure and draw every label on every frame.
         "shape": ("square" if n.kind == "and" else "dot") if big else ("box" if n.kind == "and" else "ellipse"),
         "size": 9, "title": n.title,
         "borderWidth": 5 if n.goal else 1, "borderWidthSelected": 6 if n.goal else 2,
         "color": {"background": fill, "border": border,
                   "highlight": {"background": fill, "border": "#111111"}},
         "font": {"color": ROLE_FONT.get(n.role, "#1B1B1B"), "size": 11 if big else FONT_PX, "face": "Source Sans Pro, Helvetica, Arial, sans-serif"},
         "margin": 6 if big else 9}
    if n.goal:
        d["shadow"] = {"enabled": True, "color": "rgba(240,196,25,0.55)", "size": 14, "x": 0, "y": 0}
    return d


def styled(d: dict, style: tuple) -> dict:
    """Apply style overrides (key, value pairs) on top of a vis node/edge dict; dict values merge
    one level deep (e.g. ``color``), anything else replaces."""
    for k, v in style:
        if isinstance(v, dict) and isinstance(d.get(k), dict):
            d[k] = {**d[k], **v}
        else:
            d[k] = v
    return d


def vis_edge_dict(e: ViewEdge, big: bool) -> dict:
    """An edge's vis options: coloured and sized by its status, its tooltip naming the status and score."""
    color = EDGE_COLORS[e.status]
    d = {"from": e.source, "to": e.target, "arrows": "to", "color": {"color": color, "highlight": color},
         "width": {"correct": 2.2, "missing": 1.6, "extra": 2.8, "undiscoverable": 1.4}[e.status] * (0.6 if big else 1),
         "title": f"{e.source} → {e.target}: {EDGE_LABELS[e.status]}"
                  + (f" (score {e.score:.2f})" if e.score is not None else "")}
    # Dashed lines cost a canvas a lot (a 500-node view redraws 3x slower with them): large graphs
    # tell missing / not-discoverable edges apart by colour and width alone.
    if big:
        return d
    if e.status == "missing":
        d["dashes"] = [8, 6]
    elif e.status == "undiscoverable":
        d["dashes"] = [2, 5]
    return d


def bent_edges(view: GraphView) -> dict[tuple[str, str], dict]:
    """The edges drawn as arcs instead of the vertical curve every other edge takes, so that no edge
    lies on top of another: an edge whose reverse is in the view (the two would share one curve),
    and an edge that skips a level (its straight course runs over the edges through the level
    between). ``curvedCW`` bends each edge to the right of its own direction, so an edge and its
    reverse part to opposite sides."""
    level = {n.name: n.level for n in view.nodes}
    pairs = {(e.source, e.target) for e in view.edges}
    out = {}
    for s, t in pairs:
        if (t, s) in pairs:
            out[(s, t)] = {"enabled": True, "type": "curvedCW", "roundness": 0.25}
        elif level.get(s) is not None and level.get(t) is not None and abs(level[t] - level[s]) > 1:
            out[(s, t)] = {"enabled": True, "type": "curvedCW", "roundness": 0.3}
    return out
