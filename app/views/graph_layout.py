"""Where each node of a graph picture sits, and how large its label reads on screen.

One row per hierarchy level, ordered by a barycentre sweep; a small graph's rows are kept narrow
enough that a side-by-side pane shows labels at :data:`MIN_LABEL_PX`, staggering a row over sub-rows
where it must. Positions are plain x/y in canvas units; vis-network draws them with physics off.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from app.views.graph_view import GraphView

LEVEL_GAP_PX = 80
"""Vertical distance between hierarchy levels."""
NODE_GAP_PX = 140
"""Horizontal distance between neighbours on one level (small graphs)."""
LARGE_GRAPH_NODES = 120
"""From this many nodes on, labels shrink and spacing tightens so the whole graph stays legible."""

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
