"""Explore: what does HRC know now, what did it just do, and why?

The page renders one list of event dicts: a recorded run (the default: the shipped demo, so the
whole story is visible at once) or this session's live engine (created by the first Step / Next
intervention / Run to end with the sidebar settings). A moment slider and the timeline pick the
event shown; every panel is rebuilt from the events up to that moment.

This module keeps the page's state, the run view and the moment, and lays out the panels. The
sidebar's widgets are :mod:`app.screens.explore_sidebar`, its values
:mod:`app.screens.explore_sidebar_state`, and what its buttons and uploads do
:mod:`app.screens.explore_actions` (their public names are importable from here too). Each panel
below the header is a module of ``app.screens.explore_panels`` (status, graph, world, ranking,
curves, timeline, teach, save, progress) drawing from the ``RunView`` of ``explore_panels.state``.
"""

from __future__ import annotations

import time

import streamlit as st

from app.runs import (RUNS_DIR, LoadedRun, RunError, load_run_dir, no_shipped_run_message, session_temp, shipped_runs,
                      true_graph_of)
from app.screens.explore_actions import K_SESSION_RUNS, handle_run_upload, handle_world_upload, start_drawn_run
from app.screens.explore_panels import curves as curves_panel
from app.screens.explore_panels import graph as graph_panel
from app.screens.explore_panels import progress as progress_panel
from app.screens.explore_panels import ranking as ranking_panel
from app.screens.explore_panels import save as save_panel
from app.screens.explore_panels import status as status_panel
from app.screens.explore_panels import teach as teach_panel
from app.screens.explore_panels import timeline as timeline_panel
from app.screens.explore_panels import world as world_panel
from app.screens.explore_panels.recorded import default_run, truth_for_shipped
from app.screens.explore_panels.state import (K_ERROR, K_FOLLOW, K_LIVE, K_MOMENT, K_NOTICE, K_RECORDED,
                                              K_MOMENT_GEN, K_SOURCE, K_TRUTH, K_UPLOAD, K_UPLOAD_ERR,
                                              RunView, live_key, run_message)
from app.screens.explore_settings import (DEFAULT_BUDGET, DEFAULT_GOAL_CRAFTER, DEFAULT_GOAL_MINECRAFT,
                                          settings_from_run_config)
from app.screens.explore_sidebar import render_sidebar
from app.screens.explore_sidebar_state import (K_APPLIED, SIDEBAR_KEYS, WORLD_KEYS, changed_settings,
                                               keep_sidebar_state, run_settings_line, sidebar_from_run,
                                               sidebar_values)
from app.session import LiveRun
from app.views.snapshot import KIND_ICONS, Snapshot, build_snapshot, describe_event
from app.warmup import start_engine_warmup

__all__ = [
    "K_APPLIED", "K_ERROR", "K_SESSION_RUNS", "K_UPLOAD_ERR", "SIDEBAR_KEYS", "WORLD_KEYS", "changed_settings",
    "handle_run_upload", "handle_world_upload", "keep_sidebar_state", "moment_widget_key", "render",
    "run_settings_line", "sidebar_values", "start_drawn_run",
]


# ------------------------------------------------------------------------- session state
def _init_state() -> None:
    ss = st.session_state
    if K_RECORDED not in ss:
        ss[K_RECORDED] = default_run()
        ss[K_TRUTH] = None
    for key, value in ((K_LIVE, None), (K_SOURCE, "recorded"), (K_FOLLOW, True), (K_ERROR, None),
                       (K_NOTICE, None), (K_UPLOAD, None), (K_UPLOAD_ERR, None)):
        if key not in ss:
            ss[key] = value
    defaults = {"world": "Mini-Craft", "goal": DEFAULT_GOAL_MINECRAFT, "crafter_goal": DEFAULT_GOAL_CRAFTER,
                "rule": "hybrid", "discovery": "ssd",
                "seed": 0, "budget": DEFAULT_BUDGET, "tree_b": 2, "tree_d": 4, "er_n": 20, "er_c": 0.5,
                "noise": 0.1}
    if ss[K_RECORDED] is not None:
        defaults.update(settings_from_run_config(ss[K_RECORDED].config))
    for k, v in defaults.items():
        key = f"ex_{k}"
        # Re-assigning keeps a value alive while its widget is not drawn (Streamlit drops the state
        # of widgets missing from a run, e.g. the tree's b and d while 2D-Minecraft is chosen).
        ss[key] = ss[key] if key in ss else v


def _truth(run: LoadedRun):
    ss = st.session_state
    if ss.get(K_TRUTH) is None:
        if run.name in shipped_runs():
            ss[K_TRUTH] = truth_for_shipped(run.name)
        else:
            from hrc.graphs import discoverable_parents
            true = true_graph_of(run)
            ss[K_TRUTH] = (true, discoverable_parents(true))
    return ss[K_TRUTH]


def _current_view() -> RunView:
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if ss[K_SOURCE] == "live" and live is not None:
        eng = live.engine
        true = getattr(eng, "true_graph", None)
        disc = getattr(eng, "discoverable_graph", None)
        if disc is None and true is not None:
            from hrc.graphs import discoverable_parents
            disc = discoverable_parents(true)
        return RunView("live run", live.events, None, str(live.settings.get("rule")), true, disc,
                       str(live.settings.get("env")), live, key=live_key(live))
    run: LoadedRun | None = ss[K_RECORDED]
    if run is None:  # no shipped run and none loaded: an empty view, the page says how to record one
        return RunView("no recorded run", [], None, str(ss.get("ex_rule") or ""), None, None, "", key="none")
    true, disc = _truth(run)
    return RunView(run.name, run.events, run.curve, run.rule, true, disc, str(run.config.get("env") or ""),
                   key=f"recorded-{id(run)}-{run.name}")


# ------------------------------------------------------------------------- the moment
def moment_widget_key(run_key: str, n: int) -> str:
    """The Moment slider's widget key: one widget per (run, event count, moment set by the page).

    Why not one fixed key: Streamlit counts a slider's max_value in its identity, so each new event
    makes a new widget anyway, whose default (with the value set through session_state) is its
    minimum; a browser that reports that default back would move the page to "event 1" and turn
    follow-live off (Run to end would end on event 1). Here each new widget is created at the moment the
    page holds (``K_MOMENT``, the one source of truth), so a value the browser reports without a
    user move equals what the page already shows, and it changes nothing."""
    return f"explore_moment_w:{run_key}:{n}:{st.session_state.get(K_MOMENT_GEN, 0)}"


def _on_moment(wkey: str, n: int) -> None:
    """The user moved the slider: that moment is shown; moving it to the right end follows live again."""
    ss = st.session_state
    ss[K_MOMENT] = int(ss[wkey])
    ss[K_FOLLOW] = ss[K_MOMENT] >= n


# ------------------------------------------------------------------------- panels
def _graph_panel(view: RunView, snap: Snapshot) -> None:
    from app.views.hidden_style import marginalised_of

    graph_panel.render(view.true_graph, view.disc_graph, snap, marginalised=marginalised_of(view))


def _ranking_panel(view: RunView, snap: Snapshot) -> None:
    ranking_panel.render(snap.last_choice, view.rule, snap.iteration, ranked=snap.last_ranked_choice)
    teach_panel.render_be_the_rule(view.live, snap.index == len(view.events) - 1)


def _branch_source(view: RunView) -> dict | None:
    """What "Branch this run" needs of the shown run: configuration, events, its run folder."""
    live = view.live
    if live is not None:
        if live.running:
            return {"reason": "The run is going on: stop it (or let it finish) to branch it."}
        config = getattr(getattr(live.engine, "config", None), "to_dict", None)
        if config is None:
            return None
        return {"name": "live-run", "config": config(), "events": live.events, "folder": None, "write": live.save,
                "finished": live.finished}
    run: LoadedRun = st.session_state[K_RECORDED]
    if not run.config.get("env"):
        return {"reason": "This recorded run does not say which world it ran on, so it cannot be replayed."}
    shipped = RUNS_DIR / run.name if run.name in shipped_runs() else None
    return {"name": run.name, "config": run.config, "events": run.events, "folder": shipped,
            "write": lambda out, run=run: teach_panel.write_recorded(run, out)}


def _branch_folder() -> str:
    """Where this session's branch run folders go: inside the session's temp folder, made on use."""
    return str(session_temp(st.session_state).sub("branches"))


def _show_branch(folder: str) -> None:
    ss = st.session_state
    try:
        run = load_run_dir(folder)
    except RunError as e:
        ss[K_ERROR] = str(e)
        return
    from hrc.graphs import discoverable_parents
    true = true_graph_of(run)
    ss[K_RECORDED], ss[K_TRUTH] = run, (true, discoverable_parents(true))
    ss[K_SOURCE], ss[K_FOLLOW] = "recorded", True
    sidebar_from_run(run)
    ss[K_NOTICE] = f"Showing the branch {run.name!r}."


# ------------------------------------------------------------------------- page
def render() -> None:
    started = time.monotonic()
    _init_state()
    ss = st.session_state
    try:
        view = _current_view()
    except Exception as e:  # a run whose world cannot be rebuilt: say so, fall back to the default
        st.error(f"This run cannot be shown: {e}")
        ss[K_RECORDED], ss[K_TRUTH], ss[K_SOURCE] = default_run(), None, "recorded"
        view = _current_view()
    render_sidebar(view)

    badge = ('<span class="hrc-badge" style="background:#E8F5E9;color:#1B5E20">● live</span>' if view.live
             else '<span class="hrc-badge" style="background:#EEF2FF;color:#3730A3">▶ recorded</span>')
    st.markdown(f"## Explore <span style='font-size:1rem;color:#6B7280'>· {view.name} · rule "
                f"<b>{view.rule}</b></span>{badge}", unsafe_allow_html=True)
    made_with = run_settings_line(view)
    if made_with:
        st.caption(made_with)
    if ss[K_ERROR]:
        st.error(ss[K_ERROR])
    if ss[K_UPLOAD_ERR]:
        st.error(f"The uploaded world file was refused: {ss[K_UPLOAD_ERR]}")
    if ss[K_NOTICE]:
        st.toast(ss[K_NOTICE])
        ss[K_NOTICE] = None
    if view.live is None and ss[K_RECORDED] is None:
        st.info(no_shipped_run_message())
    elif view.live is None:
        st.caption("A recorded run is loaded: scrub the moment slider or the timeline to replay it. "
                   "Step starts a live run with the sidebar settings.")
    if view.live is not None and view.live.running:
        progress_panel.draw_running(view.live, len(view.events))
    else:
        progress_panel.collect_end(view.live)
    msg = run_message(view.key)
    if msg:
        getattr(st, msg[0])(msg[1])
    _panels(view)
    progress_panel.redraw_done(view.live, started)
    start_engine_warmup()  # after the first render: the first Step then finds torch imported


def _panels(view: RunView) -> None:
    """Everything below the header, drawn from the view's events."""
    ss = st.session_state
    n = len(view.events)
    if n == 0:
        if view.live is not None:
            st.info("The run is starting in its worker process: the panels appear with its first event."
                    if view.live.running else "The live run has no events yet: press Step.")
        return
    if ss[K_FOLLOW] or not 1 <= ss.get(K_MOMENT, 0) <= n:
        ss[K_MOMENT] = n
    if n > 1:
        wkey = moment_widget_key(view.key, n)
        st.slider("Moment (event)", 1, n, value=ss[K_MOMENT], key=wkey, on_change=_on_moment, args=(wkey, n),
                  format="event %d", help="Every panel shows the run as it was after this event.")
    snap = build_snapshot(view.events, ss[K_MOMENT] - 1)
    if snap.event is not None:
        st.markdown(f"**{KIND_ICONS.get(snap.event.get('kind'), '•')} {describe_event(snap.event)}**")
    status_panel.render(view, snap)

    _graph_panel(view, snap)
    left, right = st.columns([2, 3], gap="medium")
    with left:
        world_panel.render(view, snap)
    with right:
        _ranking_panel(view, snap)
    c1, c2 = st.columns([1, 1], gap="medium")
    with c1:
        curves_panel.render(view, snap)
    with c2:
        timeline_panel.render(view)
    teach_panel.render_branch(_branch_source(view), _branch_folder, _show_branch, view.key)
    save_panel.render(view, snap, ss[K_RECORDED])
