"""The learning-curves panel of Explore: one chart at a time, with the moment shown dotted."""

from __future__ import annotations

import streamlit as st

from app.runs import RunError, shipped_runs
from app.screens.explore_panels.graph import md_bold
from app.screens.explore_panels.recorded import shipped_run
from app.screens.explore_panels.state import RunView
from app.views.curves import goal_success_figure, phase_figure, shd_figure, training_figure
from app.views.snapshot import Snapshot
from app.views.style import EXPLAIN

LABELS = {"goal": "Goal success", "train": "Subgoal training", "phase": "Probes by phase", "shd": "SHD"}


def render(view: RunView, snap: Snapshot) -> None:
    st.markdown("##### Learning curves")
    st.markdown(f'<div class="hrc-explain">{md_bold(EXPLAIN["probes"])} The dotted line marks the moment shown.</div>',
                unsafe_allow_html=True)
    events = view.events[: snap.index + 1]
    curve = view.curve if view.curve is not None and snap.index == len(view.events) - 1 else None
    # One chart at a time (a selector, not tabs): tabs would build and draw all four on every rerun.
    kind = st.segmented_control("curve", list(LABELS), format_func=LABELS.get, default="goal",
                                key="ex_curve", label_visibility="collapsed") or "goal"
    key = f"{view.key}:{len(events)}:{snap.index}:{curve is not None}"
    others = other_curves(view.env_spec, view.name) if kind == "goal" else ()
    key += f":{len(others)}"
    st.plotly_chart(_figure(kind, key, view.rule, snap.index, _events=events, _curve=curve, _others=others),
                    key=f"ex_fig_{kind}", config={"displayModeBar": False})


@st.cache_data(show_spinner=False, max_entries=32)
def other_curves(env_spec: str, exclude: str) -> tuple:
    """Goal-success curves of the other shipped runs on the same world, drawn dimmed for context."""
    out = []
    for name in shipped_runs():
        if name == exclude:
            continue
        try:
            run = shipped_run(name)
        except RunError:
            continue
        if str(run.config.get("env") or "") != env_spec or not len(run.curve):
            continue
        pts = tuple(zip(run.curve["probes"].astype(int).tolist(), run.curve["success"].astype(float).tolist()))
        out.append((name, run.rule, pts))
    return tuple(out)


@st.cache_data(show_spinner=False, max_entries=256)
def _figure(kind: str, key: str, rule: str, upto: int, _events: list, _curve, _others=()):
    """One curve figure, cached on the run's identity and the moment (the events themselves are
    not hashed: ``key`` names them)."""
    if kind == "goal":
        return goal_success_figure(_events, rule, upto, _curve, _others)
    if kind == "train":
        return training_figure(_events)
    if kind == "phase":
        return phase_figure(_events, upto)
    return shd_figure(_events, upto)
