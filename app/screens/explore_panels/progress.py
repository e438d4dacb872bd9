"""The progress block of a run going on in its worker: the progress bar and the Stop watcher."""

from __future__ import annotations

import time

import streamlit as st

from app.screens.explore_panels.state import K_DRAWN, K_ERROR, K_LIVE, live_key, say
from app.session import LiveRun
from app.views.style import fmt_int

POLL_SECONDS = 1.0
"""How often the invisible Run-to-end watcher fragment looks for new events. Measured: every
fragment run costs the Streamlit server about 50 ms of CPU however little it draws (a run_every
0.5 s fragment that draws nothing took 10 % of a core at load 7), time taken from the engine's
worker on 2 cores; once a second keeps that at 5 % and a shown state under 2 s old."""
PANEL_REFRESH_SECONDS = 1.0
"""While a run goes on in its worker process, the page redraws its panels when new events have
arrived, at most this often (so a shown state is never more than this plus one poll old).

Decision: redraw on new events, rate-limited, rather than on a fixed timer: a redraw costs the
server and the browser a few tenths of a CPU second, and on a 2-core machine that time is taken
from the engine's worker; redrawing unchanged panels would only slow the run."""
PANEL_FIRST_REDRAW_S = 2.0
"""No panel redraw in a run's first seconds: the page drawn by the click shows the run starting and
the progress bar moves in the watcher. A run of a few seconds (the tree's preset) then ends without
a redraw halfway that would take the CPU from its worker on a 2-core machine; a longer one starts
redrawing after this."""
REDRAW_COST_FACTOR = 3.0
"""The next redraw waits at least this many times the last redraw's own server time, so a page whose
redraw is slow (a loaded machine, a big world) spends at most about a third of a core on redrawing
and leaves the rest to the run. On a loaded 2-core machine one redraw can cost the server over a
second (and the browser more); on a quiet one about 0.3 s, so there PANEL_REFRESH_SECONDS decides."""
K_DRAW_COST = "explore_draw_cost"
"""(live run key, server seconds) of the last redraw of a page with that run going on."""


def progress_bar(live: LiveRun) -> None:
    """The run's progress (drawn by each page redraw while the run goes on; Stop is in the watcher)."""
    p = live.progress.read()
    frac = min(1.0, p["probes"] / max(1, p["budget"]))
    state = "Stopping: handing the engine back…" if live.stop_requested else "Running…"
    st.progress(frac, text=f"{state} {p['steps']} events · {fmt_int(p['probes'])} of {fmt_int(p['budget'])} "
                           f"probes · last: {p['last_event'] or 'starting'}")


HAND_BACK_WAIT_S = 3.0
"""How long a watcher run waits for the engine to come back from its worker (after Stop, or once the
worker has sent its last message) before it leaves the rest to the next poll. The hand-back (the
phase's next primitive step after Stop, the checkpoint written and read) takes under 2 s on a quiet
2-core machine; a Stop click stays unanswered no longer than this."""


K_STOP_AT = "explore_stop_at"
"""(live run key, events when Stop was pressed): what the watcher says while the engine comes back."""


K_REDRAW = "explore_redraw"
"""Set by a Stop that found the run already over: the watcher then redraws the whole page."""


def _do_stop() -> None:
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is None:
        return
    if not live.running and not ss.get("explore_was_running"):
        # The browser still showed Stop, but the page had already taken the finished run back.
        say(live_key(live), "info", f"The run finished at event {live.n_events} before Stop took effect.")
        ss[K_REDRAW] = True
        return
    live.stop()
    ss[K_STOP_AT] = (live_key(live), live.n_events)


def stopped_message(n_events: int, probes: int) -> str:
    return (f"Stopped at event {n_events} ({fmt_int(probes)} probes). Step or Run to end goes on from here; "
            "Reset starts a new run.")


@st.fragment(run_every=POLL_SECONDS)
def run_watcher() -> None:
    """Draws the progress bar and the Stop button; reruns the page when the worker has sent new events
    (spaced by PANEL_REFRESH_SECONDS and REDRAW_COST_FACTOR) and once when the engine is back.
    Decision: a watcher that draws little, so the frequent poll costs the server and the browser
    little while the bar still moves every poll. Stop lives here so that pressing it reruns only this
    fragment, not the whole page: the worker is told at once."""
    ss = st.session_state
    live: LiveRun | None = ss.get(K_LIVE)
    if live is None:
        return
    p = live.progress.read()  # also the heartbeat that keeps an open tab's worker alive
    drawn, at = ss.get(K_DRAWN) or (0, 0.0)
    if p["running"]:
        progress_bar(live)  # here, not in the page: it moves every poll, between the panels' redraws
        st.button("Stop", icon=":material/stop:", key="btn_stop", on_click=_do_stop, type="primary",
                  disabled=live.stop_requested)
        at_stop = ss.get(K_STOP_AT)
        if live.stop_requested and at_stop and at_stop[0] == live_key(live):
            # Said in the fragment run the Stop click causes, so the class sees it at once; the
            # engine's hand-back from its worker process takes a little longer.
            st.caption(f"Stopping at event {at_stop[1]}: the engine is being handed back…")
        ss["explore_was_running"] = True
        if live.stop_requested or p["handing_back"]:
            # The worker has ended or been told to: wait here for the engine (the caption above is
            # already on screen), so the page redraws once, with its controls, the moment it is back,
            # instead of a redraw of the running page now and another at the next poll.
            live.join(HAND_BACK_WAIT_S)
            if not live.running:
                collect_end(live)
                st.rerun()
        run_key, cost = ss.get(K_DRAW_COST) or (None, 0.0)
        cost = cost if run_key == live_key(live) else 0.0  # another run's redraw says nothing of this one
        gap = max(PANEL_REFRESH_SECONDS, REDRAW_COST_FACTOR * cost)
        now = time.monotonic()
        if ((live.n_events != drawn or live.stop_requested) and now - at >= gap
                and now - p["started"] >= PANEL_FIRST_REDRAW_S):
            st.rerun()
    elif collect_end(live) or ss.pop(K_REDRAW, False):
        st.rerun()  # redraw the whole page with the finished run


def collect_end(live: LiveRun | None) -> bool:
    """Once a run has ended in its worker: keep its error or "stopped at event K" message (tied to
    the run). True the first time it is seen ended; the watcher then redraws the page, and a page
    drawn after the end (a rerun of any kind) collects it too."""
    ss = st.session_state
    if live is None or live.running or not ss.get("explore_was_running"):
        return False
    ss["explore_was_running"] = False
    p = live.progress.read()
    if p["error"]:
        ss[K_ERROR] = f"The run stopped with an error: {p['error']}"
    elif p["stopped"]:
        say(live_key(live), "info", stopped_message(live.n_events, p["probes"]))
    elif live.stop_requested:  # the run reached its end while Stop was on its way: say so, not nothing
        say(live_key(live), "info", f"The run finished at event {live.n_events} before Stop took effect.")
    return True


def draw_running(live: LiveRun, n_events: int) -> None:
    """The block under the header while a run goes on: when it was drawn, the bar, the watcher."""
    ss = st.session_state
    ss[K_DRAWN] = (n_events, time.monotonic())
    st.caption(f"Live: the panels redraw as events arrive from the run's worker process (at most every "
               f"{PANEL_REFRESH_SECONDS:g} s) · {n_events} events · redrawn at {time.strftime('%H:%M:%S')}")
    ss["explore_was_running"] = True
    run_watcher()


def redraw_done(live: LiveRun | None, started: float) -> None:
    """At the end of a page drawn while a run goes on: keep what the redraw cost (``time.monotonic()``
    at its start), which spaces the next one (REDRAW_COST_FACTOR)."""
    if live is not None and live.running:
        st.session_state[K_DRAW_COST] = (live_key(live), time.monotonic() - started)
