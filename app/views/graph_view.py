"""Every subgoal-graph picture in the app goes through :func:`graph_to_html`.

A :class:`GraphView` is plain data (nodes with role, type and level; edges with a status), built
from the true graph, the discoverable-parent graph and what HRC has estimated so far
(:func:`overlay_view`). :func:`graph_to_html` turns it into a self-contained pyvis page: no CDN
link survives (pyvis still links Bootstrap even with ``cdn_resources="in_line"``), physics is off
and every node gets an ``x``/``y`` from a layered layout, so 500 nodes draw at once.

The page is built from parts with one job each, re-exported here: node positions and label
sizes (:mod:`app.views.graph_layout`), each node's and edge's vis-network options
(:mod:`app.views.vis_elements`), and where vis-network itself is loaded from
(:mod:`app.views.pyvis_assets`).

Decision: node positions come from the *true* graph's hierarchy levels, so nodes do not jump as
the estimate changes; the estimated level is shown in each node's tooltip.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from app.views import hidden_style
from app.views.colors import EDGE_COLORS, EDGE_LABELS, ROLE_COLORS, ROLE_LABELS
from app.views.graph_layout import (FONT_PX, LARGE_GRAPH_NODES, LEVEL_GAP_PX, MIN_LABEL_PX, MIN_PANE_PX,
                                    NODE_GAP_PX, NODE_MARGIN_PX, PANE_WIDTH_PX, SUBROW_PX, fitted_height,
                                    label_screen_px, label_width, layered_positions)
from app.views.pyvis_assets import SERVED_FILES, STATIC_DIR, served_assets, served_tags, strip_external
from app.views.vis_elements import bent_edges, styled, vis_edge_dict, vis_node_dict

_node_dict, _edge_dict = vis_node_dict, vis_edge_dict   # the names hidden_style's callers pass in

__all__ = [
    "ACTION", "CANVAS_HEIGHT_PX", "FONT_PX", "IFRAME_PADDING_PX", "LARGE_GRAPH_NODES", "LEVEL_GAP_PX",
    "MAX_CANVAS_PX", "MIN_CANVAS_PX", "MIN_LABEL_PX", "MIN_PANE_PX", "NODE_GAP_PX", "NODE_MARGIN_PX",
    "PANE_WIDTH_PX", "RENDERER_VERSION", "RENDERING_FILES", "SERVED_FILES", "STATIC_DIR", "SUBROW_PX", "VIEW_MODES",
    "GraphView", "ViewEdge", "ViewNode", "bent_edges", "edge_statuses", "fitted_height", "graph_to_html",
    "iframe_height", "jinja_cache_dir", "label_screen_px", "label_width", "layered_positions", "legend_html",
    "node_roles", "overlay_view", "served_assets", "served_tags", "side_by_side_views", "strip_external",
    "styled", "true_positions", "view_from_key", "vis_edge_dict", "vis_node_dict",
]

ACTION = "A"
RENDERING_FILES = ("graph_view.py", "graph_layout.py", "vis_elements.py", "pyvis_assets.py", "hidden_style.py",
                   "colors.py")
"""The files in app/views that shape a graph page's HTML (what :data:`RENDERER_VERSION` hashes)."""


def _renderer_version() -> str:
    h = hashlib.sha1()
    for name in RENDERING_FILES:
        h.update(name.encode() + b"\0" + (Path(__file__).parent / name).read_bytes())
    return h.hexdigest()[:12]


RENDERER_VERSION = _renderer_version()
"""Changes whenever a file that shapes a graph page changes (:data:`RENDERING_FILES`): part of every
cached graph page's key, so a changed renderer never serves an old picture."""
CANVAS_HEIGHT_PX = 520
MIN_CANVAS_PX, MAX_CANVAS_PX = 420, 760
"""overlay_view sizes the canvas to the number of levels within these bounds (deep graphs stay legible)."""
IFRAME_PADDING_PX = 30
"""components/iframe height = canvas + this (the pyvis page adds margins around the canvas)."""


@dataclass(frozen=True)
class ViewNode:
    name: str
    kind: str          # "and" | "or" | "action"
    role: str          # intervened | controllable | reachable | untouched | action
    level: int         # layout row (true hierarchy level; A is -1)
    goal: bool = False
    est_level: int | None = None
    title: str = ""
    x: float | None = None
    """Fixed position (px); None: :func:`layered_positions` places the node. :func:`overlay_view`
    always fixes it, from the true graph alone, so every pane of one moment has the same layout."""
    y: float | None = None
    style: tuple = ()
    """Extra vis-network node options as (key, value) pairs, applied last (see :func:`styled`)."""


@dataclass(frozen=True)
class ViewEdge:
    source: str
    target: str
    status: str        # correct | missing | extra | undiscoverable
    score: float | None = None
    style: tuple = ()
    """Extra vis-network edge options as (key, value) pairs, applied last (e.g. dashes)."""


@dataclass(frozen=True)
class GraphView:
    nodes: tuple[ViewNode, ...]
    edges: tuple[ViewEdge, ...]
    height: int = CANVAS_HEIGHT_PX
    counts: dict = field(default_factory=dict, compare=False, hash=False)

    def key(self) -> str:
        """A stable string that identifies the picture (cache key for the HTML)."""
        return json.dumps({"n": [asdict(n) for n in self.nodes], "e": [asdict(e) for e in self.edges],
                           "h": self.height}, sort_keys=True)


def node_roles(names: Sequence[str], intervened: Iterable[str], controllable: Iterable[str],
               reachable: Iterable[str]) -> dict[str, str]:
    """Role per subgoal; intervened beats controllable beats reachable (a node has one role)."""
    iset, cset, rset = set(intervened), set(controllable), set(reachable)
    roles = {}
    for name in names:
        if name in iset:
            roles[name] = "intervened"
        elif name in cset:
            roles[name] = "controllable"
        elif name in rset:
            roles[name] = "reachable"
        else:
            roles[name] = "untouched"
    return roles


def edge_statuses(estimated: Iterable[tuple[str, str]], true_edges: Iterable[tuple[str, str]],
                  discoverable_edges: Iterable[tuple[str, str]]) -> dict[tuple[str, str], str]:
    """Status of every edge in the union of estimate and truth (correct, missing, extra, or not discoverable)."""
    est, true, disc = set(map(tuple, estimated)), set(map(tuple, true_edges)), set(map(tuple, discoverable_edges))
    out: dict[tuple[str, str], str] = {}
    for e in true | est:
        if e in est:
            out[e] = "correct" if e in true else "extra"
        else:
            out[e] = "missing" if e in disc else "undiscoverable"
    return out


VIEW_MODES = ("overlay", "estimate", "truth")


def _style_pairs(style: dict | None) -> tuple:
    """A style dict as hashable, JSON-stable (key, value) pairs."""
    return tuple(sorted((str(k), v) for k, v in (style or {}).items()))


def overlay_view(true_graph, discoverable_graph, estimated_edges, intervened=(), controllable=(),
                 reachable=(), est_levels=None, edge_scores=None, show: str = "overlay",
                 height: int | None = None, node_styles: dict | None = None,
                 edge_styles: dict | None = None) -> GraphView:
    """One pane of the subgoal-graph picture.

    ``show``: "overlay" (estimate and truth, edges by status), "estimate" (the discovered graph:
    estimated edges only, correct or extra) or "truth" (the true edges only: correct where HRC has
    discovered them, missing where it has not yet, not discoverable where no method can).

    Every pane of one moment has the same node positions (:func:`true_positions`), so panes drawn
    side by side line up and nothing moves when the mode changes.

    ``node_styles`` (name → vis options) and ``edge_styles`` ((source, target) → vis options) are
    applied on top of the role / status look, for worlds that need more than the four statuses
    (hidden subgoals drawn grey, marginalised edges dashed).
    """
    if show not in VIEW_MODES:
        raise ValueError(f"graph view: show must be one of {', '.join(VIEW_MODES)}, not {show!r}")
    names = list(true_graph.names)
    levels = true_graph.levels()
    roles = node_roles(names, intervened, controllable, reachable)
    est_levels = est_levels or {}
    node_styles, edge_styles = node_styles or {}, edge_styles or {}
    true_edges = true_graph.edge_names(include_action=True)
    pos = true_positions(names, levels, true_edges)
    nodes = [ViewNode(ACTION, "action", "action", -1, title="A: the action variable (random primitive actions)",
                      x=pos[ACTION][0], y=pos[ACTION][1], style=_style_pairs(node_styles.get(ACTION)))]
    for i, name in enumerate(names):
        el = est_levels.get(name)
        tip = (f"{name} · {true_graph.types[i].upper()} · {ROLE_LABELS[roles[name]]}"
               f" · true level {levels[i]}" + (f" · estimated level {el}" if el is not None else ""))
        nodes.append(ViewNode(name, true_graph.types[i], roles[name], levels[i], i == true_graph.goal, el, tip,
                              x=pos[name][0], y=pos[name][1], style=_style_pairs(node_styles.get(name))))
    disc_edges = discoverable_graph.edge_names(include_action=True)
    status = edge_statuses(estimated_edges, true_edges, disc_edges)
    if show == "estimate":
        status = {e: s for e, s in status.items() if s in ("correct", "extra")}
    elif show == "truth":
        # Only discovered true edges count as correct; the rest of the truth is missing or
        # not discoverable, exactly as in the overlay (which adds the extra edges).
        status = {e: s for e, s in status.items() if s != "extra"}
    scores = edge_scores or {}
    edges = tuple(ViewEdge(s, t, st, scores.get(f"{s}->{t}"), _style_pairs(edge_styles.get((s, t))))
                  for (s, t), st in sorted(status.items()))
    counts = {k: sum(1 for e in edges if e.status == k) for k in EDGE_COLORS}
    if height is None:
        rows = (max(levels) if levels else 0) + 2  # A's row and levels 0..max
        height = int(min(MAX_CANVAS_PX, max(MIN_CANVAS_PX, rows * LEVEL_GAP_PX + 60)))
    return GraphView(tuple(nodes), edges, height, counts)


def side_by_side_views(true_graph, discoverable_graph, estimated_edges, *args, **kwargs) -> tuple[GraphView, GraphView]:
    """The discovered graph and the ground truth as two panes with one layout and one height."""
    if kwargs.get("height") is None:
        probe = overlay_view(true_graph, discoverable_graph, (), *args, show="truth",
                             **{k: v for k, v in kwargs.items() if k != "height"})
        kwargs["height"] = fitted_height(probe)
    return (overlay_view(true_graph, discoverable_graph, estimated_edges, *args, show="estimate", **kwargs),
            overlay_view(true_graph, discoverable_graph, estimated_edges, *args, show="truth", **kwargs))


def true_positions(names: Sequence[str], levels: Sequence[int],
                   true_edges: Iterable[tuple[str, str]]) -> dict[str, tuple[float, float]]:
    """Node positions from the true graph alone (levels and true edges), so they do not depend on
    the estimate or on the pane: the same node sits at the same x/y in every view of a world."""
    nodes = [ViewNode(ACTION, "action", "action", -1)] + [ViewNode(n, "and", "untouched", lv)
                                                        for n, lv in zip(names, levels)]
    edges = tuple(ViewEdge(s, t, "correct") for s, t in sorted(set(map(tuple, true_edges))))
    return layered_positions(GraphView(tuple(nodes), edges))


# ------------------------------------------------------------------------- html
_EXTRA_CSS = """<style>
html, body { margin: 0; padding: 0; background: #ffffff; font-family: Helvetica, Arial, sans-serif; }
.card { border: none !important; }
#mynetwork { border: 1px solid #e6e9ef !important; border-radius: 10px; }
div.vis-tooltip { font-family: "Source Sans Pro", sans-serif; font-size: 13px; border-radius: 6px; }
</style>"""


_TEMPLATE_ENVS: dict = {}
_JINJA_CACHE_DIR: Path | None = None


def jinja_cache_dir() -> Path:
    """This process's private folder for compiled pyvis page templates (jinja2's bytecode cache).

    Compiled templates are code the process runs, so the folder must be one nobody else can have
    prepared: ``mkdtemp`` creates a new folder with a random name, owned by this user, mode 0700,
    and fails rather than reuse an existing one. Decision: no folder is shared between processes
    (a fixed shared name would let whoever created it first plant code); the cache still spares every
    later graph page of the same process the template compile, and it is removed at exit.
    """
    global _JINJA_CACHE_DIR
    if _JINJA_CACHE_DIR is None:
        import atexit
        import shutil

        folder = Path(tempfile.mkdtemp(prefix="hrc-app-jinja-"))
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        _JINJA_CACHE_DIR = folder
    return _JINJA_CACHE_DIR


def _template_env(fresh):
    """One jinja2 environment per pyvis template folder for the whole process, with a private
    bytecode cache (:func:`jinja_cache_dir`): pyvis makes a new environment per Network and
    recompiles its template each time."""
    from jinja2 import Environment, FileSystemBytecodeCache, FileSystemLoader

    folder = tuple(getattr(fresh.loader, "searchpath", ()))
    if folder not in _TEMPLATE_ENVS:
        try:
            cache = FileSystemBytecodeCache(str(jinja_cache_dir()))
        except OSError:  # no writable temp dir: compile in memory as pyvis would
            cache = None
        _TEMPLATE_ENVS[folder] = Environment(loader=FileSystemLoader(list(folder)), bytecode_cache=cache)
    return _TEMPLATE_ENVS[folder]


def graph_to_html(view: GraphView, assets_url: str | None = None) -> str:
    """The HTML page of a graph (pyvis / vis-network, physics off, fixed layout).

    ``assets_url`` None: self-contained, vis-network in line (a file that opens anywhere, a test).
    Otherwise the folder the app's server serves vis-network from (:func:`served_assets`); no tag
    ever points outside the machine."""
    from pyvis.network import Network  # imported here: only pages that draw graphs pay for it

    big = len(view.nodes) >= LARGE_GRAPH_NODES
    net = Network(height=f"{view.height}px", width="100%", directed=True,
                  cdn_resources="in_line" if assets_url is None else "local", bgcolor="#ffffff")
    net.templateEnv = _template_env(net.templateEnv)
    pos = layered_positions(view)
    for n in view.nodes:
        x, y = pos[n.name]
        d = styled(hidden_style.node_dict(_node_dict, n, x, y, big), n.style)
        nid = d.pop("id")
        net.add_node(nid, **d)
    bent = {} if big else bent_edges(view)
    for e in view.edges:
        d = styled(hidden_style.edge_dict(_edge_dict, e, big), e.style)
        if (e.source, e.target) in bent:
            d.setdefault("smooth", bent[(e.source, e.target)])
        net.add_edge(d.pop("from"), d.pop("to"), **d)
    options = {
        "physics": {"enabled": False},
        "layout": {"improvedLayout": False},
        "edges": {"smooth": {"enabled": not big, "type": "cubicBezier", "forceDirection": "vertical",
                             "roundness": 0.4},
                  "arrows": {"to": {"scaleFactor": 0.6}}},
        "interaction": {"hover": True, "tooltipDelay": 80, "navigationButtons": False,
                        "hideEdgesOnDrag": big, "hideEdgesOnZoom": big, "zoomView": True,
                        "dragView": True},
        "nodes": {"font": {"face": "Source Sans Pro, Helvetica, Arial, sans-serif"},
                  "scaling": {"label": {"drawThreshold": 9 if big else 5}}},
    }
    net.set_options(json.dumps(options))
    html = strip_external(net.generate_html())
    extra = _EXTRA_CSS if assets_url is None else served_tags(assets_url) + _EXTRA_CSS
    return html.replace("</head>", extra + "</head>", 1)


def iframe_height(view: GraphView) -> int:
    return view.height + IFRAME_PADDING_PX


def legend_html() -> str:
    """Role and edge legend as small inline chips (rendered by Streamlit, outside the iframe)."""
    chips = []
    for role in ("intervened", "controllable", "reachable", "untouched"):
        chips.append(f'<span class="hrc-chip"><span class="hrc-dot" style="background:{ROLE_COLORS[role]}"></span>'
                     f"{ROLE_LABELS[role]}</span>")
    chips.append(f'<span class="hrc-chip"><span class="hrc-dot" style="background:#fff;border:3px solid '
                 f'{ROLE_COLORS["goal"]}"></span>final goal ◎</span>')
    chips.append('<span class="hrc-chip">▭ AND</span><span class="hrc-chip">◯ OR</span>')
    styles = {"correct": "solid", "missing": "dashed", "extra": "solid", "undiscoverable": "dotted"}
    for status, color in EDGE_COLORS.items():
        chips.append(f'<span class="hrc-chip"><span class="hrc-line" style="border-top:3px {styles[status]} '
                     f'{color}"></span>{EDGE_LABELS[status]}</span>')
    return '<div class="hrc-legend">' + "".join(chips) + "</div>"


def view_from_key(key: str) -> GraphView:
    """Inverse of :meth:`GraphView.key` (lets the HTML cache take a plain string)."""
    data = json.loads(key)
    def pairs(d: dict) -> dict:
        return {**d, "style": tuple((k, v) for k, v in d.get("style") or ())}
    nodes = tuple(ViewNode(**pairs(n)) for n in data["n"])
    edges = tuple(ViewEdge(**pairs(e)) for e in data["e"])
    return GraphView(nodes, edges, data["h"])
