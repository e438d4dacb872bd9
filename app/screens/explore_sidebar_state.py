"""The Explore sidebar's values in session state, and the run on screen's settings beside them.

What the sidebar holds (``ex_`` keys), the engine settings a new live run takes from it, the
settings the run on screen was made with (a live run's as applied, a recorded run's from its
configuration), which of them differ, and setting the sidebar to a run's own.
"""

from __future__ import annotations

import streamlit as st

from app.runs import LoadedRun
from app.screens.explore_panels.state import K_RECORDED, K_UPLOAD, RunView
from app.screens.explore_settings import (CRAFTER, CRAFTER_ENGINE, ENV_CHOICES, env_spec, settings_from_run_config,
                                          with_hidden)


def engine_settings() -> dict:
    """The settings a new live run takes from the sidebar (an uploaded world by its session copy's spec)."""
    ss = st.session_state
    upload = ss[K_UPLOAD]
    spec = env_spec(ss.ex_world, goal=ss.ex_goal, crafter_goal=ss.get("ex_crafter_goal"), tree_b=ss.ex_tree_b,
                    tree_d=ss.ex_tree_d, er_n=ss.ex_er_n, er_c=ss.ex_er_c, noise=ss.ex_noise, seed=ss.ex_seed,
                    upload_spec=upload[1] if upload else None)
    spec = with_hidden(spec, ss.get("ex_hidden"))
    goal = ss.ex_goal if ss.ex_world == "2D-Minecraft" else None
    out = {"env": spec, "goal": goal, "rule": ss.ex_rule, "discovery": ss.ex_discovery, "seed": int(ss.ex_seed),
           "budget": int(ss.ex_budget)}
    if ss.ex_world == CRAFTER:
        # the engine settings of the measured benchmark run, so the preset's note holds for this run
        out.update(CRAFTER_ENGINE)
    return out


def env_label(env: str) -> str:
    """The world as the user knows it: an uploaded file by its own name, never the server's temp path."""
    upload = st.session_state.get(K_UPLOAD)
    return f"uploaded {upload[0]}" if upload and env == upload[1] else env


SIDEBAR_KEYS = ("world", "goal", "crafter_goal", "tree_b", "tree_d", "er_n", "er_c", "noise", "hidden", "rule",
                "discovery", "seed", "budget")
"""The sidebar's settings (``ex_`` session keys without the prefix), in the order they are named."""
WORLD_KEYS = {"2D-Minecraft": ("goal",), CRAFTER: ("crafter_goal",), "Synthetic tree": ("tree_b", "tree_d", "noise"),
              "Synthetic semi-ER": ("er_n", "er_c", "noise")}
"""The sidebar settings that belong to one world (the others are not drawn, so they cannot differ)."""
K_APPLIED = "explore_applied"          # {run key: the sidebar values a live run was made with}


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


def run_values(view: RunView) -> dict | None:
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
    ran = run_values(view)
    if ran is None:
        return []
    now = sidebar_values()
    if ran.get("world") != now.get("world"):
        return ["world"] + [k for k in ("rule", "discovery", "seed", "budget") if ran.get(k) != now.get(k)]
    names = {"crafter_goal": "goal", "tree_b": "branching b", "tree_d": "depth d", "er_n": "nodes n", "er_c": "c",
             "noise": "noise ρ", "hidden": "hidden subgoals", "upload": "uploaded file"}
    out = []
    for k, v in now.items():
        if k in ran and ran[k] != v and not (k == "hidden" and not v and not ran[k]):
            out.append(names.get(k, k))
    return out


def run_settings_line(view: RunView) -> str:
    """The settings the run on screen was made with, in one line under the header."""
    vals = run_values(view)
    if vals is None:
        return ""
    world = vals.get("world")
    if world == "Uploaded file" and vals.get("upload"):
        world = f"uploaded {vals['upload']}"
    extra = {"2D-Minecraft": lambda v: f" · goal {v.get('goal')}",
             CRAFTER: lambda v: f" · goal {v.get('crafter_goal')}",
             "Synthetic tree": lambda v: f" (b = {v.get('tree_b')}, d = {v.get('tree_d')}, ρ = {v.get('noise')})",
             "Synthetic semi-ER": lambda v: f" (n = {v.get('er_n')}, c = {v.get('er_c')}, ρ = {v.get('noise')})"}
    where = world + (extra[world](vals) if world in extra else "")
    hidden = f" · hidden {vals['hidden']}" if vals.get("hidden") else ""
    budget = (f" · budget {int(vals['budget']):,} probes" if view.live is not None and vals.get("budget") else "")
    return (f"Made with: {where}{hidden} · rule {vals.get('rule')} · discovery {vals.get('discovery')} · "
            f"seed {vals.get('seed')}{budget}")


def sidebar_from_run(run: LoadedRun) -> None:
    """Set the sidebar to the settings a recorded run was made with, so sidebar and panels agree."""
    if not run.config.get("env"):
        return
    ss = st.session_state
    values = settings_from_run_config(run.config)
    if values["world"] not in ENV_CHOICES:
        # a recorded Crafter run without the package: it replays, but the sidebar cannot offer its world
        values = {k: values[k] for k in ("rule", "discovery", "seed")}
    for k, v in values.items():
        ss[f"ex_{k}"] = v
    ss["ex_hidden"] = ""
