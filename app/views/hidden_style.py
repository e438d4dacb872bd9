"""Hidden subgoals in the truth pane: greyed hidden nodes, dashed marginalised edges.

A world with ``hidden=`` shows the agent only the visible subgoals, and the best it can recover
is the marginalised truth (:mod:`hrc.graphs.hidden`). :func:`with_hidden` turns the truth-pane
:class:`~app.views.graph_view.GraphView` into the full picture:

* hidden nodes are added (role ``hidden``: drawn grey, dashed border, "hidden" in the tooltip);
* the true edges that touch a hidden node are added (status ``hidden``: thin grey, dotted);
* edges of the marginalised truth that the full truth does not have are retagged
  ``marginal:<status>:<hidden names>`` and drawn long-dashed in their status colour.

Everything travels in the view's nodes and edges, so the cached HTML (keyed on
:meth:`GraphView.key`) is exact. :func:`node_dict` / :func:`edge_dict` style those three
markers and hand every other node or edge to the graph view's own dict makers unchanged.
"""

from __future__ import annotations

from dataclasses import replace

HIDDEN_ROLE = "hidden"
LOST = "hidden"
MARGINAL = "marginal"
GREY, GREY_FONT, LOST_COLOR = "#EEF0F2", "#8A8F98", "#C8CCD2"


def marginalised_of(view):
    """The :class:`~hrc.graphs.hidden.Marginalised` truth of a run view, or None when nothing is hidden.

    A live run reads its world; a recorded one rebuilds it from the ``hidden`` names of its latest
    GraphUpdated event and its env spec.
    """
    live = getattr(view, "live", None)
    world = getattr(getattr(live, "engine", None), "world", None)
    if world is not None:
        from hrc.envs.hidden_world import HiddenEVWorld

        return world.marginalised if isinstance(world, HiddenEVWorld) else None
    hidden = next((e.get("hidden") for e in reversed(getattr(view, "events", None) or [])
                   if e.get("kind") == "GraphUpdated" and e.get("hidden")), None)
    if not hidden or not getattr(view, "env_spec", "") or view.true_graph is None:
        return None
    try:
        from hrc.envs.specs import ground_truth_graph
        from hrc.graphs.hidden import marginalise

        return marginalise(ground_truth_graph(view.env_spec, goal=view.true_graph.goal_name), hidden)
    except ValueError:  # the spec no longer resolves: draw what the run has
        return None


def with_hidden(view, marg):
    """The truth-pane view with the hidden nodes and the marginalised edges marked (module docstring)."""
    from app.views.graph_view import GraphView, ViewEdge, ViewNode

    if marg is None or not marg.hidden:
        return view
    full, hidden = marg.full, set(marg.hidden)
    levels = dict(zip(full.names, full.levels()))
    # the hidden nodes join the layout, so the pane is laid out afresh over the full truth
    nodes = [replace(n, level=levels.get(n.name, n.level), x=None, y=None) for n in view.nodes]
    for name in marg.hidden:
        i = full.index(name)
        nodes.append(ViewNode(name, full.types[i], HIDDEN_ROLE, levels[name], False, None,
                              f"{name} · {full.types[i].upper()} · hidden from the agent: not in its EVs, "
                              f"but it exists in the world and gates its children"))
    marginal = set(marg.marginal_edges)
    visible_edges = set(marg.graph.edge_names(include_action=True))
    edges = []
    for e in view.edges:
        key = (e.source, e.target)
        if e.source in hidden or e.target in hidden:
            continue
        if key in marginal:
            via = "+".join(marg.via.get(key, ()))
            edges.append(replace(e, status=f"{MARGINAL}:{e.status}:{via}"))
        elif key in visible_edges or e.status == "extra":
            edges.append(e)
    present = {(e.source, e.target) for e in edges}
    edges += [ViewEdge(s, t, f"{MARGINAL}:correct:{'+'.join(marg.via.get((s, t), ()))}")
              for s, t in sorted(marginal - present)]  # a view drawn over the full truth lacks them
    edges += [ViewEdge(s, t, LOST) for s, t in marg.lost_edges]
    counts = {k: sum(1 for e in edges if e.status == k) for k in view.counts}
    counts[LOST] = len(marg.lost_edges)
    counts[MARGINAL] = sum(1 for e in edges if e.status.startswith(MARGINAL + ":"))
    return GraphView(tuple(nodes), tuple(sorted(edges, key=lambda e: (e.source, e.target))), view.height, counts)


def node_dict(make, n, x, y, big):
    """``make(n, x, y, big)`` (the graph view's node dict), greyed for a hidden node."""
    if n.role != HIDDEN_ROLE:
        return make(n, x, y, big)
    d = make(replace(n, role="untouched"), x, y, big)
    d["color"] = {"background": GREY, "border": GREY_FONT, "highlight": {"background": GREY, "border": "#111111"}}
    d["font"] = dict(d.get("font", {}), color=GREY_FONT)
    d["shapeProperties"] = {"borderDashes": [4, 3]}
    d["label"] = n.name + " (hidden)"
    return d


def edge_dict(make, e, big):
    """``make(e, big)`` (the graph view's edge dict), restyled for the two hidden-world statuses."""
    if e.status == LOST:
        d = make(replace(e, status="undiscoverable"), big)
        d["color"] = {"color": LOST_COLOR, "highlight": LOST_COLOR}
        d["width"] = 1.0
        d["dashes"] = [2, 4]
        d["title"] = f"{e.source} → {e.target}: true edge through a hidden subgoal (no method can discover it)"
        return d
    if e.status.startswith(MARGINAL + ":"):
        _, base, via = e.status.split(":", 2)
        d = make(replace(e, status=base), big)
        d["dashes"] = [12, 6]
        d["title"] = (d.get("title", "") + f" · marginalised: stands for the path through hidden "
                      f"{via.replace('+', ', ') or 'subgoals'}")
        return d
    return make(e, big)


def legend_html(view) -> str:
    """Extra legend chips, only when the view shows hidden subgoals."""
    if not any(n.role == HIDDEN_ROLE for n in view.nodes):
        return ""
    return ('<div class="hrc-legend">'
            f'<span class="hrc-chip"><span class="hrc-dot" style="background:{GREY};border:1px dashed '
            f'{GREY_FONT}"></span>hidden from the agent</span>'
            '<span class="hrc-chip"><span class="hrc-line" style="border-top:3px dashed #2E4057"></span>'
            'marginalised edge (through hidden subgoals)</span>'
            f'<span class="hrc-chip"><span class="hrc-line" style="border-top:2px dotted {LOST_COLOR}"></span>'
            'true edge of a hidden subgoal</span></div>')
