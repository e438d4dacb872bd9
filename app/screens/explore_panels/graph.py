"""The subgoal-graph panel: the discovered graph next to the ground truth, or both overlaid.

Both side-by-side panes and the overlay share one layout (node positions from the true graph,
:func:`app.views.graph_view.true_positions`), so a node is found at the same place in each.
Decision: side by side is the default view (the design's "discovered ⟷ truth"); the overlay is
the third view, one click away.
"""

from __future__ import annotations

import streamlit as st

from app.views import graph_view as G
from app.views.style import EXPLAIN

MODES = {"side": "side by side", "overlay": "overlay"}
K_MODE = "ex_graph_mode"


@st.cache_data(show_spinner=False, max_entries=256, persist="disk")
def _graph_html_cached(key: str, renderer: str, assets_url: str | None) -> str:
    return G.graph_to_html(G.view_from_key(key), assets_url)


def assets_url() -> str | None:
    """Where the pages load vis-network from: the app's server when it serves static files (the
    app's config turns it on), else None (in line)."""
    return G.served_assets() if st.get_option("server.enableStaticServing") else None


def graph_html(key: str) -> str:
    """The graph page for a view, cached in memory and on disk (Streamlit's cache folder), so a
    restarted server draws the default page without importing pyvis. ``RENDERER_VERSION`` (a hash
    of the files that shape a graph page) keys the cache: a changed renderer never serves an old picture."""
    return _graph_html_cached(key, G.RENDERER_VERSION, assets_url())


def md_bold(text: str) -> str:
    parts = text.split("**")
    return "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))


def pane_captions(discovered: G.GraphView, truth: G.GraphView) -> tuple[str, str]:
    """One line under each pane: what the discovered graph holds, how much of the truth it has."""
    # Counted as `hrc graph`, `hrc discover` and SHD count: edges between subgoals; the A -> root
    # edges (what random actions alone reach) are named apart.
    d, t = subgoal_counts(discovered), subgoal_counts(truth)
    n_true = t.get("correct", 0) + t.get("missing", 0) + t.get("undiscoverable", 0)
    left = f"{d.get('correct', 0) + d.get('extra', 0)} edges between subgoals estimated: {d.get('correct', 0)} " \
           f"correct · {d.get('extra', 0)} extra" + _from_a(discovered)
    right = f"{n_true} true edges between subgoals: {t.get('correct', 0)} discovered · " \
            f"{t.get('missing', 0)} missing · {t.get('undiscoverable', 0)} not discoverable" + _from_a(truth)
    return left, right


def subgoal_counts(view: G.GraphView) -> dict[str, int]:
    """Edges by status, the edges out of A left out."""
    out: dict[str, int] = {}
    for e in view.edges:
        if e.source != G.ACTION:
            out[e.status] = out.get(e.status, 0) + 1
    return out


def _from_a(view: G.GraphView) -> str:
    n = sum(1 for e in view.edges if e.source == G.ACTION)
    return f" (+{n} from A)" if n else ""


def render(true_graph, disc_graph, snap, node_styles=None, edge_styles=None, marginalised=None) -> None:
    """``marginalised``: a world's :class:`~hrc.graphs.hidden.Marginalised` truth when it hides subgoals
    (the truth pane then greys them and dashes the marginalised edges, app/views/hidden_style.py)."""
    from app.views import hidden_style as HS

    head, mode_col = st.columns([3, 2], vertical_alignment="bottom")
    head.markdown("##### Subgoal graph: discovered vs truth")
    mode = mode_col.segmented_control("show", list(MODES), format_func=MODES.get, default="side",
                                      key=K_MODE, label_visibility="collapsed") or "side"
    if true_graph is None:
        st.info("This world has no ground-truth graph to draw.")
        return
    args = (true_graph, disc_graph, snap.edges, snap.intervened, snap.controllable, snap.reachable,
            snap.levels, snap.edge_scores)
    styles = {"node_styles": node_styles, "edge_styles": edge_styles}
    if mode == "side":
        discovered, truth = G.side_by_side_views(*args, **styles)
        truth = HS.with_hidden(truth, marginalised)
        cap_left, cap_right = pane_captions(discovered, truth)
        c1, c2 = st.columns(2, gap="small")
        with c1:
            st.markdown("**Discovered** (HRC's estimate)")
            st.iframe(graph_html(discovered.key()), height=G.iframe_height(discovered))
            st.caption(cap_left)
        with c2:
            st.markdown("**Ground truth** (what the world really is)")
            st.iframe(graph_html(truth.key()), height=G.iframe_height(truth))
            st.caption(cap_right)
        big = len(truth.nodes) >= G.LARGE_GRAPH_NODES
    else:
        gv = G.overlay_view(*args, show="overlay", **styles)
        st.iframe(graph_html(gv.key()), height=G.iframe_height(gv))
        c = gv.counts
        st.caption(f"edges: {c.get('correct', 0)} correct · {c.get('missing', 0)} missing · "
                   f"{c.get('extra', 0)} extra · {c.get('undiscoverable', 0)} not discoverable.")
        big = len(gv.nodes) >= G.LARGE_GRAPH_NODES
    st.markdown(G.legend_html(), unsafe_allow_html=True)
    if mode == "side" and marginalised is not None:
        st.markdown(HS.legend_html(truth), unsafe_allow_html=True)
    st.caption(EXPLAIN["hierarchy"] + (" Large graph: edges are told apart by colour only (no dashes), labels "
                                       "show when zoomed in." if big else ""))
    st.markdown(f'<div class="hrc-explain">{md_bold(EXPLAIN["undiscoverable"])}</div>', unsafe_allow_html=True)
