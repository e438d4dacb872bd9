"""Play: drive the agent yourself in Mini-Craft or 2D-Minecraft.

Buttons (and the arrow keys, P, T through Streamlit's own button shortcuts) act on a one-world
batched crafting world kept in this session; the subgoal graph lights up as items are collected
(held = green, craftable next = orange). The oracle controller (``hrc.envs.oracle_controller``) can
take over to reach a chosen item.
"""

from __future__ import annotations

import numpy as np
import streamlit as st

from app.screens.explore_panels.graph import graph_html
from app.screens.explore_settings import DEFAULT_GOAL_MINECRAFT, minecraft_goals
from app.views import graph_view as G
from app.views import world as W

WORLDS = {"Mini-Craft": "minicraft", "2D-Minecraft": "minecraft"}
ACTIONS = (("Up", ":material/arrow_upward:", 0, "Up"), ("Down", ":material/arrow_downward:", 1, "Down"),
           ("Left", ":material/arrow_back:", 2, "Left"), ("Right", ":material/arrow_forward:", 3, "Right"),
           ("Pick up", ":material/back_hand:", 4, "P"), ("Transform", ":material/construction:", 5, "T"))
K_WORLD, K_SPEC, K_LOG, K_MSG = "play_world", "play_spec", "play_log", "play_msg"




def _spec() -> str:
    ss = st.session_state
    spec = WORLDS[ss.play_choice]
    if ss.play_choice == "2D-Minecraft":
        spec += f":goal={ss.play_goal}"
    return spec


def _new_episode() -> None:
    from hrc.envs import make_batched

    ss = st.session_state
    spec = _spec()
    world = make_batched(spec, 1, int(ss.play_seed))
    world.reset(seed=int(ss.play_seed))
    if ss.get(K_SPEC) != spec:
        # Another world: the oracle aims at this world's goal, not at the last world's target
        # (which may exist here too, e.g. an item both worlds share).
        ss.play_target = world.subgoal_graph.goal_name
    ss[K_WORLD], ss[K_SPEC], ss[K_LOG], ss[K_MSG] = world, spec, [], None


def _held(world) -> list[str]:
    return [n for n, on in zip(world.ev_names, world.items[0]) if on]


def _act(action: int) -> None:
    ss = st.session_state
    world = ss[K_WORLD]
    if int(world.t[0]) >= world.max_steps:
        ss[K_MSG] = "The episode is over (step limit). Start a new episode."
        return
    before = set(_held(world))
    world.step(np.array([action], dtype=np.int64))
    gained = [n for n in _held(world) if n not in before]
    if gained:
        ss[K_LOG].append(f"step {int(world.t[0])}: got {', '.join(gained)}")


def _oracle() -> None:
    from hrc.envs import oracle_controller

    ss = st.session_state
    world = ss[K_WORLD]
    target = world.subgoal_graph.index(ss.play_target)
    oracle = oracle_controller(world)
    steps = 0
    while not world.items[0, target] and int(world.t[0]) < world.max_steps:
        before = set(_held(world))
        world.step(oracle.act(np.array([0]), np.array([target])))
        steps += 1
        gained = [n for n in _held(world) if n not in before]
        if gained:
            ss[K_LOG].append(f"step {int(world.t[0])} (oracle): got {', '.join(gained)}")
    ss[K_MSG] = (f"The oracle reached {ss.play_target} in {steps} steps." if world.items[0, target]
                 else f"The oracle ran out of steps before reaching {ss.play_target}.")


def render() -> None:
    ss = st.session_state
    for k, v in (("play_choice", "Mini-Craft"), ("play_goal", DEFAULT_GOAL_MINECRAFT), ("play_seed", 0)):
        ss[k] = ss[k] if k in ss else v  # keeps the goal while Mini-Craft (no goal widget) is shown
    with st.sidebar:
        st.markdown("#### Play")
        st.selectbox("World", list(WORLDS), key="play_choice")
        if ss.play_choice == "2D-Minecraft":
            st.selectbox("Final goal", minecraft_goals(), key="play_goal")
        st.number_input("Seed", 0, 10_000, key="play_seed")
        st.button("New episode", icon=":material/refresh:", on_click=_new_episode, width="stretch")
    st.markdown("## Play")
    st.caption("You are the agent. Collect items and craft at stations; every item you hold is a subgoal "
               "achieved, and the graph shows which subgoals you can reach next. Keys: arrows, P, T.")
    try:
        if ss.get(K_WORLD) is None or ss.get(K_SPEC) != _spec():
            _new_episode()
    except (ValueError, ImportError) as e:
        st.error(f"This world cannot be played: {e}")
        return
    world = ss[K_WORLD]
    graph = world.subgoal_graph
    held = _held(world)
    on = world.items[0]
    ready = [graph.names[i] for i in range(graph.n) if not on[i] and graph.can_activate(i, on)]

    left, right = st.columns([2, 3], gap="medium")
    with left:
        frame = None
        try:
            frame = world.render(0)
        except Exception:  # no sprite renderer: draw the layout as SVG
            frame = None
        if frame is not None:
            st.image(frame, width="stretch")
        else:
            r, c = (int(v) for v in world.agent_pos[0])
            st.markdown(W.replay_svg(world.describe_layout(0), {"agent": [r, c]}), unsafe_allow_html=True)
        t = int(world.t[0])
        st.progress(min(1.0, t / world.max_steps), text=f"step {t} of {world.max_steps}")
        grid = [[None, ACTIONS[0], None], [ACTIONS[2], ACTIONS[1], ACTIONS[3]], [ACTIONS[4], ACTIONS[5]]]
        for row in grid:
            cols = st.columns(len(row))
            for col, a in zip(cols, row):
                if a is not None:
                    label, icon, idx, key = a
                    col.button(label, icon=icon, key=f"play_{label}", on_click=_act, args=(idx,), width="stretch",
                               shortcut=key)
        st.markdown(W.backpack_html(world.ev_names, held, graph.goal_name), unsafe_allow_html=True)
        under = world.under()[0]
        if under >= 0:
            st.caption(f"Standing on: **{world.object_names[under]}**")
    with right:
        st.markdown("##### Subgoal graph")
        gv = G.overlay_view(graph, graph, graph.edge_names(include_action=True), intervened=(),
                            controllable=held, reachable=ready, show="truth", height=440)
        st.iframe(graph_html(gv.key()), height=G.iframe_height(gv))
        st.caption("green: held · orange: can be made now · grey: not yet possible · ◎ the final goal")
        c1, c2 = st.columns([2, 1], vertical_alignment="bottom")
        if ss.get("play_target") not in graph.names:
            ss.play_target = graph.goal_name
        c1.selectbox("Oracle target", graph.names, key="play_target")
        c2.button("Oracle takes over", icon=":material/smart_toy:", key="play_oracle", on_click=_oracle, width="stretch")
        if ss.get(K_MSG):
            st.info(ss[K_MSG])
        if ss[K_LOG]:
            # The whole episode's log, oldest first.
            st.markdown(f"**Collected** ({len(ss[K_LOG])}): " + " · ".join(ss[K_LOG]))
