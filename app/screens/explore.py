"""Explore: what does HRC know now, what did it just do, and why?

The page renders one list of event dicts: a recorded run (the default: the shipped demo, so the
whole story is visible at once) or this session's live engine (created by the first Step / Next
intervention / Run to end with the sidebar settings). A moment slider and the timeline pick the
event shown; every panel is rebuilt from the events up to that moment.

This module keeps the page's state, its actions and the sidebar; each panel below the header is a
module of ``app.screens.explore_panels`` (status, graph, world, ranking, curves, timeline, teach,
save, progress) drawing from the ``RunView`` of ``explore_panels.state``.
"""

from __future__ import annotations

import streamlit as st

from app.runs import (MAX_ZIP_BYTES, RUNS_DIR, LoadedRun, RunError, load_run_dir, load_run_zip, no_shipped_run_message,
                      session_temp, shipped_runs, true_graph_of, upload_error)
from app.screens.explore_panels import curves as curves_panel
from app.screens.explore_panels import graph as graph_panel
from app.screens.explore_panels import progress as progress_panel
from app.screens.explore_panels import ranking as ranking_panel
from app.screens.explore_panels import save as save_panel
from app.screens.explore_panels import status as status_panel
from app.screens.explore_panels import teach as teach_panel
from app.screens.explore_panels import timeline as timeline_panel
from app.screens.explore_panels import world as world_panel
from app.screens.explore_panels.recorded import default_run, shipped_run, truth_for_shipped
from app.screens.explore_panels.state import (K_ERROR, K_FOLLOW, K_LIVE, K_MOMENT, K_NOTICE, K_RECORDED,
                                              K_MOMENT_GEN, K_SOURCE, K_TRUTH, K_UPLOAD, K_UPLOAD_ERR,
                                              RunView, live_key, run_message, upload_limit_mb)
from app.screens.explore_settings import (DEFAULT_BUDGET, DEFAULT_GOAL_MINECRAFT, DISCOVERY_METHODS, ENV_CHOICES,
                                          ENV_HELP, MAX_UPLOAD_BYTES, env_spec, minecraft_goals, preset_for, rule_names,
                                          settings_from_run_config, validate_upload, with_hidden)
from app.session import LiveRun
from app.views.snapshot import KIND_ICONS, Snapshot, build_snapshot, describe_event
from app.warmup import start_engine_warmup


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
    defaults = {"world": "Mini-Craft", "goal": DEFAULT_GOAL_MINECRAFT, "rule": "hybrid", "discovery": "ssd",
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


# ------------------------------------------------------------------------- actions (callbacks)
def _settings() -> dict:
    ss = st.session_state
    upload = ss[K_UPLOAD]
    spec = env_spec(ss.ex_world, goal=ss.ex_goal, tree_b=ss.ex_tree_b, tree_d=ss.ex_tree_d, er_n=ss.ex_er_n,
                    er_c=ss.ex_er_c, noise=ss.ex_noise, seed=ss.ex_seed,
                    upload_spec=upload[1] if upload else None)
    spec = with_hidden(spec, ss.get("ex_hidden"))
    goal = ss.ex_goal if ss.ex_world == "2D-Minecraft" else None
    return {"env": spec, "goal": goal, "rule": ss.ex_rule, "discovery": ss.ex_discovery, "seed": int(ss.ex_seed),
            "budget": int(ss.ex_budget)}


def _env_label(env: str) -> str:
    """The world as the user knows it: an uploaded file by its own name, never the server's temp path."""
    upload = st.session_state.get(K_UPLOAD)
    return f"uploaded {upload[0]}" if upload and env == upload[1] else env


SIDEBAR_KEYS = ("world", "goal", "tree_b", "tree_d", "er_n", "er_c", "noise", "hidden", "rule", "discovery",
                "seed", "budget")
"""The sidebar's settings (``ex_`` session keys without the prefix), in the order they are named."""
WORLD_KEYS = {"2D-Minecraft": ("goal",), "Synthetic tree": ("tree_b", "tree_d", "noise"),
              "Synthetic semi-ER": ("er_n", "er_c", "noise")}
"""The sidebar settings that belong to one world (the others are not drawn, so they cannot differ)."""
K_APPLIED = "explore_applied"          # {run key: the sidebar values a live run was made with}
K_SESSION_RUNS = "explore_session_runs"  # [(origin, LiveRun)]: every live run of the session, for Compare


def keep_sidebar_state() -> None:
    """Called by the router on every page: keeps the Explore sidebar's values while another page is
    shown. Streamlit drops a widget's state after a run that did not draw it, so without this the
    sidebar came back at its defaults (2D-Minecraft / iron) while the panels showed another run."""
    ss = st.session_state
    for k in SIDEBAR_KEYS + ("recorded_pick",):
        key = f"ex_{k}"
        if key in ss:
            ss[key] = ss[key]


def sidebar_values() -> dict:
    """The sidebar's settings that matter for the chosen world (the upload by its file name)."""
    ss = st.session_state
    world = ss.get("ex_world")
    keys = ("world",) + WORLD_KEYS.get(world, ()) + ("hidden", "rule", "discovery", "seed", "budget")
    out = {k: ss.get(f"ex_{k}") for k in keys}
    out["hidden"] = (out.get("hidden") or "").strip()
    if world == "Uploaded file":
        upload = ss.get(K_UPLOAD)
        out["upload"] = upload[0] if upload else None
    return out


def _run_values(view: RunView) -> dict | None:
    """The sidebar values the shown run was made with (None: unknown, e.g. no run)."""
    ss = st.session_state
    if view.live is not None:
        return (ss.get(K_APPLIED) or {}).get(view.key)
    run: LoadedRun | None = ss.get(K_RECORDED)
    if run is None or not run.config.get("env"):
        return None
    vals = settings_from_run_config(run.config)
    vals.setdefault("hidden", "")
    return vals


def changed_settings(view: RunView) -> list[str]:
    """Names of the sidebar settings that differ from those of the run on screen."""
    ran = _run_values(view)
    if ran is None:
        return []
    now = sidebar_values()
    if ran.get("world") != now.get("world"):
        return ["world"] + [k for k in ("rule", "discovery", "seed", "budget") if ran.get(k) != now.get(k)]
    names = {"tree_b": "branching b", "tree_d": "depth d", "er_n": "nodes n", "er_c": "c", "noise": "noise ρ",
             "hidden": "hidden subgoals", "upload": "uploaded file"}
    out = []
    for k, v in now.items():
        if k in ran and ran[k] != v and not (k == "hidden" and not v and not ran[k]):
            out.append(names.get(k, k))
    return out


def _new_live(origin: str = "live") -> LiveRun:
    """A fresh live run with the sidebar's settings, shown from now on (``origin`` names it on Compare)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None and live.running:
        raise ValueError("a run is in progress: stop it before starting another")
    settings = _settings()
    live = LiveRun(settings)
    if origin == "live" and ss.get("ex_world") == "Uploaded file":
        origin = "uploaded world"
    ss[K_LIVE] = live
    ss.setdefault(K_APPLIED, {})[live_key(live)] = sidebar_values()
    ss.setdefault(K_SESSION_RUNS, []).append((origin, live))
    ss[K_SOURCE] = "live"
    ss[K_FOLLOW] = True
    ss[K_NOTICE] = f"Started a live run: {_env_label(settings['env'])} · rule {settings['rule']} · seed {settings['seed']}"
    return live


def start_drawn_run() -> LiveRun:
    """The Draw page's "Run HRC on it": a new live run on the world just uploaded from the drawing,
    with the uploaded-file preset (``handle_world_upload`` has set world and budget)."""
    ss = st.session_state
    live: LiveRun | None = ss.get(K_LIVE)
    if live is not None and live.running:
        live.stop()
        live.join(timeout=5)
    ss["ex_hidden"] = ""
    ss[K_LIVE] = None
    return _new_live(origin="drawn")


def _ensure_live() -> LiveRun:
    """The live run on screen; when a recorded run is shown, a new live run with the sidebar settings.

    Decision: Step, Next intervention and Run to end always act on the run on screen, so what the
    panels show and what runs never differ; changed sidebar settings are marked, and Reset applies
    them (a new run)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if ss[K_SOURCE] != "live" or live is None:
        live = _new_live()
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
    """Apply the sidebar: stop the run on screen and start a new live run with the sidebar settings."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None:
        live.stop()
        live.join(timeout=5)
    ss[K_LIVE] = None
    _new_live()
    ss[K_NOTICE] = "Reset: a new live run with the sidebar settings. Press Step or Run to end."


def _do_show_recorded() -> None:
    """Show the recorded run picked in the sidebar again (the live run stays in this session's Compare)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None and live.running:
        raise ValueError("a run is in progress: stop it before showing a recorded run")
    name = ss.get("ex_recorded_pick")
    if name:
        _on_pick_recorded()
    elif ss[K_RECORDED] is not None:
        ss[K_SOURCE], ss[K_FOLLOW] = "recorded", True


def _on_world() -> None:
    """A newly chosen world starts from its classroom preset (budget and size)."""
    ss = st.session_state
    preset = preset_for(ss.ex_world)
    ss.ex_budget = preset.budget
    for k, v in preset.sidebar.items():
        ss[f"ex_{k}"] = v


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


def handle_world_upload(name: str, raw: bytes) -> bool:
    """Validate an uploaded graph / recipe file; on failure the page shows the loader's message."""
    ss = st.session_state
    ss[K_UPLOAD_ERR] = ss[K_ERROR] = None  # a new upload replaces the message of the last one
    folder = None
    try:
        # the session's previous world file is replaced (a running engine has read its own already)
        folder = session_temp(ss).sub("worlds", fresh=True)
        spec, kind, desc = validate_upload(name, raw, str(folder))
    except Exception as e:  # UploadError and anything else: one line, the user's file name, no server path
        ss[K_UPLOAD] = None
        ss[K_UPLOAD_ERR] = upload_error(name, e, folder)
        return False
    ss[K_UPLOAD] = (name, spec, desc)
    ss.ex_world = "Uploaded file"
    ss.ex_budget = preset_for("Uploaded file").budget  # the preset the sidebar caption names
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
        run = load_run_zip(raw, name)
        from hrc.graphs import discoverable_parents
        true = true_graph_of(run)
    except Exception as e:  # RunError, GraphError, env errors: all are the upload's fault
        ss[K_ERROR] = f"Could not load {upload_error(name, e)}"
        return False
    ss[K_RECORDED] = run
    ss[K_TRUTH] = (true, discoverable_parents(true))
    ss[K_SOURCE] = "recorded"
    ss[K_FOLLOW] = True
    _sidebar_from_run(run)
    ss.setdefault("explore_session_loaded", []).append(run)  # listed on Compare with the session's runs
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
        ss[K_RECORDED] = shipped_run(name)
        ss[K_TRUTH] = None
        ss[K_SOURCE] = "recorded"
        ss[K_FOLLOW] = True
        _sidebar_from_run(ss[K_RECORDED])
    except RunError as e:
        ss[K_ERROR] = str(e)


def run_settings_line(view: RunView) -> str:
    """The settings the run on screen was made with, in one line under the header."""
    vals = _run_values(view)
    if vals is None:
        return ""
    world = vals.get("world")
    if world == "Uploaded file" and vals.get("upload"):
        world = f"uploaded {vals['upload']}"
    extra = {"2D-Minecraft": lambda v: f" · goal {v.get('goal')}",
             "Synthetic tree": lambda v: f" (b = {v.get('tree_b')}, d = {v.get('tree_d')}, ρ = {v.get('noise')})",
             "Synthetic semi-ER": lambda v: f" (n = {v.get('er_n')}, c = {v.get('er_c')}, ρ = {v.get('noise')})"}
    where = world + (extra[world](vals) if world in extra else "")
    hidden = f" · hidden {vals['hidden']}" if vals.get("hidden") else ""
    budget = (f" · budget {int(vals['budget']):,} probes" if view.live is not None and vals.get("budget") else "")
    return (f"Made with: {where}{hidden} · rule {vals.get('rule')} · discovery {vals.get('discovery')} · "
            f"seed {vals.get('seed')}{budget}")


def _sidebar_from_run(run: LoadedRun) -> None:
    """Set the sidebar to the settings a recorded run was made with, so sidebar and panels agree."""
    if not run.config.get("env"):
        return
    ss = st.session_state
    for k, v in settings_from_run_config(run.config).items():
        ss[f"ex_{k}"] = v
    ss["ex_hidden"] = ""


# ------------------------------------------------------------------------- sidebar
def _sidebar(view: RunView) -> None:
    ss = st.session_state
    running = view.live is not None and view.live.running
    with st.sidebar:
        st.markdown("#### World")
        st.selectbox("Environment", ENV_CHOICES, key="ex_world", help=ENV_HELP.get(ss.ex_world),
                     disabled=running, on_change=_on_world)
        st.caption(preset_for(ss.ex_world).describe())
        if ss.ex_world == "2D-Minecraft":
            goals = minecraft_goals()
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
                             key="ex_upload_file", on_change=_on_upload, disabled=running,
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
        b1.button("Step", icon=":material/skip_next:", key="btn_step", on_click=_guarded(_do_step),
                  disabled=running, width="stretch", help="Advance the live engine by one event.")
        b2.button("Reset", icon=":material/restart_alt:", key="btn_reset", on_click=_guarded(_do_reset),
                  width="stretch", help="Apply the sidebar: a new live run with these settings.")
        st.button("Next intervention", icon=":material/fast_forward:", key="btn_next", on_click=_guarded(_do_next),
                  disabled=running, width="stretch", help="Step until the next intervention has been sampled.")
        st.button("Run to end", icon=":material/play_arrow:", key="btn_run", on_click=_guarded(_do_run),
                  disabled=running, width="stretch", type="primary",
                  help="Run in the background until the goal is controllable or the budget is spent.")
        st.markdown("#### Recorded runs")
        names = shipped_runs()
        if names:
            st.selectbox("Shipped run", names, key="ex_recorded_pick", on_change=_guarded(_on_pick_recorded),
                         disabled=running)
            st.button("Show this recorded run", key="btn_show_recorded", on_click=_guarded(_do_show_recorded),
                      disabled=running or view.live is None, width="stretch")
        st.file_uploader("Load a run folder (.zip)", type=["zip"], key="ex_run_zip", on_change=_on_run_upload,
                         disabled=running, max_upload_size=upload_limit_mb(MAX_ZIP_BYTES))


# ------------------------------------------------------------------------- panels
def _graph_panel(view: RunView, snap: Snapshot) -> None:
    from app.views.hidden_style import marginalised_of

    graph_panel.render(view.true_graph, view.disc_graph, snap, marginalised=marginalised_of(view))


def _ranking_panel(view: RunView, snap: Snapshot) -> None:
    ranking_panel.render(snap.last_choice, view.rule, snap.iteration)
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
    _sidebar_from_run(run)
    ss[K_NOTICE] = f"Showing the branch {run.name!r}."


# ------------------------------------------------------------------------- page
def render() -> None:
    _init_state()
    ss = st.session_state
    try:
        view = _current_view()
    except Exception as e:  # a run whose world cannot be rebuilt: say so, fall back to the default
        st.error(f"This run cannot be shown: {e}")
        ss[K_RECORDED], ss[K_TRUTH], ss[K_SOURCE] = default_run(), None, "recorded"
        view = _current_view()
    _sidebar(view)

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
