"""What Explore's buttons and uploads do: the callbacks that change the run on screen.

Step, Next intervention, Run to end and Reset act on a live run made from the sidebar settings;
an uploaded world file becomes the sidebar's world, an uploaded run zip or a picked shipped run
the recorded run on screen. Callbacks that can fail go through :func:`guarded`, so the page shows
one line instead of a traceback.
"""

from __future__ import annotations

import streamlit as st

from app.runs import RunError, load_run_zip, session_temp, true_graph_of, upload_error
from app.screens.explore_panels.recorded import shipped_run
from app.screens.explore_panels.state import (K_ERROR, K_FOLLOW, K_LIVE, K_NOTICE, K_RECORDED, K_SOURCE, K_TRUTH,
                                              K_UPLOAD, K_UPLOAD_ERR, live_key)
from app.screens.explore_settings import preset_for, validate_upload
from app.screens.explore_sidebar_state import K_APPLIED, engine_settings, env_label, sidebar_from_run, sidebar_values
from app.session import LiveRun

K_SESSION_RUNS = "explore_session_runs"  # [(origin, LiveRun)]: every live run of the session, for Compare


def new_live(origin: str = "live") -> LiveRun:
    """A fresh live run with the sidebar's settings, shown from now on (``origin`` names it on Compare)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None and live.running:
        raise ValueError("a run is in progress: stop it before starting another")
    settings = engine_settings()
    live = LiveRun(settings)
    if origin == "live" and ss.get("ex_world") == "Uploaded file":
        origin = "uploaded world"
    ss[K_LIVE] = live
    ss.setdefault(K_APPLIED, {})[live_key(live)] = sidebar_values()
    ss.setdefault(K_SESSION_RUNS, []).append((origin, live))
    ss[K_SOURCE] = "live"
    ss[K_FOLLOW] = True
    ss[K_NOTICE] = f"Started a live run: {env_label(settings['env'])} · rule {settings['rule']} · seed {settings['seed']}"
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
    return new_live(origin="drawn")


def ensure_live() -> LiveRun:
    """The live run on screen; when a recorded run is shown, a new live run with the sidebar settings.

    Decision: Step, Next intervention and Run to end always act on the run on screen, so what the
    panels show and what runs never differ; changed sidebar settings are marked, and Reset applies
    them (a new run)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if ss[K_SOURCE] != "live" or live is None:
        live = new_live()
    ss[K_FOLLOW] = True
    return live


def guarded(action):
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


def do_step() -> None:
    live = ensure_live()
    if live.finished:
        st.session_state[K_NOTICE] = "The run has finished; press Reset to start again."
    else:
        live.step()


def do_next() -> None:
    live = ensure_live()
    live.next_intervention()


def do_run() -> None:
    live = ensure_live()
    if not live.start_worker():
        st.session_state[K_NOTICE] = ("A run is already in progress." if live.running
                                      else "The run has finished; press Reset to start again.")


def do_reset() -> None:
    """Apply the sidebar: stop the run on screen and start a new live run with the sidebar settings."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None:
        live.stop()
        live.join(timeout=5)
    ss[K_LIVE] = None
    new_live()
    ss[K_NOTICE] = "Reset: a new live run with the sidebar settings. Press Step or Run to end."


def do_show_recorded() -> None:
    """Show the recorded run picked in the sidebar again (the live run stays in this session's Compare)."""
    ss = st.session_state
    live: LiveRun | None = ss[K_LIVE]
    if live is not None and live.running:
        raise ValueError("a run is in progress: stop it before showing a recorded run")
    name = ss.get("ex_recorded_pick")
    if name:
        on_pick_recorded()
    elif ss[K_RECORDED] is not None:
        ss[K_SOURCE], ss[K_FOLLOW] = "recorded", True


def on_world() -> None:
    """A newly chosen world starts from its classroom preset (budget and size)."""
    ss = st.session_state
    preset = preset_for(ss.ex_world)
    ss.ex_budget = preset.budget
    for k, v in preset.sidebar.items():
        ss[f"ex_{k}"] = v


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


def on_upload() -> None:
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
    sidebar_from_run(run)
    ss.setdefault("explore_session_loaded", []).append(run)  # listed on Compare with the session's runs
    ss[K_NOTICE] = f"Loaded run {run.name!r} ({len(run.events)} events)."
    return True


def on_run_upload() -> None:
    f = st.session_state.get("ex_run_zip")
    if f is not None:
        handle_run_upload(f.name, f.getvalue())


def on_pick_recorded() -> None:
    ss = st.session_state
    name = ss.get("ex_recorded_pick")
    if not name:
        return
    try:
        ss[K_RECORDED] = shipped_run(name)
        ss[K_TRUTH] = None
        ss[K_SOURCE] = "recorded"
        ss[K_FOLLOW] = True
        sidebar_from_run(ss[K_RECORDED])
    except RunError as e:
        ss[K_ERROR] = str(e)
