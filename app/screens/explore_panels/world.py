"""The world panel of Explore: the live frame, or the replay of the last intervention sampling."""

from __future__ import annotations

import streamlit as st

from app.screens.explore_panels.state import RunView
from app.views.snapshot import Snapshot
from app.views.world import action_name, backpack_html, frame_from_replay, replay_svg


SYNTHETIC_PREFIXES = ("tree", "semi-er", "graph:")
"""Env specs of worlds made of subgoal bits only (A-SCM): no grid, no agent to draw."""


def is_synthetic(env_spec: str) -> bool:
    return str(env_spec or "").startswith(SYNTHETIC_PREFIXES)


def is_crafter(env_spec: str) -> bool:
    """Crafter draws its own picture but its replay has no grid layout (actions and achievements only)."""
    return str(env_spec or "").startswith("crafter")


def recorded_frame(view: RunView):
    """The picture stored beside a shipped run (app.record_demo.FRAME_FILE), or None."""
    from app.record_demo import FRAME_FILE
    from app.runs import RUNS_DIR, shipped_runs

    if view.live is not None or view.name not in shipped_runs():
        return None
    path = RUNS_DIR / view.name / FRAME_FILE
    return str(path) if path.is_file() else None


def crafter_action_name(a) -> str:
    try:
        from hrc.envs.crafter_graph import requirement_table
        return str(requirement_table()["actions"][int(a)])
    except Exception:  # the package missing here (a recorded run replays without it)
        return f"action {a}"


def render(view: RunView, snap: Snapshot) -> None:
    st.markdown("##### The world")
    goal = view.true_graph.goal_name if view.true_graph is not None else None
    names = list(view.true_graph.names) if view.true_graph is not None else []
    sampling = snap.last_sampling
    replay = list((sampling or {}).get("replay") or [])
    trajs = [t for t in replay if t.get("steps")]
    synthetic = is_synthetic(view.env_spec)
    if view.live is not None and snap.index == len(view.events) - 1 and not view.live.running and not synthetic:
        frame = view.live.render_frame()
        if frame is not None:
            st.image(frame, caption="now", width="stretch")
    crafter = is_crafter(view.env_spec)
    if crafter and view.live is None:
        path = recorded_frame(view)
        if path is not None:
            st.image(path, caption="Crafter's own picture of world 0 at the run's start", width="stretch",
                     output_format="PNG")  # pixel art: JPEG would blur its cells
    if synthetic:
        # No grid to draw: the environment's own frame is a strip of tiny grey squares under a
        # step counter, unreadable when scaled up. Its state is which subgoals are on: named chips.
        held = snap.intervened + snap.controllable
        st.caption(f"A synthetic world has no grid: its state is which of its {len(names)} subgoals are on. "
                   "Now (filled: intervened on or controllable):")
        st.markdown(backpack_html(names, held, goal), unsafe_allow_html=True)
    if not trajs:
        if synthetic:
            return
        held = snap.intervened + snap.controllable
        st.markdown(backpack_html(names, held, goal), unsafe_allow_html=True)
        st.caption("No trajectory replay at this moment. Chips show what HRC controls "
                   "(filled: intervened on or controllable).")
        return
    iset = (sampling or {}).get("intervention_set") or []
    st.caption(f"Replay of the last intervention sampling, do({', '.join(iset) or 'nothing: random actions'}): "
               f"{len(trajs)} of {sampling.get('trajectories', len(trajs))} trajectories kept for replay.")
    c1, c2 = st.columns([1, 3])
    k = c1.number_input("trajectory", 1, len(trajs), 1, key=f"ex_traj_{snap.index}") - 1
    steps = trajs[k]["steps"]
    t = c2.slider("step", 0, len(steps) - 1, len(steps) - 1, key=f"ex_step_{snap.index}_{k}")
    step = steps[t]
    layout = trajs[k].get("layout")
    if layout is None and "agent" not in step and crafter:
        st.caption(f"step {t + 1}/{len(steps)} · action: {crafter_action_name(step.get('action'))} · "
                   "Crafter's replay keeps each step's action and achievements, not its picture:")
        st.markdown(backpack_html(names, step.get("items", []), goal), unsafe_allow_html=True)
        return
    if layout is None and "agent" not in step:
        # A synthetic (A-SCM) world has no grid: its state is the subgoal bits, shown as chips.
        st.caption(f"step {t + 1}/{len(steps)} · action a = {step.get('action')} · "
                   "a synthetic world's state is its subgoal bits:")
        st.markdown(backpack_html(names, step.get("items", []), goal), unsafe_allow_html=True)
        return
    # The frame's own counter: the world's step after this replay step's action.
    # The frame's counter is the replay's own step of this trajectory ("t/length"): a sampling
    # trajectory is not an episode and may run past the world's episode step limit.
    frame = frame_from_replay({**layout, "max_steps": len(steps)}, step, t + 1) if layout else None
    if frame is not None:
        st.image(frame, width="stretch")
    else:
        st.markdown(f'<div style="text-align:center">{replay_svg(layout, step)}</div>', unsafe_allow_html=True)
    st.caption(f"step {t + 1}/{len(steps)} · action: {action_name(step.get('action'))}")
    st.markdown(backpack_html(names, step.get("items", []), goal), unsafe_allow_html=True)
