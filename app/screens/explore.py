"""Explore: what does HRC know now, what did it just do, and why?

The page renders one list of event dicts: a recorded run (the default: the shipped demo, so the
whole story is visible at once) or this session's live engine (created by the first Step / Next
intervention / Run to end with the sidebar settings). A moment slider and the timeline pick the
event shown; every panel is rebuilt from the events up to that moment.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import streamlit as st

from app import runs as R
from app.screens import explore_settings as ES
from app.screens.explore_panels import graph as GP
from app.screens.explore_panels import ranking as RP
from app.screens.explore_panels import teach as TP
from app.session import LiveRun
from app.warmup import start_engine_warmup
from app.views import curves as C
from app.views import snapshot as S
from app.views import world as W
from app.views.style import EXPLAIN, card, fmt_int, set_chips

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
K_DRAWN = "explore_drawn"              # (events drawn, monotonic time) of the last live redraw
TIMELINE_HEIGHT_PX = 300

# session_state keys (all prefixed, initialised only when missing)
K_RECORDED = "explore_recorded"        # LoadedRun shown when no live run
K_TRUTH = "explore_truth"              # (true graph, discoverable graph) of the recorded run
K_LIVE = "explore_live"                # LiveRun or None
K_SOURCE = "explore_source"            # "recorded" | "live"
K_FOLLOW = "explore_follow"            # show the latest event
K_MOMENT = "explore_moment"            # slider value (event index)
K_ERROR = "explore_error"              # message from the last action
K_NOTICE = "explore_notice"
K_UPLOAD = "explore_upload"            # (file name, env spec, description) of a valid upload
K_UPLOAD_ERR = "explore_upload_error"


# ------------------------------------------------------------------------- cached, immutable things
@st.cache_data(show_spinner=False, max_entries=8)
def _shipped(name: str) -> R.LoadedRun:
    return R.load_shipped(name)


@st.cache_data(show_spinner=False, max_entries=4)
def _cached_default_run() -> R.LoadedRun:
    return R.load_default_run()


def _default_run() -> R.LoadedRun | None:
    """The first shipped run, or None when none ships (the page then says how to record one)."""
    try:
        return _cached_default_run()
    except R.RunError:
        return None


@st.cache_resource(show_spinner=False, max_entries=16)
def _truth_for_shipped(name: str):
    """Ground truth of a shipped run; SubgoalGraph is immutable, so sharing it is safe."""
    from hrc.graphs import discoverable_parents
    true = R.true_graph_of(_shipped(name))
    return true, discoverable_parents(true)


# ------------------------------------------------------------------------- session state
def _init_state() -> None:
    ss = st.session_state
    if K_RECORDED not in ss:
        ss[K_RECORDED] = _default_run()
        ss[K_TRUTH] = None
    for key, value in ((K_LIVE, None), (K_SOURCE, "recorded"), (K_FOLLOW, True), (K_ERROR, None),
                       (K_NOTICE, None), (K_UPLOAD, None), (K_UPLOAD_ERR, None)):
        if key not in ss:
            ss[key] = value
    defaults = {"world": "Mini-Craft", "goal": ES.DEFAULT_GOAL_MINECRAFT, "rule": "hybrid", "discovery": "ssd",
                "seed": 0, "budget": ES.DEFAULT_BUDGET, "tree_b": 2, "tree_d": 4, "er_n": 20, "er_c": 0.5,
                "noise": 0.1}
    if ss[K_RECORDED] is not None:
        defaults.update(ES.settings_from_run_config(ss[K_RECORDED].config))
    for k, v in defaults.items():
        key = f"ex_{k}"
        # Re-assigning keeps a value alive while its widget is not drawn (Streamlit drops the state
        # of widgets missing from a run, e.g. the tree's b and d while 2D-Minecraft is chosen).
        ss[key] = ss[key] if key in ss else v


def _truth(run: R.LoadedRun):
    ss = st.session_state
    if ss.get(K_TRUTH) is None:
        if run.name in R.shipped_runs():
            ss[K_TRUTH] = _truth_for_shipped(run.name)
        else:
            from hrc.graphs import discoverable_parents
            true = R.true_graph_of(run)
            ss[K_TRUTH] = (true, discoverable_parents(true))
    return ss[K_TRUTH]


@dataclass
class RunView:
    """What the panels draw: events and the two reference graphs, live or recorded alike."""

    name: str
    events: list[dict]
    curve: pd.DataFrame | None
    rule: str
    true_graph: object
    disc_graph: object
    env_spec: str
    live: LiveRun | None = None
    key: str = ""
    """Identifies the run for caches: the recorded run's name, or the live run's object id."""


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
                       str(live.settings.get("env")), live, key=f"live-{id(live)}")
    run: R.LoadedRun | None = ss[K_RECORDED]
    if run is None:  # no shipped run and none loaded: an empty view, the page says how to record one
        return RunView("no recorded run", [], None, str(ss.get("ex_rule") or ""), None, None, "", key="none")
    true, disc = _truth(run)
    return RunView(run.name, run.events, run.curve, run.rule, true, disc, str(run.config.get("env") or ""),
                   key=f"recorded-{id(run)}-{run.name}")


# ------------------------------------------------------------------------- actions (callbacks)
def _settings() -> dict:
    ss = st.session_state
    upload = ss[K_UPLOAD]
    spec = ES.env_spec(ss.ex_world, goal=ss.ex_goal, tree_b=ss.ex_tree_b, tree_d=ss.ex_tree_d, er_n=ss.ex_er_n,
                       er_c=ss.ex_er_c, noise=ss.ex_noise, seed=ss.ex_seed,
                       upload_spec=upload[1] if upload else None)
    spec = ES.with_hidden(spec, ss.get("ex_hidden"))
    goal = ss.ex_goal if ss.ex_world == "2D-Minecraft" else None
    return {"env": spec, "goal": goal, "rule": ss.ex_rule, "discovery": ss.ex_discovery, "seed": int(ss.ex_seed),
            "budget": int(ss.ex_budget)}


def _env_label(env: str) -> str:
    """The world as the user knows it: an uploaded file by its own name, never the server's temp path."""
    upload = st.session_state.get(K_UPLOAD)
    return f"uploaded {upload[0]}" if upload and env == upload[1] else env


def _ensure_live() -> LiveRun:
    """The session's engine for the current settings (a new one when the settings changed)."""
    ss = st.session_state
    settings = _settings()
    live: LiveRun | None = ss[K_LIVE]
    if live is None or live.settings != settings:
        if live is not None and live.running:
            raise ValueError("a run is in progress: stop it before changing the settings")
        live = LiveRun(settings)
        ss[K_LIVE] = live
        ss[K_NOTICE] = f"Started a live run: {_env_label(settings['env'])} · rule {settings['rule']} · seed {settings['seed']}"
    ss[K_SOURCE] = "live"
    ss[K_FOLLOW] = True
    return live


def _guarded(action):
    def wrapper():
        ss = st.session_state
        ss[K_ERROR] = None
        try:
            action()
        except (ValueError, FileNotFoundError, RuntimeError, ImportError) as e:
            ss[K_ERROR] = str(e) or type(e).__name__
        except Exception as e:  # an engine bug must not become a traceback on the page
            ss[K_ERROR] = f"{type(e).__name__}: {e}"
    return wrapper


def _do_step() -> None:
    live = _ensure_live()
    if live.finished:
        st.session_state[K_NOTICE] = "The run has finished; press Reset to start again."
    else:
        live.step()


def _do_next() -> None:
    live = _ensure_live()
    live.next_intervention()


def _do_run() -> None:
    live = _ensure_live()
    if not live.start_worker():
        st.session_state[K_NOTICE] = ("A run is already in progress." if live.running
                                      else "The run has finished; press Reset to start again.")


def _do_reset() -> None:
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None:
        live.stop()
        live.join(timeout=5)
    ss[K_LIVE] = None
    ss[K_SOURCE] = "recorded"
    ss[K_FOLLOW] = True
    ss[K_NOTICE] = "Reset: showing the recorded run again. Step starts a fresh live run."


def _do_stop() -> None:
    live: LiveRun | None = st.session_state[K_LIVE]
    if live is not None:
        live.stop()


def _on_world() -> None:
    """A newly chosen world starts from its classroom preset (budget and size)."""
    ss = st.session_state
    preset = ES.preset_for(ss.ex_world)
    ss.ex_budget = preset.budget
    for k, v in preset.sidebar.items():
        ss[f"ex_{k}"] = v


def _on_moment() -> None:
    ss = st.session_state
    n = len(_current_view().events)
    ss[K_FOLLOW] = ss[K_MOMENT] >= n


def _on_timeline() -> None:
    ss = st.session_state
    sel = ss.get("explore_timeline")
    rows = list(getattr(getattr(sel, "selection", None), "rows", []) or
                (sel.get("selection", {}).get("rows", []) if isinstance(sel, dict) else []))
    if rows:
        ss[K_MOMENT] = int(rows[0]) + 1  # the slider counts events from 1
        ss[K_FOLLOW] = False


def handle_world_upload(name: str, raw: bytes) -> bool:
    """Validate an uploaded graph / recipe file; on failure the page shows the loader's message."""
    ss = st.session_state
    ss[K_UPLOAD_ERR] = ss[K_ERROR] = None  # a new upload replaces the message of the last one
    folder = None
    try:
        # the session's previous world file is replaced (a running engine has read its own already)
        folder = R.session_temp(ss).sub("worlds", fresh=True)
        spec, kind, desc = ES.validate_upload(name, raw, str(folder))
    except Exception as e:  # UploadError and anything else: one line, the user's file name, no server path
        ss[K_UPLOAD] = None
        ss[K_UPLOAD_ERR] = R.upload_error(name, e, folder)
        return False
    ss[K_UPLOAD] = (name, spec, desc)
    ss.ex_world = "Uploaded file"
    return True


def _on_upload() -> None:
    f = st.session_state.get("ex_upload_file")
    if f is None:
        st.session_state[K_UPLOAD] = None
        st.session_state[K_UPLOAD_ERR] = None
        return
    handle_world_upload(f.name, f.getvalue())


def handle_run_upload(name: str, raw: bytes) -> bool:
    """Validate and show an uploaded run zip; on failure the page shows why."""
    ss = st.session_state
    ss[K_ERROR] = ss[K_UPLOAD_ERR] = None  # a new upload replaces the message of the last one
    try:
        run = R.load_run_zip(raw, name)
        from hrc.graphs import discoverable_parents
        true = R.true_graph_of(run)
    except Exception as e:  # RunError, GraphError, env errors: all are the upload's fault
        ss[K_ERROR] = f"Could not load {R.upload_error(name, e)}"
        return False
    ss[K_RECORDED] = run
    ss[K_TRUTH] = (true, discoverable_parents(true))
    ss[K_SOURCE] = "recorded"
    ss[K_FOLLOW] = True
    ss[K_NOTICE] = f"Loaded run {run.name!r} ({len(run.events)} events)."
    return True


def _on_run_upload() -> None:
    f = st.session_state.get("ex_run_zip")
    if f is not None:
        handle_run_upload(f.name, f.getvalue())


def _on_pick_recorded() -> None:
    ss = st.session_state
    name = ss.get("ex_recorded_pick")
    if not name:
        return
    try:
        ss[K_RECORDED] = _shipped(name)
        ss[K_TRUTH] = None
        ss[K_SOURCE] = "recorded"
        ss[K_FOLLOW] = True
    except R.RunError as e:
        ss[K_ERROR] = str(e)


# ------------------------------------------------------------------------- sidebar
def _sidebar(view: RunView) -> None:
    ss = st.session_state
    running = view.live is not None and view.live.running
    with st.sidebar:
        st.markdown("#### World")
        st.selectbox("Environment", ES.ENV_CHOICES, key="ex_world", help=ES.ENV_HELP.get(ss.ex_world),
                     disabled=running, on_change=_on_world)
        st.caption(ES.preset_for(ss.ex_world).describe())
        if ss.ex_world == "2D-Minecraft":
            goals = ES.minecraft_goals()
            if ss.ex_goal not in goals:
                ss.ex_goal = goals[0]
            st.selectbox("Final goal", goals, key="ex_goal", disabled=running)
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
                             key="ex_upload_file", on_change=_on_upload, disabled=running)
            if ss[K_UPLOAD_ERR]:
                st.error(ss[K_UPLOAD_ERR])
            elif ss[K_UPLOAD]:
                st.success(f"{ss[K_UPLOAD][0]}: {ss[K_UPLOAD][2]}")
        st.text_input("Hidden subgoals", key="ex_hidden", placeholder="none, 0.2 or stick+coal", disabled=running,
                      help="Hide subgoals from the agent: a fraction of the non-goal ones (drawn from the seed) or names.")
        st.markdown("#### Method")
        rules = ES.rule_names()
        if ss.ex_rule not in rules:
            ss.ex_rule = rules[0]
        st.selectbox("Ranking rule", rules, key="ex_rule", disabled=running,
                     help="How HRC picks the next subgoal to intervene on (HRC.md §4).")
        st.selectbox("Discovery", ES.DISCOVERY_METHODS, key="ex_discovery", disabled=running,
                     help="Causal discovery method: SSD (the publication's), its exact-L0 variant, or SDI.")
        c1, c2 = st.columns(2)
        c1.number_input("Seed", 0, 10_000, key="ex_seed", disabled=running)
        c2.number_input("Budget (probes)", 1_000, 50_000_000, step=50_000, key="ex_budget", disabled=running)
        st.markdown("#### Run")
        b1, b2 = st.columns(2)
        b1.button("Step", icon=":material/skip_next:", key="btn_step", on_click=_guarded(_do_step),
                  disabled=running, width="stretch", help="Advance the live engine by one event.")
        b2.button("Reset", icon=":material/restart_alt:", key="btn_reset", on_click=_guarded(_do_reset),
                  width="stretch", help="Drop the live run and show the recorded run.")
        st.button("Next intervention", icon=":material/fast_forward:", key="btn_next", on_click=_guarded(_do_next),
                  disabled=running, width="stretch", help="Step until the next intervention has been sampled.")
        st.button("Run to end", icon=":material/play_arrow:", key="btn_run", on_click=_guarded(_do_run),
                  disabled=running, width="stretch", type="primary",
                  help="Run in the background until the goal is controllable or the budget is spent.")
        st.markdown("#### Recorded runs")
        names = R.shipped_runs()
        if names:
            st.selectbox("Shipped run", names, key="ex_recorded_pick", on_change=_on_pick_recorded, disabled=running)
        st.file_uploader("Load a run folder (.zip)", type=["zip"], key="ex_run_zip", on_change=_on_run_upload,
                         disabled=running)


# ------------------------------------------------------------------------- panels
def _status_strip(view: RunView, snap: S.Snapshot) -> None:
    goal = view.true_graph.goal_name if view.true_graph is not None else None
    status = snap.goal_status(goal)
    icon = {"reached": "✔", "controllable": "●", "reachable": "◐", "not yet": "✗"}[status]
    ph = snap.probes_by_phase
    phases = " · ".join(f"{p} {fmt_int(ph.get(p, 0))}" for p in S.PHASES if ph.get(p))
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


def _world_panel(view: RunView, snap: S.Snapshot) -> None:
    st.markdown("##### The world")
    goal = view.true_graph.goal_name if view.true_graph is not None else None
    names = list(view.true_graph.names) if view.true_graph is not None else []
    sampling = snap.last_sampling
    replay = list((sampling or {}).get("replay") or [])
    trajs = [t for t in replay if t.get("steps")]
    if view.live is not None and snap.index == len(view.events) - 1 and not view.live.running:
        frame = view.live.render_frame()
        if frame is not None:
            st.image(frame, caption="now", width="stretch")
    if not trajs:
        held = snap.intervened + snap.controllable
        st.markdown(W.backpack_html(names, held, goal), unsafe_allow_html=True)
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
    if layout is None and "agent" not in step:
        # A synthetic (A-SCM) world has no grid: its state is the subgoal bits, shown as chips.
        st.caption(f"step {t + 1}/{len(steps)} · action a = {step.get('action')} · "
                   "a synthetic world's state is its subgoal bits:")
        st.markdown(W.backpack_html(names, step.get("items", []), goal), unsafe_allow_html=True)
        return
    # The frame's own counter: the world's step after this replay step's action.
    # The frame's counter is the replay's own step of this trajectory ("t/length"): a sampling
    # trajectory is not an episode and may run past the world's episode step limit.
    frame = W.frame_from_replay({**layout, "max_steps": len(steps)}, step, t + 1) if layout else None
    if frame is not None:
        st.image(frame, width="stretch")
    else:
        st.markdown(f'<div style="text-align:center">{W.replay_svg(layout, step)}</div>', unsafe_allow_html=True)
    st.caption(f"step {t + 1}/{len(steps)} · action: {W.action_name(step.get('action'))}")
    st.markdown(W.backpack_html(names, step.get("items", []), goal), unsafe_allow_html=True)


def _graph_panel(view: RunView, snap: S.Snapshot) -> None:
    from app.views import hidden_style as HS

    GP.render(view.true_graph, view.disc_graph, snap, marginalised=HS.marginalised_of(view))


def _md_bold(text: str) -> str:
    return GP.md_bold(text)


def _ranking_panel(view: RunView, snap: S.Snapshot) -> None:
    RP.render(snap.last_choice, view.rule, snap.iteration)
    TP.render_be_the_rule(view.live, snap.index == len(view.events) - 1)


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
    run: R.LoadedRun = st.session_state[K_RECORDED]
    if not run.config.get("env"):
        return {"reason": "This recorded run does not say which world it ran on, so it cannot be replayed."}
    shipped = R.RUNS_DIR / run.name if run.name in R.shipped_runs() else None
    return {"name": run.name, "config": run.config, "events": run.events, "folder": shipped,
            "write": lambda out, run=run: TP.write_recorded(run, out)}


def _branch_folder() -> str:
    """Where this session's branch run folders go: inside the session's temp folder, made on use."""
    return str(R.session_temp(st.session_state).sub("branches"))


def _show_branch(folder: str) -> None:
    ss = st.session_state
    try:
        run = R.load_run_dir(folder)
    except R.RunError as e:
        ss[K_ERROR] = str(e)
        return
    from hrc.graphs import discoverable_parents
    true = R.true_graph_of(run)
    ss[K_RECORDED], ss[K_TRUTH] = run, (true, discoverable_parents(true))
    ss[K_SOURCE], ss[K_FOLLOW] = "recorded", True
    ss[K_NOTICE] = f"Showing the branch {run.name!r}."


def _curves_panel(view: RunView, snap: S.Snapshot) -> None:
    st.markdown("##### Learning curves")
    st.markdown(f'<div class="hrc-explain">{_md_bold(EXPLAIN["probes"])} The dotted line marks the moment shown.</div>',
                unsafe_allow_html=True)
    events = view.events[: snap.index + 1]
    curve = view.curve if view.curve is not None and snap.index == len(view.events) - 1 else None
    # One chart at a time (a selector, not tabs): tabs would build and draw all four on every rerun.
    labels = {"goal": "Goal success", "train": "Subgoal training", "phase": "Probes by phase", "shd": "SHD"}
    kind = st.segmented_control("curve", list(labels), format_func=labels.get, default="goal",
                                key="ex_curve", label_visibility="collapsed") or "goal"
    key = f"{view.key}:{len(events)}:{snap.index}:{curve is not None}"
    others = _other_curves(view.env_spec, view.name) if kind == "goal" else ()
    key += f":{len(others)}"
    st.plotly_chart(_figure(kind, key, view.rule, snap.index, _events=events, _curve=curve, _others=others),
                    key=f"ex_fig_{kind}", config={"displayModeBar": False})


@st.cache_data(show_spinner=False, max_entries=32)
def _other_curves(env_spec: str, exclude: str) -> tuple:
    """Goal-success curves of the other shipped runs on the same world, drawn dimmed for context."""
    out = []
    for name in R.shipped_runs():
        if name == exclude:
            continue
        try:
            run = _shipped(name)
        except R.RunError:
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
        return C.goal_success_figure(_events, rule, upto, _curve, _others)
    if kind == "train":
        return C.training_figure(_events)
    if kind == "phase":
        return C.phase_figure(_events, upto)
    return C.shd_figure(_events, upto)


def _timeline_panel(view: RunView, snap: S.Snapshot) -> None:
    st.markdown("##### Timeline")
    st.caption("Select an event to see the whole page as it was then.")
    rows = [{"#": k + 1, "event": f"{S.KIND_ICONS.get(e.get('kind'), '•')} {S.describe_event(e)}",
             "probes": fmt_int(e.get("probes"))}
            for k, e in enumerate(view.events)]
    st.dataframe(pd.DataFrame(rows), hide_index=True, width="stretch", height=TIMELINE_HEIGHT_PX,
                 key="explore_timeline", on_select=_on_timeline, selection_mode="single-row",
                 column_config={"#": st.column_config.NumberColumn(width=40),
                                "probes": st.column_config.TextColumn(width=70),
                                "event": st.column_config.TextColumn(width=330)})


def _save_panel(view: RunView, snap: S.Snapshot) -> None:
    with st.expander("Save and export", icon=":material/save:", expanded=False):
        c1, c2, c3, c4 = st.columns(4)
        c1.download_button("Events (JSONL)", R.events_jsonl(view.events), file_name="events.jsonl",
                           mime="application/jsonl", key="dl_events", on_click="ignore")
        curve = view.curve if view.curve is not None and len(view.curve) else pd.DataFrame(
            [{"probes": p, "success": s} for p, s in S.goal_success_points(view.events)])
        c2.download_button("Curve (CSV)", curve.to_csv(index=False), file_name="curve.csv", mime="text/csv",
                           key="dl_curve", on_click="ignore")
        if view.true_graph is not None:
            c3.download_button("Estimated graph (JSON)", R.estimated_graph_json(view.true_graph, snap.edges),
                               file_name="estimated_graph.json", mime="application/json", key="dl_graph",
                               on_click="ignore")
        if view.live is None:
            c4.download_button("Run folder (.zip)", R.run_to_zip(st.session_state[K_RECORDED]),
                               file_name=f"{R._slug(view.name)}.zip", mime="application/zip", key="dl_run",
                               on_click="ignore")
        elif not view.live.running:
            if c4.button("Prepare run folder (.zip)", key="btn_save_live"):
                try:
                    with tempfile.TemporaryDirectory(prefix="hrc-save-") as tmp:  # removed once zipped
                        out = Path(tmp) / "live-run"
                        view.live.save(out)
                        st.session_state["explore_saved_zip"] = R.zip_directory(out)
                except Exception as e:  # saving is the engine's job; report its message
                    st.session_state[K_ERROR] = f"Could not save the run: {e}"
            if st.session_state.get("explore_saved_zip"):
                c4.download_button("Download run folder", st.session_state["explore_saved_zip"],
                                   file_name="live-run.zip", mime="application/zip", key="dl_live",
                                   on_click="ignore")


def _progress_bar(live: LiveRun) -> None:
    """The run's progress (drawn by each page redraw while the run goes on; Stop is in the watcher)."""
    p = live.progress.read()
    frac = min(1.0, p["probes"] / max(1, p["budget"]))
    state = "Stopping: handing the engine back…" if live.stop_requested else "Running…"
    st.progress(frac, text=f"{state} {p['steps']} events · {fmt_int(p['probes'])} of {fmt_int(p['budget'])} "
                           f"probes · last: {p['last_event'] or 'starting'}")


@st.fragment(run_every=POLL_SECONDS)
def _run_watcher() -> None:
    """Draws only the Stop button: reruns the page when the worker has sent new events (at most
    every PANEL_REFRESH_SECONDS) and once when the run has ended. Decision: a watcher that draws
    (almost) nothing, so the frequent poll costs the server and the browser little, and the progress
    changes only with events anyway. Stop lives here so that pressing it reruns only this fragment,
    not the whole page: the worker is told at once."""
    ss = st.session_state
    live: LiveRun | None = ss.get(K_LIVE)
    if live is None:
        return
    p = live.progress.read()  # also the heartbeat that keeps an open tab's worker alive
    drawn, at = ss.get(K_DRAWN) or (0, 0.0)
    if p["running"]:
        st.button("Stop", icon=":material/stop:", key="btn_stop", on_click=_do_stop, type="primary",
                  disabled=live.stop_requested)
        ss["explore_was_running"] = True
        if (live.n_events != drawn or live.stop_requested) and time.monotonic() - at >= PANEL_REFRESH_SECONDS:
            st.rerun()
    elif ss.get("explore_was_running"):
        ss["explore_was_running"] = False
        if p["error"]:
            ss[K_ERROR] = f"The run stopped with an error: {p['error']}"
        st.rerun()  # redraw the whole page with the finished run


# ------------------------------------------------------------------------- page
def render() -> None:
    _init_state()
    ss = st.session_state
    try:
        view = _current_view()
    except Exception as e:  # a run whose world cannot be rebuilt: say so, fall back to the default
        st.error(f"This run cannot be shown: {e}")
        ss[K_RECORDED], ss[K_TRUTH], ss[K_SOURCE] = _default_run(), None, "recorded"
        view = _current_view()
    _sidebar(view)

    badge = ('<span class="hrc-badge" style="background:#E8F5E9;color:#1B5E20">● live</span>' if view.live
             else '<span class="hrc-badge" style="background:#EEF2FF;color:#3730A3">▶ recorded</span>')
    st.markdown(f"## Explore <span style='font-size:1rem;color:#6B7280'>· {view.name} · rule "
                f"<b>{view.rule}</b></span>{badge}", unsafe_allow_html=True)
    if ss[K_ERROR]:
        st.error(ss[K_ERROR])
    if ss[K_UPLOAD_ERR]:
        st.error(f"The uploaded world file was refused: {ss[K_UPLOAD_ERR]}")
    if ss[K_NOTICE]:
        st.toast(ss[K_NOTICE])
        ss[K_NOTICE] = None
    if view.live is None and ss[K_RECORDED] is None:
        st.info(R.no_shipped_run_message())
    elif view.live is None:
        st.caption("A recorded run is loaded: scrub the moment slider or the timeline to replay it. "
                   "Step starts a live run with the sidebar settings.")
    if view.live is not None and view.live.running:
        ss[K_DRAWN] = (len(view.events), time.monotonic())
        st.caption(f"Live: the panels redraw as events arrive from the run's worker process (at most every "
                   f"{PANEL_REFRESH_SECONDS:g} s) · {len(view.events)} events · redrawn at {time.strftime('%H:%M:%S')}")
        _progress_bar(view.live)
        ss["explore_was_running"] = True
        _run_watcher()
    _panels(view)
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
        st.slider("Moment (event)", 1, n, key=K_MOMENT, on_change=_on_moment,
                  format="event %d", help="Every panel shows the run as it was after this event.")
    snap = S.build_snapshot(view.events, ss[K_MOMENT] - 1)
    if snap.event is not None:
        st.markdown(f"**{S.KIND_ICONS.get(snap.event.get('kind'), '•')} {S.describe_event(snap.event)}**")
    _status_strip(view, snap)

    _graph_panel(view, snap)
    left, right = st.columns([2, 3], gap="medium")
    with left:
        _world_panel(view, snap)
    with right:
        _ranking_panel(view, snap)
    c1, c2 = st.columns([1, 1], gap="medium")
    with c1:
        _curves_panel(view, snap)
    with c2:
        _timeline_panel(view, snap)
    TP.render_branch(_branch_source(view), _branch_folder, _show_branch)
    _save_panel(view, snap)
