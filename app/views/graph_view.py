"""Every subgoal-graph picture in the app goes through :func:`graph_to_html`.

A :class:`GraphView` is plain data (nodes with role, type and level; edges with a status), built
from the true graph, the discoverable-parent graph and what HRC has estimated so far
(:func:`overlay_view`). :func:`graph_to_html` turns it into a self-contained pyvis page: no CDN
link survives (pyvis still links Bootstrap even with ``cdn_resources="in_line"``), physics is off
and every node gets an ``x``/``y`` from a layered layout, so 500 nodes draw at once.

Decision: node positions come from the *true* graph's hierarchy levels, so nodes do not jump as
the estimate changes; the estimated level is shown in each node's tooltip.
"""

from __future__ import annotations

import json
import re
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from app.views import hidden_style
from app.views.colors import EDGE_COLORS, EDGE_LABELS, ROLE_COLORS, ROLE_FONT, ROLE_LABELS

ACTION = "A"
RENDERER_VERSION = __import__("hashlib").sha1(Path(__file__).read_bytes()).hexdigest()[:12]
"""Changes whenever this file changes: part of every cached graph page's key."""
LEVEL_GAP_PX = 80
"""Vertical distance between hierarchy levels."""
NODE_GAP_PX = 140
"""Horizontal distance between neighbours on one level (small graphs)."""
LARGE_GRAPH_NODES = 120
"""From this many nodes on, labels shrink and spacing tightens so the whole graph stays legible."""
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


@dataclass(frozen=True)
class ViewEdge:
    source: str
    target: str
    status: str        # correct | missing | extra | undiscoverable
    score: float | None = None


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
    """Status of every edge in the union of estimate and truth (HRC.md §2, §6)."""
    est, true, disc = set(map(tuple, estimated)), set(map(tuple, true_edges)), set(map(tuple, discoverable_edges))
    out: dict[tuple[str, str], str] = {}
    for e in true | est:
        if e in est:
            out[e] = "correct" if e in true else "extra"
        else:
            out[e] = "missing" if e in disc else "undiscoverable"
    return out


def overlay_view(true_graph, discoverable_graph, estimated_edges, intervened=(), controllable=(),
                 reachable=(), est_levels=None, edge_scores=None, show: str = "overlay",
                 height: int | None = None) -> GraphView:
    """The discovered graph drawn over the ground truth.

    ``show``: "overlay" (estimate and truth, edges by status), "estimate" (estimated edges only) or
    "truth" (true edges only, not-discoverable ones marked).
    """
    names = list(true_graph.names)
    levels = true_graph.levels()
    roles = node_roles(names, intervened, controllable, reachable)
    est_levels = est_levels or {}
    nodes = [ViewNode(ACTION, "action", "action", -1, title="A: the action variable (random primitive actions)")]
    for i, name in enumerate(names):
        el = est_levels.get(name)
        tip = (f"{name} · {true_graph.types[i].upper()} · {ROLE_LABELS[roles[name]]}"
               f" · true level {levels[i]}" + (f" · estimated level {el}" if el is not None else ""))
        nodes.append(ViewNode(name, true_graph.types[i], roles[name], levels[i], i == true_graph.goal, el, tip))
    true_edges = true_graph.edge_names(include_action=True)
    disc_edges = discoverable_graph.edge_names(include_action=True)
    status = edge_statuses(estimated_edges, true_edges, disc_edges)
    if show == "estimate":
        status = {e: s for e, s in status.items() if s in ("correct", "extra")}
    elif show == "truth":
        status = {e: ("correct" if s in ("correct", "missing") else s) for e, s in status.items()
                  if s != "extra"}
        status.update({e: "undiscoverable" for e in set(true_edges) - set(disc_edges)})
    scores = edge_scores or {}
    edges = tuple(ViewEdge(s, t, st, scores.get(f"{s}->{t}")) for (s, t), st in sorted(status.items()))
    counts = {k: sum(1 for e in edges if e.status == k) for k in EDGE_COLORS}
    if height is None:
        rows = (max(levels) if levels else 0) + 2  # A's row and levels 0..max
        height = int(min(MAX_CANVAS_PX, max(MIN_CANVAS_PX, rows * LEVEL_GAP_PX + 60)))
    return GraphView(tuple(nodes), edges, height, counts)


# ------------------------------------------------------------------------- layout
def layered_positions(view: GraphView) -> dict[str, tuple[float, float]]:
    """x/y per node: one row per level, order within a row by the mean x of the row above's
    neighbours (one barycentre sweep, deterministic), rows centred on x = 0."""
    rows: dict[int, list[str]] = {}
    for n in view.nodes:
        rows.setdefault(n.level, []).append(n.name)
    parents: dict[str, list[str]] = {}
    for e in view.edges:
        parents.setdefault(e.target, []).append(e.source)
    big = len(view.nodes) >= LARGE_GRAPH_NODES
    gap = NODE_GAP_PX * (0.6 if big else 1.0)
    pos: dict[str, tuple[float, float]] = {}
    for level in sorted(rows):
        row = rows[level]
        def bary(name: str, row=row) -> float:
            xs = [pos[p][0] for p in parents.get(name, []) if p in pos]
            return sum(xs) / len(xs) if xs else float(row.index(name))
        row = sorted(row, key=lambda nm: (bary(nm), nm))
        width = (len(row) - 1) * gap
        for k, name in enumerate(row):
            pos[name] = (k * gap - width / 2, (level + 1) * LEVEL_GAP_PX)
    return pos


# ------------------------------------------------------------------------- html
_EXTERNAL_TAGS = re.compile(
    r"<link\b[^>]*href=\"(?:https?:)?//[^\"]*\"[^>]*/?>|"
    r"<link\b[^>]*href=\"\.\./[^\"]*\"[^>]*/?>|"
    r"<script\b[^>]*src=\"[^\"]*\"[^>]*>\s*</script>",
    re.S,
)

_EXTRA_CSS = """<style>
html, body { margin: 0; padding: 0; background: #ffffff; font-family: Helvetica, Arial, sans-serif; }
.card { border: none !important; }
#mynetwork { border: 1px solid #e6e9ef !important; border-radius: 10px; }
div.vis-tooltip { font-family: "Source Sans Pro", sans-serif; font-size: 13px; border-radius: 6px; }
</style>"""


def strip_external(html: str) -> str:
    """Remove every tag that loads something from outside the page (CDN or relative path)."""
    return _EXTERNAL_TAGS.sub("", html)


def _node_dict(n: ViewNode, x: float, y: float, big: bool) -> dict:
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
         "font": {"color": ROLE_FONT.get(n.role, "#1B1B1B"), "size": 11 if big else 15, "face": "Source Sans Pro, Helvetica, Arial, sans-serif"},
         "margin": 6 if big else 9}
    if n.goal:
        d["shadow"] = {"enabled": True, "color": "rgba(240,196,25,0.55)", "size": 14, "x": 0, "y": 0}
    return d


def _edge_dict(e: ViewEdge, big: bool) -> dict:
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


_TEMPLATE_ENVS: dict = {}
JINJA_CACHE_DIR = Path(tempfile.gettempdir()) / "hrc-app-jinja-cache"
"""Compiled pyvis page templates (jinja2's own bytecode cache, like .pyc files): a fresh server
process skips lexing and compiling the template (≈0.7 s on a busy 2-core machine)."""


def _template_env(fresh):
    """One jinja2 environment per pyvis template folder for the whole process, with a bytecode
    cache on disk: pyvis makes a new environment per Network and recompiles its template each time."""
    from jinja2 import Environment, FileSystemBytecodeCache, FileSystemLoader

    folder = tuple(getattr(fresh.loader, "searchpath", ()))
    if folder not in _TEMPLATE_ENVS:
        try:
            JINJA_CACHE_DIR.mkdir(parents=True, exist_ok=True)
            cache = FileSystemBytecodeCache(str(JINJA_CACHE_DIR))
        except OSError:  # no writable temp dir: compile in memory as pyvis would
            cache = None
        _TEMPLATE_ENVS[folder] = Environment(loader=FileSystemLoader(list(folder)), bytecode_cache=cache)
    return _TEMPLATE_ENVS[folder]


def graph_to_html(view: GraphView) -> str:
    """A self-contained HTML page (pyvis / vis-network, in line, no external resources)."""
    from pyvis.network import Network  # imported here: only pages that draw graphs pay for it

    big = len(view.nodes) >= LARGE_GRAPH_NODES
    net = Network(height=f"{view.height}px", width="100%", directed=True, cdn_resources="in_line",
                  bgcolor="#ffffff")
    net.templateEnv = _template_env(net.templateEnv)
    pos = layered_positions(view)
    for n in view.nodes:
        x, y = pos[n.name]
        d = hidden_style.node_dict(_node_dict, n, x, y, big)
        nid = d.pop("id")
        net.add_node(nid, **d)
    for e in view.edges:
        d = hidden_style.edge_dict(_edge_dict, e, big)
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
    return html.replace("</head>", _EXTRA_CSS + "</head>", 1)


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
    nodes = tuple(ViewNode(**n) for n in data["n"])
    edges = tuple(ViewEdge(**e) for e in data["e"])
    return GraphView(nodes, edges, data["h"])
