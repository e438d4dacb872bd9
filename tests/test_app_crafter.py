"""Crafter in the Explore page: offered when its package is installed, its preset says how slow a live
run is, and the shipped recorded Crafter run replays with Crafter's own picture beside the graphs."""

from __future__ import annotations

import json

import pytest

from tests.app_helpers import REPO, markdown, whole_app

pytest.importorskip("crafter")

pytestmark = pytest.mark.usefixtures("fresh_caches")

RUN = "crafter-stone-hybrid"


def test_crafter_is_a_choice_with_its_goals_and_a_preset_that_states_the_measured_speed():
    from app.screens import explore_settings as ES

    assert ES.CRAFTER in ES.ENV_CHOICES
    goals = ES.crafter_goals()
    assert goals[0] == "collect_stone" and len(goals) == 17 and "collect_diamond" in goals
    assert ES.env_spec("Crafter", crafter_goal="place_table") == "crafter:goal=place_table,size=64,worlds=8"
    measured = json.loads((REPO / "benchmarks" / "results" / "crafter_run.json").read_text())
    note = ES.preset_for("Crafter").describe()
    assert f"{measured['budget'] // 1000} k probes took about {measured['wall_seconds'] / 60:.0f} min" in note
    assert "did not reach the goal" in note and RUN in note
    back = ES.settings_from_run_config({"env": "crafter:goal=collect_stone,size=64,worlds=8", "rule": "hybrid"})
    assert back["world"] == "Crafter" and back["crafter_goal"] == "collect_stone"
    assert back["budget"] == ES.PRESETS["Crafter"].budget


def test_a_live_crafter_run_takes_the_benchmarks_engine_settings():
    from app.session import engine_config_kwargs

    kw = engine_config_kwargs({"env": "crafter:goal=collect_stone", "num_envs": 16,
                               "policy": {"replay_capacity": 100_000}})
    assert kw["num_envs"] == 16 and kw["policy"].replay_capacity == 100_000


def test_choosing_crafter_in_the_sidebar_applies_its_preset():
    at = whole_app()
    box = at.selectbox(key="ex_world")
    assert "Crafter" in box.options
    box.set_value("Crafter").run()
    assert not at.exception, at.exception
    assert at.selectbox(key="ex_crafter_goal").value == "collect_stone"
    assert at.session_state["ex_budget"] == 30_000
    assert any("slow on this machine" in c.value for c in at.caption)


def test_the_recorded_crafter_run_replays_with_crafters_picture():
    at = whole_app()
    assert RUN in at.selectbox(key="ex_recorded_pick").options
    at.selectbox(key="ex_recorded_pick").set_value(RUN).run()
    assert not at.exception, at.exception
    assert at.session_state["ex_world"] == "Crafter"
    assert at.session_state["ex_crafter_goal"] == "collect_stone"
    images = at.get("image")
    assert len(images) == 1, "the world panel shows Crafter's own frame"
    assert images[0].proto.imgs[0].caption.startswith("Crafter's own picture")
    assert "collect_stone" in markdown(at)
    frames = at.get("iframe")                 # discovered graph beside the derived truth
    assert len(frames) == 2 and all("collect_wood" in f.proto.srcdoc for f in frames)


def test_without_the_package_the_sidebar_says_how_to_add_crafter_and_its_run_still_replays(monkeypatch):
    # ENV_CHOICES is fixed at import, so a machine without crafter is imitated by the tuple it would get
    from app.screens import explore_settings as ES
    from app.screens import explore_sidebar, explore_sidebar_state

    without = tuple(c for c in ES.ENV_CHOICES if c != ES.CRAFTER)
    for module in (ES, explore_sidebar, explore_sidebar_state):
        monkeypatch.setattr(module, "ENV_CHOICES", without)
    at = whole_app()
    assert "Crafter" not in at.selectbox(key="ex_world").options
    assert any(c.value == ES.CRAFTER_INSTALL_NOTE for c in at.caption)
    world = at.session_state["ex_world"]
    at.selectbox(key="ex_recorded_pick").set_value(RUN).run()
    assert not at.exception, at.exception
    assert at.session_state["ex_world"] == world     # the sidebar keeps a world it can offer
    assert len(at.get("image")) == 1
