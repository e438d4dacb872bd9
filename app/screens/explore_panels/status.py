"""The status strip of Explore: iteration, system probes by phase, the three sets, the goal."""

from __future__ import annotations

import streamlit as st

from app.screens.explore_panels.state import RunView
from app.views.snapshot import PHASES, Snapshot
from app.views.style import card, fmt_int, set_chips

GOAL_ICONS = {"reached": "✔", "controllable": "●", "reachable": "◐", "not yet": "✗"}


def render(view: RunView, snap: Snapshot) -> None:
    goal = view.true_graph.goal_name if view.true_graph is not None else None
    status = snap.goal_status(goal)
    icon = GOAL_ICONS[status]
    ph = snap.probes_by_phase
    phases = " · ".join(f"{p} {fmt_int(ph.get(p, 0))}" for p in PHASES if ph.get(p))
    succ = "" if snap.goal_success is None else f"success {snap.goal_success:.2f}"
    sets = ('<div class="hrc-sets">'
            f'<div><span class="lbl">intervention set IS</span> {set_chips(snap.intervened, "intervened")}</div>'
            f'<div><span class="lbl">controllable CS</span> {set_chips(snap.controllable, "controllable")}</div>'
            f'<div><span class="lbl">reachable</span> {set_chips(snap.reachable, "reachable")}</div></div>')
    cards = [
        card("iteration", str(snap.iteration), f"event {snap.index + 1} of {snap.n_events}"),
        card("system probes", fmt_int(snap.probes), phases or "none yet"),
        f'<div class="hrc-card" style="flex:3 1 380px">{sets}</div>',
        card(f"goal · {goal}", f"{icon} {status}", succ),
    ]
    st.markdown('<div class="hrc-strip">' + "".join(cards) + "</div>", unsafe_allow_html=True)
