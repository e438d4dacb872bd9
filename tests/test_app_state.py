"""The run on screen is one thing: the Moment slider follows a live run to its last event, Stop
says where it stopped, the sidebar marks settings that differ from the shown run, pages keep the
state, messages belong to their run, and the ranking panel's words match its cells.

Every test drives the real page through streamlit.testing.v1.AppTest (no JavaScript runs: a
browser's own reports are imitated by setting a widget to the value a browser would send).
"""

from __future__ import annotations

import pytest
from streamlit.testing.v1 import AppTest

from tests.app_helpers import REPO, TIMEOUT, markdown, moment, router, script, status, whole_app, with_small_tree

pytestmark = pytest.mark.usefixtures("fresh_caches")


# ------------------------------------------------------------------ 1. Run to end lands on the end
@pytest.mark.slow  # a real tree run in the worker process (~5-20 s)
def test_run_to_end_follows_live_to_the_last_event():
    at = whole_app()
    with_small_tree(at)
    at.button(key="btn_run").click().run()
    live = at.session_state["explore_live"]
    redraws = 0
    while live.running or redraws == 0:
        n = len(live.events)  # counted before the redraw: the page then shows at least n events
        at.run()  # the page redraws as events arrive (the watcher's reruns in a browser)
        if n > 1 and not live.running:
            break
        if n > 1:
            slider = moment(at)
            # A new slider is created at the shown moment (the latest event), not at event 1:
            # a browser that reports the new widget's default back must change nothing.
            assert slider.value == slider.max
            assert list(slider.proto.default) == [slider.value]
            slider.set_value(slider.proto.default[0]).run()
            assert at.session_state["explore_follow"] is True
            redraws += 1
        live.join(0.5)
    live.join(TIMEOUT)
    assert live.progress.read()["error"] is None
    at.run()
    assert not at.exception, at.exception
    n = len(live.events)
    assert live.events[-1]["kind"] == "Finished"
    # The end: the last event, the finished headline, the final state in the status strip.
    assert moment(at).value == n and f"event {n} of {n}" in status(at)
    assert list(moment(at).proto.default) == [n]  # created at the end, not at event 1
    headline = next(m.value for m in at.markdown if m.value.startswith("**") and "finished" in m.value.lower())
    assert "finished" in headline.lower()
    curves = [c for c in at.get("plotly_chart") if str(getattr(c, "key", "")).startswith("ex_fig_")]
    assert curves, "the curves are drawn at the end"


def test_moving_the_slider_back_turns_follow_off_and_its_end_turns_it_on():
    at = whole_app()
    n = int(moment(at).max)
    moment(at).set_value(2).run()
    assert at.session_state["explore_follow"] is False and f"event 2 of {n}" in status(at)
    moment(at).set_value(n).run()
    assert at.session_state["explore_follow"] is True and f"event {n} of {n}" in status(at)


@pytest.mark.slow  # a real Mini-Craft run in the worker process, stopped
def test_stop_says_where_it_stopped(monkeypatch):
    from app.screens.explore_panels import progress

    # The click's own run waits for the hand-back (HAND_BACK_WAIT_S, here long enough for a loaded
    # machine) and then redraws the page: one click, and the page says where the run stopped.
    monkeypatch.setattr(progress, "HAND_BACK_WAIT_S", TIMEOUT)
    at = whole_app()
    at.session_state["ex_world"] = "Mini-Craft"
    at.run()
    at.button(key="btn_reset").click().run()
    at.button(key="btn_run").click().run()
    live = at.session_state["explore_live"]
    import time
    deadline = time.monotonic() + TIMEOUT
    while live.n_events < 2 and live.running and time.monotonic() < deadline:
        time.sleep(0.05)
    at.run()
    at.button(key="btn_stop").click().run()
    assert live.stop_requested and not live.running
    k = live.n_events
    assert not live.finished
    assert any(f"Stopped at event {k} " in i.value for i in at.info), [i.value for i in at.info]
    assert f"event {k} of {k}" in status(at)
    assert not [c for c in at.caption if "Stopping at event" in c.value]  # the page is past the hand-back


# ------------------------------------------------------------------ 2. one source of truth
def test_changed_settings_are_marked_until_reset_applies_them():
    at = whole_app()
    assert not [w for w in at.sidebar.warning if "changed" in w.value]  # the sidebar is the shown run's
    shown = at.session_state["explore_recorded"].name
    at.selectbox(key="ex_world").set_value("Synthetic tree").run()
    marks = [w.value for w in at.sidebar.warning]
    assert any(m.startswith("changed: Reset to apply") and "world" in m for m in marks), marks
    assert shown in markdown(at)  # the panels still show the recorded run, and say so
    at.button(key="btn_reset").click().run()
    assert not at.exception, at.exception
    live = at.session_state["explore_live"]
    assert live.settings["env"].startswith("tree:") and not live.events
    assert not [w for w in at.sidebar.warning if "changed" in w.value]
    assert any(c.value.startswith("Made with: Synthetic tree") for c in at.caption)
    at.number_input(key="ex_seed").set_value(3).run()
    assert any("seed" in w.value for w in at.sidebar.warning if w.value.startswith("changed"))
    at.button(key="btn_step").click().run()
    # Step goes on with the run on screen (seed 0); the change stays marked until Reset.
    assert at.session_state["explore_live"] is live and live.settings["seed"] == 0 and len(live.events) == 1
    assert any("seed" in w.value for w in at.sidebar.warning if w.value.startswith("changed"))


def test_another_page_keeps_the_sidebar_and_the_run():
    at = router().run()
    with_small_tree(at)
    at.button(key="btn_step").click().run()
    live = at.session_state["explore_live"]
    at.session_state["page"] = "compare"
    at.run()
    at.run()  # two runs of a page without the sidebar: Streamlit would have dropped its widget state
    assert not at.exception, at.exception
    at.session_state["page"] = "explore"
    at.run()
    assert at.session_state["ex_world"] == "Synthetic tree" and at.session_state["ex_tree_d"] == 3
    assert at.session_state["explore_live"] is live and "event 1 of 1" in status(at)
    assert not [w for w in at.sidebar.warning if "changed" in w.value]


def test_run_hrc_on_a_drawn_world_starts_its_run_with_the_preset():
    from app.screens.explore_settings import preset_for

    at = router("st.session_state.setdefault('page', 'draw')").run()
    at.session_state["page"] = "explore"
    at.run()  # Mini-Craft's recorded run on screen first
    at.session_state["page"] = "draw"
    at.run()
    # A real browser session can lose the state of a sidebar widget it has not drawn for a while (the
    # 2D-Minecraft goal while another world is shown) before the button's callback runs.
    del at.session_state["ex_goal"]
    at.button(key="draw_run").click().run()
    assert not at.exception, at.exception
    at.session_state["page"] = "explore"
    at.run()
    assert not at.exception, at.exception
    live = at.session_state["explore_live"]
    budget = preset_for("Uploaded file").budget
    assert live is not None and live.settings["env"].startswith("graph:") and live.settings["budget"] == budget
    assert at.session_state["ex_world"] == "Uploaded file" and at.session_state["ex_budget"] == budget
    assert f"Classroom preset: budget {budget:,} probes" in " ".join(c.value for c in at.sidebar.caption)
    assert any(c.value.startswith("Made with: uploaded drawn-world.json") for c in at.caption)
    assert not [w for w in at.sidebar.warning if "changed" in w.value]


def test_a_message_belongs_to_its_run():
    from app.screens.explore_panels.state import K_RUN_MSG, live_key
    from app.screens.explore_panels.teach import K_BRANCH_MSG

    at = whole_app()
    with_small_tree(at)
    at.button(key="btn_step").click().run()  # the branch panel is drawn under a run's events
    first = at.session_state["explore_live"]
    at.session_state[K_BRANCH_MSG] = (live_key(first), "success", "Branch made: at iteration 1 it chose x1")
    at.session_state[K_RUN_MSG] = (live_key(first), "info", "Stopped at event 4 (1,000 probes).")
    at.run()
    assert [s.value for s in at.success] == ["Branch made: at iteration 1 it chose x1"]
    assert any(i.value.startswith("Stopped at event 4") for i in at.info)
    at.button(key="btn_reset").click().run()  # another run on screen: the messages were about the first
    assert at.session_state["explore_live"] is not first
    assert not [s for s in at.success if "Branch made" in s.value]
    assert not [i for i in at.info if i.value.startswith("Stopped at")]


# ------------------------------------------------------------------ 4. the ranking panel
def _show_first_choice(at: AppTest, run: str) -> None:
    at.selectbox(key="ex_recorded_pick").set_value(run).run()
    events = at.session_state["explore_recorded"].events
    k = next(i for i, e in enumerate(events) if e["kind"] == "InterventionChosen")
    moment(at).set_value(k + 1).run()


def test_a_blind_choice_says_so_with_dashes():
    at = whole_app()
    _show_first_choice(at, "minecraft-iron-hybrid")  # iteration 1: iron is not yet in the data
    assert not at.exception, at.exception
    text = markdown(at)
    assert ("Blind choice: the goal has not appeared in the data yet, so ECE is undefined; the tie-break "
            "(shortest-path over single subgoals) decided.") in text
    assert "Every candidate has ECE 0" not in text
    table = at.dataframe[0].value
    assert set(table["ECE"]) == {"—"} and set(table["± se"]) == {"—"}
    assert "None" not in table.astype(str).to_string()


def test_ece_zero_is_said_only_when_every_candidate_has_zero():
    from app.screens.explore_panels.ranking import ece_note

    zero = {"rule": "hybrid", "ece_defined": True, "candidates": [{"subgoal": "a", "ece": 0.0}, {"subgoal": "b", "ece": 0.0}]}
    assert ece_note(zero).startswith("Every candidate has ECE 0 here")
    some = {"rule": "hybrid", "ece_defined": True, "candidates": [{"subgoal": "a", "ece": 0.0}, {"subgoal": "b", "ece": 0.3}]}
    assert ece_note(some) is None
    # A rule that computes no ECE (random) leaves the cells empty: never "ECE 0".
    rnd = {"rule": "random", "ece_defined": True, "tie_break": "random rule: uniform seeded draw among 2 → chose a",
           "candidates": [{"subgoal": "a", "ece": None}]}
    assert "scores no ECE" in ece_note(rnd) and "ECE 0" not in ece_note(rnd)


def test_be_the_rule_headline_in_both_cases():
    from app.screens.explore_panels.ranking import headline

    differ = {"chosen": "a", "rule_pick": "b", "chosen_by": "user", "rule": "hybrid", "iteration": 2}
    assert headline(differ, "hybrid", 2) == "**You** chose **a** at iteration 2; rule **hybrid** would have chosen **b**."
    same = {"chosen": "stick", "rule_pick": "stick", "chosen_by": "user", "rule": "hybrid", "iteration": 3}
    assert headline(same, "hybrid", 3) == "**You** chose **stick** at iteration 3, as rule **hybrid** would have."
    assert headline({"chosen": "a", "iteration": 1, "chosen_by": "rule"}, "ece", 1) == "Rule **ece** chose **a** at iteration 1."


@pytest.mark.slow  # a live tree engine stepped to its first choice through the page
def test_be_the_rule_choosing_the_rules_pick_says_so_on_the_page():
    at = whole_app()
    with_small_tree(at)
    at.button(key="btn_step").click().run()
    at.toggle(key="ex_be_rule").set_value(True).run()
    live = at.session_state["explore_live"]
    for _ in range(6):
        if live.phase == "choose":
            break
        at.button(key="btn_to_choice").click().run()
    pick = next(s for s in at.selectbox if s.key.startswith("ex_be_rule_pick"))
    rule_pick = pick.value
    at.button(key="btn_be_rule").click().run()
    assert not at.exception, at.exception
    assert live.events[-1]["chosen_by"] == "user" and live.events[-1]["rule_pick"] == rule_pick
    assert f"**You** chose **{rule_pick}** at iteration" in markdown(at)
    assert "as rule **hybrid** would have." in markdown(at)
    assert "Rule **hybrid** chose" not in markdown(at)


# ------------------------------------------------------------------ 3. Compare lists every run
def test_compare_lists_every_run_of_the_session_and_the_same_choices():
    at = router().run()
    with_small_tree(at)
    for _ in range(3):
        at.button(key="btn_next").click().run()
    live = at.session_state["explore_live"]
    at.session_state["page"] = "compare"
    at.run()
    assert not at.exception, at.exception
    table = next(d.value for d in at.dataframe if "interventions" in d.value.columns)
    from tests.run_fixtures import recorded_run_names
    # The live run and every shipped run, each once, grouped by world then method.
    assert set(recorded_run_names()) <= set(table["name"])
    mine = table[table["from"] == "live"]
    assert list(mine["name"]) == ["live run 1"] and mine["world"].iloc[0] == live.settings["env"]
    chosen = [e["chosen"] for e in live.events if e["kind"] == "InterventionChosen"]
    assert mine["interventions"].iloc[0] == " → ".join(chosen) and mine["choices"].iloc[0] == len(chosen)
    keys = list(zip(table["world"], table["method"]))
    assert keys == sorted(keys)
    # The shipped demos that made the same choices are said to, plainly.
    notes = " ".join(i.value for i in at.info)
    # tree b=3, d=3: hybrid takes x0 → x3 on every seed, and random did too on seed 0 (app/record_demo.py
    # ships every pair as it came out); on seeds 1 and 2 random wandered, and the iron and semi-ER pairs differ
    assert ("tree-hybrid, tree-hybrid-s1, tree-hybrid-s2 and tree-random (tree:b=3,d=3): these 4 runs made "
            "the same 2 choices (x0 → x3)") in notes
    for pair in ("minecraft-iron-hybrid and minecraft-iron-random", "semi-er20-hybrid and semi-er20-random"):
        assert pair not in notes  # different choices: not said
    assert "tree-random-s1" not in notes and "tree-random-s2" not in notes
    # The live run (written to the session folder) is on the plot with its own world.
    assert any(f"World: {live.settings['env']}" in m.value for m in at.markdown)


def test_same_choice_notes_need_the_same_world_and_sequence():
    from app.views import session_runs as SR

    a = SR.entry("a", "live", [{"kind": "InterventionChosen", "chosen": "x"}], {"env": "tree", "rule": "hybrid"})
    b = SR.entry("b", "shipped", [{"kind": "InterventionChosen", "chosen": "x"}], {"env": "tree", "rule": "random"})
    c = SR.entry("c", "shipped", [{"kind": "InterventionChosen", "chosen": "x"}], {"env": "minicraft", "rule": "random"})
    d = SR.entry("d", "live", [], {"env": "tree", "rule": "ece"})  # no choice yet: never "the same 0 choices"
    assert SR.same_choice_notes([a, b, c, d]) == ["a and b (tree): these two runs made the same 1 choice (x)."]


# ------------------------------------------------------------------ 5. rough edges
def test_a_synthetic_world_shows_named_subgoals_not_a_blurry_frame():
    at = whole_app()
    with_small_tree(at)
    at.button(key="btn_step").click().run()
    assert not at.exception, at.exception
    # The engine's own frame of a tree world is grey squares under a step counter: not drawn.
    assert not at.get("image")  # AppTest's name for st.image elements (a world frame drawn with st.image)
    assert any(c.value.startswith("A synthetic world has no grid") for c in at.caption)
    chips = next(m.value for m in at.markdown if m.value.startswith('<div class="hrc-backpack">'))
    assert "x0" in chips and "x6" in chips  # every subgoal by its name


def test_upload_boxes_say_the_real_limits():
    import tomllib

    from app.runs import MAX_ZIP_BYTES
    from app.screens.explore_settings import MAX_UPLOAD_BYTES

    at = whole_app()
    at.session_state["ex_world"] = "Uploaded file"
    at.run()
    limits = {u.proto.label: u.proto.max_upload_size_mb for u in at.get("file_uploader")}
    # Streamlit's box prints "Limit N MB per file" from this number (its default says 200MB).
    assert limits["Load a run folder (.zip)"] == MAX_ZIP_BYTES // 2**20 == 50
    assert limits["Graph (.json, .graphml) or recipe book (.json)"] == MAX_UPLOAD_BYTES // 2**20
    config = tomllib.loads((REPO / ".streamlit" / "config.toml").read_text())
    assert config["server"]["maxUploadSize"] == 50


def test_shd_ticks_are_whole_numbers():
    from tests.run_fixtures import recorded_events

    from app.views.curves import shd_figure

    fig = shd_figure(recorded_events("tree-hybrid"), 3)
    assert fig.layout.xaxis.tickformat == "d" and fig.layout.xaxis.dtick >= 1
    assert fig.layout.yaxis.tickformat == "d" and fig.layout.yaxis.dtick >= 1


def test_no_app_text_cites_a_file_that_is_not_shipped():
    # HRC.md is not in the repository: a help text citing "HRC.md §5" sends a class nowhere.
    hits = [f"{p.relative_to(REPO)}:{k + 1}" for p in (REPO / "app").rglob("*.py")
            for k, line in enumerate(p.read_text(encoding="utf-8").splitlines()) if "HRC.md" in line]
    assert not hits, hits


def test_the_favicon_is_a_local_file():
    source = (REPO / "app" / "main.py").read_text(encoding="utf-8")
    assert 'page_icon=str(Path(__file__).resolve().parent / "icon.png")' in source
    assert (REPO / "app" / "icon.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------ 6. the tour
def test_the_tour_walks_real_states_of_a_shipped_run():
    from tests.run_fixtures import recorded_events

    events = recorded_events("semi-er20-hybrid")
    rnd = recorded_events("semi-er20-random")
    at = router("st.session_state.setdefault('page', 'tour')").run()
    assert not at.exception, at.exception
    seen, titles = [], []
    for k in range(12):
        head = next(m.value for m in at.markdown if m.value.startswith("**Stop "))
        seen.append(head)
        titles.append(next(m.value for m in at.markdown if m.value.startswith("### ")))
        n_stops = int(head.split(" of ", 1)[1].split("**", 1)[0])
        event = int(head.split("event ", 1)[1].split(" of ", 1)[0])
        # The status strip is the run as it was after that event: a real state, not a made-up one.
        assert f"event {event} of {len(events)}" in status(at)
        if k + 1 == n_stops:
            break
        at.button(key="tour_next").click().run()
        assert not at.exception, at.exception
    assert 6 <= n_stops <= 8 and len(seen) == n_stops
    # The lesson's parts: the start, discovery, why an intervention, and the end.
    assert titles[0] == "### Iteration 0: random actions only" and titles[-1].startswith("### The end:")
    assert any(t.startswith("### Why intervene on") for t in titles)
    assert any("discovery" in t.lower() for t in titles)
    assert at.button(key="tour_next").disabled
    text = markdown(at)
    r_probes = int(rnd[-1]["probes"])
    assert f"{r_probes:,} probes" in text and "Rule random on the same world" in text
    assert f"{int(events[-1]['probes']):,} system probes" in text
    at.button(key="tour_back").click().run()
    assert next(m.value for m in at.markdown if m.value.startswith("**Stop ")) == seen[-2]


def _small_tree_run_to_end():
    """A live run of the small tree (Reset applies it), Run to end, its worker joined: (app, live run)."""
    at = whole_app()
    with_small_tree(at)
    at.button(key="btn_run").click().run()
    live = at.session_state["explore_live"]
    live.join(TIMEOUT)
    return at, live


@pytest.mark.slow  # a real tree run in the worker process
def test_stop_that_arrives_after_the_end_is_said_too():
    # Stop pressed while the run was taking its last step: the worker never saw it. The page must
    # still say what happened (it said nothing, and the teacher waited for "stopped").
    at, live = _small_tree_run_to_end()
    live.stop()  # too late: the run has ended
    at.run()
    n = live.n_events
    assert live.finished
    assert any(i.value == f"The run finished at event {n} before Stop took effect." for i in at.info)


@pytest.mark.slow  # a real tree run in the worker process
def test_a_stale_stop_click_after_the_end_is_answered():
    # The browser still showed Stop when the page had already taken the finished run back: the
    # click must say so (it said nothing, and a test waiting for "stopped" waited for ever).
    from app.screens.explore_panels import progress

    at, live = _small_tree_run_to_end()
    at.run()  # the page has collected the end
    assert not at.session_state["explore_was_running"]
    after = script("""from app.screens import explore
from app.screens.explore_panels import progress
progress._do_stop()
explore.render()""")
    for key in ("explore_live", "explore_source", "explore_was_running", "explore_recorded", "explore_truth"):
        after.session_state[key] = at.session_state[key]
    after.run()
    assert not after.exception, after.exception
    n = live.n_events
    assert any(i.value == f"The run finished at event {n} before Stop took effect." for i in after.info)
    assert after.session_state[progress.K_REDRAW] is True  # the watcher redraws the page to show it
