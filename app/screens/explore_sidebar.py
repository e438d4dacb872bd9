"""The Explore sidebar's widgets: world, method, the run buttons and the recorded runs.

Widget keys are the ``ex_`` session keys of :mod:`app.screens.explore_sidebar_state`; the buttons'
callbacks are :mod:`app.screens.explore_actions`.
"""

from __future__ import annotations

import streamlit as st

from app.runs import MAX_ZIP_BYTES, shipped_runs
from app.screens.explore_actions import (do_next, do_reset, do_run, do_show_recorded, do_step, guarded,
                                         on_pick_recorded, on_run_upload, on_upload, on_world)
from app.screens.explore_panels.state import K_UPLOAD, K_UPLOAD_ERR, RunView, upload_limit_mb
from app.screens.explore_settings import (CRAFTER, CRAFTER_INSTALL_NOTE, DISCOVERY_METHODS, ENV_CHOICES, ENV_HELP,
                                          MAX_UPLOAD_BYTES, crafter_goals, minecraft_goals, preset_for, rule_names)
from app.screens.explore_sidebar_state import changed_settings


def render_sidebar(view: RunView) -> None:
    ss = st.session_state
    running = view.live is not None and view.live.running
    with st.sidebar:
        st.markdown("#### World")
        st.selectbox("Environment", ENV_CHOICES, key="ex_world", help=ENV_HELP.get(ss.ex_world),
                     disabled=running, on_change=on_world)
        st.caption(preset_for(ss.ex_world).describe())
        if CRAFTER not in ENV_CHOICES:
            st.caption(CRAFTER_INSTALL_NOTE)
        if ss.ex_world == "2D-Minecraft":
            goals = minecraft_goals()
            if ss.ex_goal not in goals:
                ss.ex_goal = goals[0]
            st.selectbox("Final goal", goals, key="ex_goal", disabled=running)
        elif ss.ex_world == CRAFTER:
            goals = crafter_goals()
            if ss.get("ex_crafter_goal") not in goals:
                ss.ex_crafter_goal = goals[0]
            st.selectbox("Final goal", goals, key="ex_crafter_goal", disabled=running,
                         help="Any of Crafter's achievements that its requirement table describes.")
        elif ss.ex_world == "Synthetic tree":
            c1, c2 = st.columns(2)
            c1.number_input("branching b", 1, 6, key="ex_tree_b", disabled=running)
            c2.number_input("depth d", 1, 8, key="ex_tree_d", disabled=running)
            st.slider("noise ρ", 0.0, 0.45, step=0.05, key="ex_noise", disabled=running)
        elif ss.ex_world == "Synthetic semi-ER":
            c1, c2 = st.columns(2)
            c1.number_input("nodes n", 2, 500, key="ex_er_n", disabled=running)
            c2.number_input("c", 0.05, 1.0, step=0.05, key="ex_er_c", disabled=running)
            st.slider("noise ρ", 0.0, 0.45, step=0.05, key="ex_noise", disabled=running)
        elif ss.ex_world == "Uploaded file":
            st.file_uploader("Graph (.json, .graphml) or recipe book (.json)", type=["json", "graphml"],
                             key="ex_upload_file", on_change=on_upload, disabled=running,
                             max_upload_size=upload_limit_mb(MAX_UPLOAD_BYTES))
            if ss[K_UPLOAD_ERR]:
                st.error(ss[K_UPLOAD_ERR])
            elif ss[K_UPLOAD]:
                st.success(f"{ss[K_UPLOAD][0]}: {ss[K_UPLOAD][2]}")
        st.text_input("Hidden subgoals", key="ex_hidden", placeholder="none, 0.2 or stick+coal", disabled=running,
                      help="Hide subgoals from the agent: a fraction of the non-goal ones (drawn from the seed) or names.")
        st.markdown("#### Method")
        rules = rule_names()
        if ss.ex_rule not in rules:
            ss.ex_rule = rules[0]
        st.selectbox("Ranking rule", rules, key="ex_rule", disabled=running,
                     help="How HRC picks the next subgoal to intervene on: random, by expected causal effect (ece), "
                          "by the shortest estimated path to the goal, or both (hybrid); oracle-* rules use the true graph.")
        st.selectbox("Discovery", DISCOVERY_METHODS, key="ex_discovery", disabled=running,
                     help="Causal discovery method: SSD (the publication's), its exact-L0 variant, or SDI.")
        c1, c2 = st.columns(2)
        c1.number_input("Seed", 0, 10_000, key="ex_seed", disabled=running)
        c2.number_input("Budget (probes)", 1_000, 50_000_000, step=50_000, key="ex_budget", disabled=running)
        st.markdown("#### Run")
        changed = changed_settings(view)
        if changed:
            st.warning(f"changed: Reset to apply ({', '.join(changed)} differ from the run on screen)",
                       icon=":material/edit_note:")
        b1, b2 = st.columns(2)
        b1.button("Step", icon=":material/skip_next:", key="btn_step", on_click=guarded(do_step),
                  disabled=running, width="stretch", help="Advance the live engine by one event.")
        b2.button("Reset", icon=":material/restart_alt:", key="btn_reset", on_click=guarded(do_reset),
                  width="stretch", help="Apply the sidebar: a new live run with these settings.")
        st.button("Next intervention", icon=":material/fast_forward:", key="btn_next", on_click=guarded(do_next),
                  disabled=running, width="stretch", help="Step until the next intervention has been sampled.")
        st.button("Run to end", icon=":material/play_arrow:", key="btn_run", on_click=guarded(do_run),
                  disabled=running, width="stretch", type="primary",
                  help="Run in the background until the goal is controllable or the budget is spent.")
        st.markdown("#### Recorded runs")
        names = shipped_runs()
        if names:
            st.selectbox("Shipped run", names, key="ex_recorded_pick", on_change=guarded(on_pick_recorded),
                         disabled=running)
            st.button("Show this recorded run", key="btn_show_recorded", on_click=guarded(do_show_recorded),
                      disabled=running or view.live is None, width="stretch")
        st.file_uploader("Load a run folder (.zip)", type=["zip"], key="ex_run_zip", on_change=on_run_upload,
                         disabled=running, max_upload_size=upload_limit_mb(MAX_ZIP_BYTES))
