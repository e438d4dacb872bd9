"""Run to end in a worker process, Stop, the progress start value, and the classroom presets."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest


from streamlit.testing.v1 import AppTest

from app.screens import explore_settings as ES
from app.session import LiveRun

MAIN = str(Path(__file__).resolve().parent.parent / "app" / "main.py")
TIMEOUT = 120
TREE = {"env": "tree:b=2,d=3,noise=0.1,seed=0", "rule": "hybrid", "discovery": "ssd", "seed": 0,
        "budget": 100_000, "goal": None}
TIMING_FIELDS = ("wall", "fit_seconds")  # wall-clock measurements: the only fields allowed to differ


def _same_run(a: list[dict], b: list[dict]) -> bool:
    strip = (lambda evs: json.dumps([{k: v for k, v in e.items() if k not in TIMING_FIELDS} for e in evs]))
    return strip(a) == strip(b)


@pytest.fixture(scope="module")
def in_process_tree() -> list[dict]:
    live = LiveRun(TREE)
    while not live.finished:
        live.step()
    return live.events


@pytest.mark.slow  # real engine runs in a worker process (~3-10 s quiet, 4x under load)
def test_worker_process_runs_to_the_end_like_plain_stepping(in_process_tree):
    from hrc.engine import HRCEngine

    live = LiveRun(TREE)
    before = live.engine
    assert live.start_worker()
    assert not live.start_worker()  # a second click must not start a second worker
    handing_back, deadline = set(), time.monotonic() + TIMEOUT
    while live.running and time.monotonic() < deadline:
        handing_back.add(live.progress.read()["handing_back"])
        time.sleep(0.005)
    p = live.progress.read()
    assert not live.running and p["error"] is None and not p["stopped"]
    # While the checkpoint is read the page knows the engine is on its way (the watcher waits for it
    # instead of redrawing a running page); once back, the flag is down.
    assert True in handing_back and not p["handing_back"]
    # The same seed gives the same run in the worker process as stepped here, event for event.
    assert _same_run(live.events, in_process_tree)
    # The engine came back through its checkpoint: a new object, finished, with the same log.
    assert isinstance(live.engine, HRCEngine) and live.engine is not before and live.finished
    assert len(live.engine.events) == len(live.events)


@pytest.mark.slow  # real engine runs in a worker process (~3-10 s quiet, 4x under load)
def test_worker_continues_a_stepped_run_exactly(in_process_tree):
    live = LiveRun(TREE)
    live.step()
    live.step()
    spent = live.events[-1]["probes"]
    assert spent > 0
    live.start_worker()
    # Progress counts from what the run has spent already, not from 0.
    assert live.progress.read()["probes"] >= spent
    live.join(TIMEOUT)
    assert live.progress.read()["error"] is None
    assert _same_run(live.events, in_process_tree)


@pytest.mark.slow  # real engine runs in a worker process (~3-10 s quiet, 4x under load)
def test_stop_ends_the_worker_and_hands_back_a_usable_engine():
    live = LiveRun({"env": "minicraft", "rule": "hybrid", "discovery": "ssd", "seed": 0, "budget": 300_000,
                    "goal": None})
    live.start_worker()
    deadline = time.monotonic() + TIMEOUT
    while live.n_events < 3 and live.running and time.monotonic() < deadline:
        time.sleep(0.02)
    live.stop()
    live.join(TIMEOUT)
    p = live.progress.read()
    assert not live.running and p["stopped"] and p["error"] is None
    assert not live.finished  # Mini-Craft needs ~30 events: Stop after 3 left most of it undone
    # The page's log and the engine's own agree, and the engine steps on from where it stopped.
    assert len(live.engine.events) == live.n_events
    n = live.n_events
    assert live.step() is not None and live.n_events == n + 1


def test_runner_interrupt_cuts_training_and_abandons_sampling():
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.policies.runner import PhaseInterrupted

    eng = HRCEngine(HRCConfig(env="minicraft", seed=0, budget=300_000))
    eng.runner.interrupt = lambda: True
    with pytest.raises(PhaseInterrupted):
        eng.step()  # the first phase samples: abandoned before it changed anything
    assert eng.state.phase == "sample" and not eng.events and eng.total_probes == 0
    eng.runner.interrupt = None
    eng.step()
    eng.step()
    assert eng.state.phase == "train"
    eng.runner.interrupt = lambda: True
    ev = eng.step()  # a training chunk ends at once, as at the budget, with its event
    assert ev.kind == "SubgoalsTrained" and eng.state.probes["training"] == 0


# ------------------------------------------------------------------ presets
def test_every_world_has_a_preset_the_sidebar_shows():
    for world in ES.ENV_CHOICES:
        pre = ES.preset_for(world)
        assert pre.budget > 0 and f"{pre.budget:,}" in pre.describe()
    # The classroom budgets differ by world: a tree does not get 2D-Minecraft's.
    assert ES.preset_for("Synthetic tree").budget < ES.preset_for("2D-Minecraft").budget


def test_recorded_runs_budget_is_not_carried_to_the_sidebar():
    # The shipped 2D-Minecraft run was recorded at the benchmark's 2 M probes.
    got = ES.settings_from_run_config({"env": "minecraft", "goal": "iron", "budget": 2_000_000})
    assert got["budget"] == ES.PRESETS["2D-Minecraft"].budget != 2_000_000


def test_choosing_a_world_applies_its_preset():
    at = AppTest.from_file(MAIN, default_timeout=TIMEOUT).run()
    assert not at.exception
    world = at.session_state["ex_world"]
    assert at.session_state["ex_budget"] == ES.preset_for(world).budget
    at.session_state["ex_budget"] = 2_000_000
    at.selectbox(key="ex_world").set_value("Synthetic tree").run()
    pre = ES.preset_for("Synthetic tree")
    assert at.session_state["ex_budget"] == pre.budget
    assert at.session_state["ex_tree_d"] == pre.sidebar["tree_d"]
    assert any("Classroom preset" in c.value for c in at.sidebar.caption)
