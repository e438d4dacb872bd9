"""Every page of the app through streamlit.testing.v1.AppTest: it renders without exceptions, Step
changes what is shown, bad uploads give their message, sessions do not share state.

AppTest runs no JavaScript: the pyvis graph is checked through the iframe's srcdoc, figures through
their proto. Caches are cleared before each test so one test's cached runs cannot leak into another.
"""

from __future__ import annotations

import io
import json
import zipfile

import pytest

from tests.app_helpers import (SMALL_TREE, TIMEOUT, markdown, moment, page, page_then, status, whole_app,
                               with_small_tree)

pytestmark = pytest.mark.usefixtures("fresh_caches")


# ------------------------------------------------------------------ Explore
def test_explore_opens_on_the_recorded_run():
    at = whole_app()
    assert not at.exception
    text = markdown(at)
    assert "recorded" in text and "Why this intervention?" in text
    # The graph: discovered and truth side by side, each an in-line pyvis page (srcdoc).
    frames = at.get("iframe")
    assert len(frames) == 2
    for frame in frames:
        html = frame.proto.srcdoc
        assert "vis.DataSet" in html and "cdn.jsdelivr" not in html
    # The overlay is the third view: one pane.
    at.button_group(key="ex_graph_mode").set_value("overlay").run()
    assert not at.exception and len(at.get("iframe")) == 1
    # The whole story of the recorded run is shown: the final event is a Finished one.
    assert "finished" in text
    # one curve at a time (the selector picks which); the other chart is the ranking's ECE bars
    curves = [c for c in at.get("plotly_chart") if str(getattr(c, "key", "")).startswith("ex_fig_")]
    assert len(curves) == 1
    for kind in ("train", "phase", "shd"):
        at.button_group(key="ex_curve").set_value(kind).run()
        assert not at.exception
        assert len([c for c in at.get("plotly_chart") if str(getattr(c, "key", "")).startswith("ex_fig_")]) == 1
    assert len(at.dataframe) >= 2            # ranking table and timeline
    # the recorded run's last choice follows the hybrid plan: the ranking shown is the one that chose the subset
    assert any("ranked nothing" in c.value and "{coal, iron ore}" in c.value for c in at.caption)


def test_explore_without_a_shipped_run_says_how_to_record_one(tmp_path, monkeypatch):
    # No run ships: the page must not fabricate one; it says what is missing and how to record it,
    # and a live run still starts from the sidebar.
    from app import runs as R
    monkeypatch.setattr(R, "RUNS_DIR", tmp_path)
    with pytest.raises(R.RunError, match="app.record_demo"):
        R.load_default_run()
    at = whole_app()
    assert not at.exception, at.exception
    assert [i.value for i in at.info] == [R.no_shipped_run_message()]
    assert str(tmp_path) in R.no_shipped_run_message()
    assert "Why this intervention?" not in markdown(at)  # no panels drawn from invented events
    with_small_tree(at, reset=False)
    at.button(key="btn_step").click().run()
    assert not at.exception, at.exception
    assert "event 1 of 1" in status(at)


def test_step_changes_the_shown_state():
    at = whole_app()
    # Through the widget, as a user would: the 2D-Minecraft goal widget disappears, and its value
    # must survive for the callbacks (without it every other Step fails on the missing key).
    at.selectbox(key="ex_world").set_value("Synthetic tree").run()
    at.number_input(key="ex_tree_d").set_value(3).run()
    at.button(key="btn_step").click().run()
    assert not at.exception, at.exception
    assert not at.error, [e.value for e in at.error]
    assert "live" in markdown(at)
    assert "event 1 of 1" in status(at)
    at.button(key="btn_step").click().run()
    assert "event 2 of 2" in status(at)
    live = at.session_state["explore_live"]
    assert [e["kind"] for e in live.events][:2] == ["InterventionSampled", "GraphUpdated"]
    # After discovery the roots of the tree are reachable: the strip names x0 (the tree's root).
    assert "x0" in status(at)
    at.button(key="btn_next").click().run()
    assert live.events[-1]["kind"] in ("InterventionSampled", "Finished")
    # Reset applies the sidebar: a new live run with its settings, no events yet; the recorded run
    # comes back with "Show this recorded run".
    at.button(key="btn_reset").click().run()
    fresh = at.session_state["explore_live"]
    assert fresh is not live and fresh.settings == live.settings and not fresh.events
    at.button(key="btn_show_recorded").click().run()
    assert "recorded" in markdown(at) and at.session_state["explore_source"] == "recorded"


def test_run_to_end_in_the_background():
    at = whole_app()
    with_small_tree(at, reset=False)
    at.button(key="btn_run").click().run()
    live = at.session_state["explore_live"]
    live.join(TIMEOUT)  # the fragment's run_every does not tick in AppTest: wait for the thread
    assert not live.running and live.progress.read()["error"] is None
    at.run()
    assert not at.exception
    assert live.events[-1]["kind"] == "Finished"
    assert "finished" in markdown(at)


def test_moment_slider_shows_the_past():
    at = whole_app()
    n = moment(at).value
    assert n > 5
    moment(at).set_value(2).run()
    assert f"event 2 of {n}" in status(at)
    assert at.session_state["explore_follow"] is False


def test_bad_world_upload_gives_the_message():
    at = page_then("explore", "page.handle_world_upload('broken.json', b'{\"nodes\": 3')")
    assert not at.exception
    errors = " ".join(e.value for e in at.error)
    assert "broken.json" in errors and "not valid JSON" in errors


def test_cyclic_graph_upload_names_the_cycle():
    bad = {"nodes": [{"id": "A"}, {"id": "x"}, {"id": "y"}],
           "edges": [{"source": "A", "target": "x"}, {"source": "x", "target": "y"}, {"source": "y", "target": "x"}],
           "graph": {"goal": "y"}}
    at = page_then("explore", f"page.handle_world_upload('loop.json', {json.dumps(bad).encode()!r})")
    assert "cycle" in " ".join(e.value for e in at.error)


def test_valid_graph_upload_becomes_the_world():
    from tests.run_fixtures import iron_chain_graph
    raw = json.dumps(iron_chain_graph().to_dict()).encode()
    at = page_then("explore", f"page.handle_world_upload('mine.json', {raw!r})")
    assert not at.exception and not at.error
    assert at.session_state["ex_world"] == "Uploaded file"
    assert at.session_state["explore_upload"][1].startswith("graph:")


def test_bad_run_zip_gives_the_message():
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("run/curve.csv", "probes,training_probes,success\n")
    at = page_then("explore", f"page.handle_run_upload('run.zip', {buf.getvalue()!r})")
    assert "events.jsonl is missing" in " ".join(e.value for e in at.error)


def test_sessions_do_not_share_state():
    a = whole_app()
    b = whole_app()
    for k, v in SMALL_TREE.items():
        a.session_state[k] = v
    a.run()
    a.button(key="btn_step").click().run()
    b.run()
    assert a.session_state["explore_live"] is not None
    assert b.session_state["explore_live"] is None  # b never stepped: it still shows the recorded run
    assert "recorded" in markdown(b) and "live" not in markdown(b).split("Explore", 1)[1][:300]


# ------------------------------------------------------------------ other pages
def test_compare_overlays_the_shipped_runs():
    at = page("compare").run()
    assert not at.exception, at.exception
    assert len(at.get("plotly_chart")) == 1
    table = at.dataframe[0].value
    assert "probes_to_0.5" in table.columns and len(table) >= 2


def test_compare_adds_every_seed_of_a_benchmark_method():
    from app import runs as R

    groups = R.benchmark_groups()
    assert "minecraft-iron" in groups, "assets/benchmark_runs ships HRC and the baselines on 2D-Minecraft iron"
    methods = groups["minecraft-iron"]
    # HRC_h and every baseline of the comparison are there (bench_baselines.py --ship).
    assert {"hybrid+ssd", "cdhrl", "ppo", "dqn-her", "hac"} <= set(methods)
    at = page("compare").run()
    at.multiselect(key="compare_pick").set_value([]).run()  # the benchmark runs alone (no recorded demo runs)
    at.multiselect(key="compare_bench").set_value(["hybrid+ssd", "cdhrl"]).run()
    assert not at.exception, at.exception
    table = at.dataframe[0].value
    for m in ("hybrid+ssd", "cdhrl"):
        rows = table[table["group"] == m]
        # Every seed of the method once, under the method's own name (cdhrl is not random+sdi).
        assert sorted(rows["seed"]) == sorted({int(p.name.rsplit("seed", 1)[1]) for p in methods[m]})
    groups_table = at.dataframe[1].value  # several seeds of one method: the per-group table appears
    g = groups_table.set_index("group")
    assert g.loc["hybrid+ssd", "runs"] == len(methods["hybrid+ssd"]) and g.loc["cdhrl", "runs"] == len(methods["cdhrl"])


def test_the_same_run_picked_twice_counts_once():
    # A seed must count once in a mean: a run shown twice (here one shipped run, uploaded under two
    # names) is left out the second time, and the page says so.
    from app import runs as R

    raw = R.zip_directory(R.RUNS_DIR / "tree-random")   # a shipped run, uploaded twice
    at = page("compare", f"page.add_run_zip('seed.zip', {raw!r}); page.add_run_zip('copy-of-seed.zip', {raw!r})")
    at.run()
    assert not at.exception and not at.error, [e.value for e in at.error]
    note = next(c.value for c in at.caption if c.value.startswith("Left out, the same run as one already shown"))
    left_out = set(note.split(": ", 1)[1].rstrip(".").split(", "))
    assert "copy-of-seed" in left_out and "seed" not in left_out    # the first upload is the one counted


def test_compare_refuses_a_bad_zip():
    at = page("compare", "page.add_run_zip('junk.zip', b'not a zip')").run()
    assert "junk.zip" in " ".join(e.value for e in at.error)


def test_play_moves_the_agent_and_the_oracle_reaches_the_goal():
    at = page("play").run()
    assert not at.exception
    world = at.session_state["play_world"]
    t0 = int(world.t[0])
    at.button(key="play_Right").click().run()
    assert int(at.session_state["play_world"].t[0]) == t0 + 1  # one button, one environment step
    at.button(key="play_oracle").click().run()
    # Mini-Craft's goal is gold ore; the oracle's planner always gets there within the 60-step limit.
    assert "reached gold ore" in " ".join(i.value for i in at.info)
    html = at.get("iframe")[0].proto.srcdoc
    assert "gold ore" in html


def test_cost_study_shows_the_small_sweep_and_runs_a_larger_one():
    at = page("cost_study").run()
    assert not at.exception, at.exception
    fig = at.get("plotly_chart")[0].proto.spec
    assert "slope" in fig  # every curve's legend names its fitted log-log slope
    table = at.dataframe[0].value
    assert {"random", "hybrid (1/(1+t) errors)"} <= set(table["label"])
    at.session_state["cost_sizes"] = [3, 4, 5, 6, 7]
    at.button(key="cost_run").click().run()
    job = at.session_state["cost_job"]
    job.join(60)
    assert job.error is None and job.result is not None
    # 5 depths x 5 trees, every rule x error model except random's single error model: 5*5*7 rows.
    assert len(job.result) == 5 * 5 * 7


def test_compare_runs_rules_in_the_background():
    at = page("compare").run()
    at.multiselect(key="compare_rules").set_value(["random"]).run()
    at.number_input(key="compare_seeds").set_value(1).run()
    at.button(key="compare_run").click().run()
    job = at.session_state["compare_job"]
    job.join(TIMEOUT)
    assert job.error is None and job.result == 1  # one rule x one seed
    at.run()
    assert not at.exception, at.exception
    # The new tree run (b=2, d=4) gets a world of its own: its own plot and table, never pooled with
    # the shipped runs picked by default, those of the world with the most runs (the b=3, d=3 tree;
    # a new run must never join their "random+ssd" group).
    tables = [set(d.value["run"]) for d in at.dataframe if "run" in d.value.columns]
    tree = next(t for t in tables if "tree-random-seed0" in t)
    assert tree == {"tree-random-seed0"}
    assert any("tree-random-s1" in t for t in tables)
    assert len(at.get("plotly_chart")) == 2
    heads = markdown(at)
    assert "World: tree:b=2,d=4,seed=0" in heads and "World: tree:b=3,d=3" in heads


def test_live_run_saves_a_run_folder_the_engine_reads(tmp_path):
    from app import runs as R
    from app.session import LiveRun

    live = LiveRun({"env": "tree:b=2,d=3,seed=0", "rule": "hybrid", "discovery": "ssd", "seed": 0,
                    "budget": 100_000, "goal": None})
    for _ in range(5):
        live.step()
    out = live.save(tmp_path / "run")
    back = R.load_run_dir(out)  # through hrc.engine.runs.load_run
    assert back.events == live.events
    assert (out / "checkpoint").is_dir()
    # And the zip the app offers for download loads back the same events.
    assert R.load_run_zip(R.zip_directory(out), "run.zip").events == live.events


def test_recorded_run_zip_loads_into_explore():
    from app import runs as R

    raw = R.zip_directory(R.RUNS_DIR / "tree-random")
    at = page_then("explore", f"page.handle_run_upload('tree-random.zip', {raw!r})")
    assert not at.exception and not at.error
    assert "tree-random" in markdown(at)
    labels = {b.label for b in at.get("download_button")}
    assert {"Events (JSONL)", "Curve (CSV)", "Estimated graph (JSON)", "Run folder (.zip)"} <= labels
