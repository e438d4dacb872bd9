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


PANE_WIDTH_PX = 560
"""Width of one of two side-by-side panes in a 1500-px window (sidebar open): the panes' height is
fitted to it, so a wide graph (a tree's leaf row) is not a thin strip in a tall empty canvas."""
MIN_PANE_PX = 300


def fitted_height(view: GraphView, width_px: int = PANE_WIDTH_PX) -> int:
    """Canvas height that shows the whole layout at the scale a ``width_px`` wide canvas gives it
    (vis-network fits the drawing to the canvas), within [MIN_PANE_PX, view.height]."""
    xs = [n.x for n in view.nodes if n.x is not None]
    ys = [n.y for n in view.nodes if n.y is not None]
    if not xs:
        return view.height
    graph_w = max(xs) - min(xs) + max(label_width(n.name) for n in view.nodes)
    graph_h = max(ys) - min(ys) + LEVEL_GAP_PX
    scale = min(1.0, width_px / graph_w)
    return int(min(view.height, max(MIN_PANE_PX, graph_h * scale + 60)))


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


# ------------------------------------------------------------------------- layout
FONT_PX = 18
"""Label size of a small graph, in canvas units (vis-network scales it with the fitted drawing)."""
MIN_LABEL_PX = 14
"""Labels must read at least this size on screen in a side-by-side pane (a projector at the back of
a room): rows are compressed or staggered until the fitted drawing keeps them there."""
SUBROW_PX = 44
"""Vertical offset between the staggered sub-rows of one level (a label box is about 36 high)."""
NODE_MARGIN_PX = 9


def label_width(name: str, font: float = FONT_PX) -> float:
    """Estimated width of a node's label box in canvas units (Source Sans: about 0.56 em a letter)."""
    return 0.56 * font * (len(name) + 2) + 2 * NODE_MARGIN_PX


def _row_budget(width_px: int) -> float:
    """Canvas width a row may take so that a ``width_px`` pane shows labels at MIN_LABEL_PX or more
    (planned for one pixel more: the label widths are estimates)."""
    return width_px * FONT_PX / (MIN_LABEL_PX + 1)


def layered_positions(view: GraphView, width_px: int | None = None) -> dict[str, tuple[float, float]]:
    """x/y per node: one row per level, order within a row by the mean x of the row above's
    neighbours (one barycentre sweep, deterministic), rows centred on x = 0.

    A small graph's rows are kept within the width at which a ``width_px`` pane (default: one of
    the two side-by-side panes) shows labels at MIN_LABEL_PX: neighbours move closer, down to their
    labels' width, and a row that still does not fit (a tree's leaves) is staggered over two to
    four sub-rows, so neighbouring labels sit above and below each other instead of shrinking."""
    rows: dict[int, list[str]] = {}
    for n in view.nodes:
        rows.setdefault(n.level, []).append(n.name)
    parents: dict[str, list[str]] = {}
    for e in view.edges:
        parents.setdefault(e.target, []).append(e.source)
    big = len(view.nodes) >= LARGE_GRAPH_NODES
    pos: dict[str, tuple[float, float]] = {}
    if all(n.x is not None and n.y is not None for n in view.nodes):
        return {n.name: (float(n.x), float(n.y)) for n in view.nodes}
    widest = max((label_width(n.name) for n in view.nodes), default=0.0)
    budget = max(NODE_GAP_PX, _row_budget(width_px or PANE_WIDTH_PX) - widest)
    y = 0.0
    for level in sorted(rows):
        row = rows[level]
        def bary(name: str, row=row) -> float:
            xs = [pos[p][0] for p in parents.get(name, []) if p in pos]
            return sum(xs) / len(xs) if xs else float(row.index(name))
        row = sorted(row, key=lambda nm: (bary(nm), nm))
        y += LEVEL_GAP_PX
        if big:
            gap, sub = NODE_GAP_PX * 0.6, 1
        else:
            slot = max(label_width(nm) for nm in row) + 12  # a label box and a little air
            sub = 1
            while sub < 4 and (len(row) - 1) * slot / sub > budget:
                sub += 1
            gap = max(slot / sub, min(NODE_GAP_PX, budget / max(1, len(row) - 1)))
        width = (len(row) - 1) * gap
        for k, name in enumerate(row):
            pos[name] = (k * gap - width / 2, y + (k % sub) * SUBROW_PX)
        y += (sub - 1) * SUBROW_PX
    return pos


def label_screen_px(view: GraphView, width_px: int = PANE_WIDTH_PX) -> float:
    """The on-screen label size once vis-network fits the drawing into a ``width_px`` x view.height
    canvas (the fit scales canvas units by the tighter of the two ratios)."""
    xs = [n.x for n in view.nodes if n.x is not None]
    ys = [n.y for n in view.nodes if n.y is not None]
    if not xs:
        return float(FONT_PX)
    w = max(xs) - min(xs) + max(label_width(n.name) for n in view.nodes)
    h = max(ys) - min(ys) + 2 * FONT_PX
    return FONT_PX * min(width_px / w, view.height / h)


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


STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
"""Streamlit's static folder of the app (``server.enableStaticServing``), served at ``/app/static/``."""
SERVED_FILES = ("vis-9.0.4/vis-network.min.js", "vis-9.0.4/vis-network.css", "bindings/utils.js")
"""pyvis's own copies of vis-network and its helper script, as the app's server serves them."""
_SERVED: dict[Path, str | None] = {}


def served_assets(static_dir: Path = STATIC_DIR) -> str | None:
    """The URL folder from which the app's server serves vis-network, or None (then each page carries it in line).

    Decision: a graph page in line carries 0.7 MB of vis-network; every Explore redraw sent it twice
    (discovered and truth) over the websocket and Chromium compiled it again in each pane. Served
    from the app's own server (never a CDN: the app works offline), a page is a few kB and the
    browser compiles the script once and keeps it. The files are copied from the installed pyvis
    (so they always match it) into ``app/static/pyvis/``, once per process; where the folder cannot
    be written, pages stay self-contained."""
    if static_dir not in _SERVED:
        _SERVED[static_dir] = _copy_pyvis_assets(static_dir)
    return _SERVED[static_dir]


def _copy_pyvis_assets(static_dir: Path) -> str | None:
    import pyvis

    lib = Path(pyvis.__file__).resolve().parent / "lib"
    out = static_dir / "pyvis"
    try:
        for rel in SERVED_FILES:
            src, dst = lib / rel, out / rel
            raw = src.read_bytes()
            if not dst.is_file() or dst.read_bytes() != raw:
                dst.parent.mkdir(parents=True, exist_ok=True)
                tmp = dst.with_name(dst.name + ".tmp")
                tmp.write_bytes(raw)
                tmp.replace(dst)   # a server reading the file sees the old one or the new one
    except OSError:
        return None
    return "/app/static/pyvis"


def _served_tags(url: str) -> str:
    js, css, utils = (f"{url}/{rel}" for rel in SERVED_FILES)
    return (f'<link rel="stylesheet" href="{css}" type="text/css" />'
            f'<script src="{js}"></script><script src="{utils}"></script>')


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
    extra = _EXTRA_CSS if assets_url is None else _served_tags(assets_url) + _EXTRA_CSS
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
