"""Draw a world: build a small AND/OR subgoal graph as a table, see it drawn, save it as a graph
file, and run HRC on it in Explore (as a ``graph:`` world).

The table is checked by the graph-file reader itself (:mod:`app.views.drawn_world`), so a drawn
world gets the same messages as an uploaded graph file. The picture marks which true edges no
method can discover (persistence), before any run.
"""

from __future__ import annotations

import pandas as pd
import streamlit as st

from app.screens.explore_panels.graph import graph_html
from app.screens.explore_settings import preset_for
from app.views import drawn_world as D
from app.views import graph_view as G

K_ROWS = "draw_rows"          # the table the editor starts from (list of dicts); edits live in the editor
K_GOAL = "draw_goal"
K_MSG = "draw_msg"
MAX_SUBGOALS = 60
"""A drawn world is for the classroom: the table stays readable, the run stays short."""


def _init() -> None:
    ss = st.session_state
    if K_ROWS not in ss:
        ss[K_ROWS] = [dict(r) for r in D.EXAMPLE]
    if K_GOAL not in ss:
        ss[K_GOAL] = D.EXAMPLE_GOAL
    if K_MSG not in ss:
        ss[K_MSG] = None


def _names(rows) -> list[str]:
    return [n for n in (D._cell(r.get("subgoal")) for r in rows) if n]


def check(rows: list[dict], goal: str | None):
    """(graph, None) or (None, message): the graph-file reader's verdict on the table."""
    from hrc.graphs import GraphError

    names = _names(rows)
    if not names:
        return None, f"{D.LABEL}: add at least one subgoal"
    if len(names) > MAX_SUBGOALS:
        return None, f"{D.LABEL}: {len(names)} subgoals; a drawn world holds at most {MAX_SUBGOALS}"
    try:
        return D.graph_from_table(rows, goal), None
    except GraphError as e:
        return None, str(e)


STARTS = ("the example", "a tree (b = 2, d = 3)", "Mini-Craft's recipes")


def start_rows(start: str) -> tuple[list[dict], str]:
    """The table (and goal) a drawing starts from: the example, or a known world to edit."""
    if start == STARTS[1]:
        from hrc.graphs import tree_graph
        g = tree_graph(2, 3, seed=0)
    elif start == STARTS[2]:
        from hrc.envs import make_batched
        g = make_batched("minicraft", 1, 0).subgoal_graph
    else:
        return [dict(r) for r in D.EXAMPLE], D.EXAMPLE_GOAL
    return D.rows_of(g), g.goal_name


def _reset_example() -> None:
    ss = st.session_state
    ss[K_ROWS], ss[K_GOAL] = start_rows(ss.get("draw_start", STARTS[0]))
    ss["draw_editor_version"] = ss.get("draw_editor_version", 0) + 1


def _run_in_explore(raw: bytes) -> None:
    """Hand the graph file to Explore as its world (the upload path: same checks, same storage)."""
    from app.screens import explore

    ss = st.session_state
    # Explore's state first, every time: this callback runs before any page is drawn, and a sidebar
    # value whose widget a real browser session has not drawn for a while (the 2D-Minecraft goal
    # while a tree is shown) can be gone by then; _init_state restores what is missing and keeps the rest.
    explore._init_state()
    if not explore.handle_world_upload("drawn-world.json", raw):
        ss[K_MSG] = ss.get(explore.K_UPLOAD_ERR)
        return
    try:
        # Explore shows this world's run from the start, made with the uploaded-file preset the
        # sidebar names (never the run that was on screen before).
        explore.start_drawn_run()
    except (ValueError, RuntimeError) as e:
        ss[K_MSG] = f"The run could not start: {e}"
        return
    ss[K_MSG] = None
    ss["draw_go_explore"] = True


def render() -> None:
    _init()
    ss = st.session_state
    if ss.pop("draw_go_explore", False):
        from app.screens import explore
        st.switch_page(st.Page(explore.render, title="Explore", url_path="explore"))
    st.markdown("## Draw a world")
    st.caption("One row per subgoal: its name, AND (needs all its parents) or OR (needs any one), and its parents, "
               "separated by commas. A parent \"A\" means the subgoal can be reached by random actions alone "
               "(a root). The picture and the checks follow every edit.")
    left, right = st.columns([2, 3], gap="medium")
    with left:
        df = pd.DataFrame(ss[K_ROWS], columns=["subgoal", "type", "parents"])
        edited = st.data_editor(
            df, num_rows="dynamic", hide_index=True, width="stretch",
            key=f"draw_editor_{ss.get('draw_editor_version', 0)}",
            column_config={
                "subgoal": st.column_config.TextColumn("subgoal", required=True, help="a unique name"),
                "type": st.column_config.SelectboxColumn("type", options=["and", "or"], default="and", required=True),
                "parents": st.column_config.TextColumn("parents", help='comma-separated names; "A" for a root'),
            })
        rows = edited.to_dict("records")  # never written back into K_ROWS: that would reset the editor
        names = _names(rows)
        if ss[K_GOAL] not in names and names:
            ss[K_GOAL] = names[-1]
        st.selectbox("Final goal", names or [""], key=K_GOAL)
        c1, c2 = st.columns([3, 2], vertical_alignment="bottom")
        c1.selectbox("Start again from", STARTS, key="draw_start")
        c2.button("Start again", icon=":material/restart_alt:", key="draw_reset", on_click=_reset_example,
                  width="stretch", help="Replaces the table (your edits are lost).")
    graph, problem = check(rows, ss[K_GOAL] or None)
    with right:
        st.markdown("##### The world you drew")
        if problem:
            st.error(problem)
            return
        from hrc.graphs import discoverable_parents

        disc = discoverable_parents(graph)
        gv = G.overlay_view(graph, disc, disc.edge_names(include_action=True), show="truth")
        st.iframe(graph_html(gv.key()), height=G.iframe_height(gv))
        n_hidden = gv.counts.get("undiscoverable", 0)
        n_all, n_sub = len(graph.edge_names(include_action=True)), len(graph.edge_names(include_action=False))
        st.caption(f"{graph.n} subgoals, {n_sub} edges between subgoals (+{n_all - n_sub} from A), "
                   f"goal {graph.goal_name}. Solid edges can be discovered from data; "
                   + (f"{n_hidden} dotted grey edge{'s' if n_hidden != 1 else ''} cannot (persistence: once a "
                      "subgoal is achieved it stays achieved, so no data shows that parent mattering)."
                      if n_hidden else "every edge can be discovered."))
        raw = D.graph_file_bytes(graph)
        c1, c2 = st.columns(2)
        c1.download_button("Save as graph file (.json)", raw, file_name="drawn-world.json", mime="application/json",
                           icon=":material/download:", key="draw_download", on_click="ignore", width="stretch")
        c2.button("Run HRC on it in Explore", icon=":material/play_arrow:", key="draw_run", type="primary",
                  on_click=_run_in_explore, args=(raw,), width="stretch",
                  help="Explore starts a run on this graph (as an uploaded graph file, budget "
                       f"{preset_for('Uploaded file').budget:,} probes); press Step or Run to end there.")
        if ss[K_MSG]:
            st.error(ss[K_MSG])
