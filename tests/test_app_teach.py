"""The teaching features' UI-free logic: Compare groups by world and method, the ranking table's
h and g + h as the decision used them, "be the rule" overrides, branches and drawn worlds."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from app.screens.explore_panels.ranking import INFINITY, candidate_rows, headline
from app.views.compare_groups import branch_label, with_world_groups, world_of
from tests.app_helpers import page, script, whole_app


# ------------------------------------------------------------------ Compare grouping
class _Run:
    def __init__(self, name, summary):
        self.name, self.summary = name, summary
        self.curve = pd.DataFrame({"probes": [10, 20], "training_probes": [5, 10], "success": [0.0, 1.0]})


def _info(name, env, rule, seed, goal=None, branch=None):
    from hrc.engine.compare import describe_run
    summary = {"config": {"env": env, "goal": goal, "rule": rule, "discovery": "ssd", "seed": seed}}
    if branch:
        summary["branch"] = branch
    return describe_run(_Run(name, summary))


def test_compare_never_pools_worlds_and_keeps_branches_apart():
    infos = [_info("mc0", "minecraft", "hybrid", 0, goal="iron"), _info("mc1", "minecraft", "hybrid", 1, goal="iron"),
             _info("t0", "tree:b=2,d=4,seed=0", "hybrid", 0), _info("t1", "tree:b=2,d=4,seed=0", "hybrid", 1),
             _info("t0b", "tree:b=2,d=4,seed=0", "hybrid", 0, branch={"iteration": 3, "choice": "x4", "of": "t0"})]
    worlds = with_world_groups(infos)
    assert list(worlds) == ["minecraft · goal iron", "tree:b=2,d=4,seed=0"]
    # Same method on two worlds: two groups, one per world (never pooled as one group of 5 seeds).
    assert {i.group for i in worlds["minecraft · goal iron"]} == {"hybrid+ssd"}
    tree_groups = [i.group for i in worlds["tree:b=2,d=4,seed=0"]]
    # A branch is not another seed of its original: it is a group of its own.
    assert tree_groups == ["hybrid+ssd", "hybrid+ssd", "hybrid+ssd · branch at it 3: x4"]
    assert world_of({}) == "unknown world" and branch_label({"branch": "x"}) is None


# ------------------------------------------------------------------ ranking table
def test_ranking_table_shows_the_h_and_f_the_decision_used():
    choice = {"chosen": "b", "rule": "hybrid", "iteration": 4, "candidates": [
        {"subgoal": "a", "ece": 0.0, "ece_se": 0.0, "g": 3, "h": None, "f": None, "has_path": False},
        {"subgoal": "b", "ece": 0.2, "ece_se": 0.1, "g": 4, "h": 2, "f": 6, "has_path": True}]}
    rows = candidate_rows(choice)
    assert [r["candidate"] for r in rows] == ["b", "a"]  # chosen first
    assert rows[0]["h"] == "2" and rows[0]["g + h"] == "6" and rows[0][""] == "★"
    # No estimated path: ∞, never a made-up h = 1 and g + h = 4 (h = 1 would contradict having no path).
    assert rows[1]["h"] == INFINITY and rows[1]["g + h"] == INFINITY
    # An event recorded without f: g + h is the sum of g and h.
    old = candidate_rows({"chosen": "a", "candidates": [{"subgoal": "a", "g": 3, "h": 1}]})
    assert old[0]["g + h"] == "4"


def test_ranking_headline_says_who_chose():
    user = {"chosen": "a", "rule_pick": "b", "chosen_by": "user", "rule": "hybrid", "iteration": 2,
            "candidates": [{"subgoal": "a"}, {"subgoal": "b"}]}
    assert headline(user, "hybrid", 2).startswith("**You** chose **a**")
    assert "would have chosen **b**" in headline(user, "hybrid", 2)
    assert [r[""] for r in candidate_rows(user)] == ["★", "rule"]
    assert headline({"chosen": "a", "iteration": 1}, "ece", 1) == "Rule **ece** chose **a** at iteration 1."


# ------------------------------------------------------------------ branches (engine replay)
TREE = {"env": "tree:b=2,d=4,seed=0", "rule": "hybrid", "discovery": "ssd", "seed": 0, "budget": 100_000}


@pytest.fixture(scope="module")
def tree_run():
    """A small tree run up to its third intervention choice, with one choice made by the user."""
    from hrc.engine import HRCConfig, HRCEngine
    from app import branching as B

    engine = HRCEngine(HRCConfig(**TREE))
    events = []
    while len(B.choice_points(events)) < 3 and not engine.finished:
        if engine.state.phase == "choose" and len(engine.state.controllable) > 1 and not any(
                e.get("chosen_by") == "user" for e in events):
            pv = engine.preview_choice()
            other = next(n for n in pv["valid_choices"] if n != pv["rule_pick"])
            events.append(engine.step(choice=other).to_dict())
        else:
            events.append(engine.step().to_dict())
    return engine.config.to_dict(), events


@pytest.mark.slow  # one small engine run (about 8 s of CPU) shared by the three branch tests
def test_choice_points_list_the_open_choices(tree_run):
    from app import branching as B

    _, events = tree_run
    points = B.choice_points(events)
    assert len(points) == 3
    user = [p for p in points if p.chosen_by == "user"]
    assert len(user) == 1 and user[0].label().startswith(f"iteration {user[0].iteration}: you chose")
    for p in points:
        assert p.chosen in p.options  # the choice was made from the controllable set of that moment


@pytest.mark.slow
def test_branch_replays_the_user_choices_then_takes_the_new_one(tree_run, tmp_path):
    from app import branching as B
    from hrc.engine.runs import load_run

    config, events = tree_run
    point = B.choice_points(events)[-1]
    assert any(e.get("chosen_by") == "user" for e in events[:point.index])  # an override to replay
    alt = next(o for o in point.options if o != point.chosen)
    summary = B.make_branch(config, events, point, alt, tmp_path / "b", "orig")
    run = load_run(tmp_path / "b")
    # The prefix is the original's, the user's earlier override included (same seed, same choices).
    assert [(e["kind"], e["probes"]) for e in run.events[:point.index]] == \
        [(e["kind"], e["probes"]) for e in events[:point.index]]
    assert run.events[point.index]["chosen"] == alt and run.events[point.index]["chosen_by"] == "user"
    assert summary["branch"] == {"of": "orig", "iteration": point.iteration, "event": point.index + 1,
                                 "choice": alt, "original_choice": point.chosen,
                                 "rule_pick": run.events[point.index]["rule_pick"]}
    assert run.events[-1]["kind"] == "Finished"  # the branch runs on to its end


@pytest.mark.slow
def test_a_stopped_original_is_carried_on_to_its_end(tree_run, tmp_path):
    from app import branching as B
    from hrc.engine.runs import load_run

    config, events = tree_run
    last = B.choice_points(events)[-1]
    stopped = events[: last.index + 3]  # stopped two events after its last choice
    summary = B.continue_run(config, stopped, tmp_path / "c", "orig")
    run = load_run(tmp_path / "c")
    assert [(e["kind"], e["probes"]) for e in run.events[: last.index + 1]] == \
        [(e["kind"], e["probes"]) for e in stopped[: last.index + 1]]
    assert run.events[last.index]["chosen"] == last.chosen  # the original's own choice, the user's kept
    assert "branch" not in summary and summary["continued_from"] == "orig"
    assert run.events[-1]["kind"] == "Finished"


@pytest.mark.slow
def test_branch_refuses_a_bad_choice_and_a_diverged_replay(tree_run, tmp_path):
    from app import branching as B

    config, events = tree_run
    point = B.choice_points(events)[-1]
    with pytest.raises(B.BranchError, match="was not a valid choice"):
        B.make_branch(config, events, point, "no-such-subgoal", tmp_path / "x", "orig")
    # A run that took another path (here: its probes edited) is reported, never silently branched.
    bad = [dict(e) for e in events]
    bad[1]["probes"] += 1
    with pytest.raises(B.BranchError, match="left the original run at event 2"):
        B.make_branch(config, bad, point, point.chosen, tmp_path / "y", "orig")
    assert not (tmp_path / "y").exists()


# ------------------------------------------------------------------ no emoji
def test_app_text_uses_no_emoji():
    """Debian's Chromium has no emoji font: emoji are drawn as empty boxes."""
    import re
    root = Path(__file__).resolve().parent.parent / "app"
    emoji = re.compile("[\U0001F000-\U0001FAFF\uFE0F]")
    hits = [f"{p.relative_to(root)}:{k + 1}" for p in root.rglob("*.py")
            for k, line in enumerate(p.read_text(encoding="utf-8").splitlines()) if emoji.search(line)]
    assert hits == []


# ------------------------------------------------------------------ the pages (AppTest)
@pytest.mark.slow  # a live engine on a 7-node tree, stepped through the page, then a branch of it
@pytest.mark.usefixtures("fresh_caches")
def test_be_the_rule_then_branch_then_compare():
    at = whole_app()
    at.selectbox(key="ex_world").set_value("Synthetic tree").run()
    at.number_input(key="ex_tree_d").set_value(3).run()
    at.button(key="btn_step").click().run()
    at.toggle(key="ex_be_rule").set_value(True).run()
    live = at.session_state["explore_live"]
    for _ in range(8):  # to the first choice with two open candidates
        if live.engine.state.phase == "choose" and len(live.engine.state.controllable) > 1:
            break
        at.button(key="btn_be_rule" if live.engine.state.phase == "choose" else "btn_to_choice").click().run()
        assert not at.exception, at.exception
    assert live.engine.state.phase == "choose"
    table = next(d.value for d in at.dataframe if "rules that pick it" in d.value.columns)
    pick = next(s for s in at.selectbox if s.key.startswith("ex_be_rule_pick"))
    rule_pick = pick.value  # the rule's own pick is preselected and named in the table
    assert "(this run)" in table.set_index("candidate").loc[rule_pick, "rules that pick it"]
    other = next(o for o in pick.options if o != rule_pick)
    pick.set_value(other).run()
    at.button(key="btn_be_rule").click().run()
    ev = live.events[-1]
    assert (ev["kind"], ev["chosen"], ev["chosen_by"], ev["rule_pick"]) == ("InterventionChosen", other, "user", rule_pick)
    text = "\n".join(m.value for m in at.markdown)
    assert f"**You** chose **{other}**" in text and f"would have chosen **{rule_pick}**" in text

    # Branch at that choice, taking the rule's pick instead: the branch runs to its end.
    assert at.selectbox(key="ex_branch_point").value is not None
    choice_key = next(s.key for s in at.selectbox if s.key.startswith("ex_branch_choice_"))
    assert at.selectbox(key=choice_key).value == rule_pick
    at.button(key="btn_branch").click().run()
    job = at.session_state["explore_branch_job"]
    job.join(120)
    assert job.error is None and not job.stopped
    at.run()
    assert any("Branch made" in s.value for s in at.success), [e.value for e in at.error]
    runs = dict(at.session_state["compare_uploaded"])
    assert len(runs) == 2  # the original (as far as it went) and the branch

    # Compare: both on one world, the branch a group of its own.
    cp = page("compare", f"""st.session_state.setdefault("compare_uploaded", {runs!r})
st.session_state.setdefault("compare_pick", [])""").run()
    assert not cp.exception, cp.exception
    tables = [d.value for d in cp.dataframe if "run" in d.value.columns]
    assert len(tables) == 1  # one world
    groups = dict(zip(tables[0]["run"], tables[0]["group"]))
    branch = next(r for r in groups if "branch" in r)
    assert groups[branch].startswith("hybrid+ssd · branch at it") and groups[branch].endswith(rule_pick)
    assert sum("branch" not in g for g in groups.values()) == 1


# ------------------------------------------------------------------ draw a world
def test_drawn_table_is_checked_by_the_graph_file_reader(tmp_path):
    from app.views import drawn_world as D
    from hrc.graphs import GraphError, load_graph
    from hrc.graphs.model import ACTION

    assert D.ACTION == ACTION
    g = D.graph_from_table(D.EXAMPLE, D.EXAMPLE_GOAL)
    assert g.goal_name == "house" and g.types[g.index("tool")] == "or"
    # Saved, it is a graph file the loader reads back to the same graph.
    f = tmp_path / "w.json"
    f.write_bytes(D.graph_file_bytes(g))
    back = load_graph(f)
    assert sorted(back.edge_names()) == sorted(g.edge_names()) and back.goal_name == "house"
    assert D.rows_of(back)[3] == {"subgoal": "axe", "type": "and", "parents": "stick, stone"}
    # The same messages as graph files: the table goes through graph_from_json.
    cases = [([{"subgoal": "a", "parents": "b"}, {"subgoal": "b", "parents": "a"}], "a", "has a cycle: a -> b -> a"),
             ([{"subgoal": "a", "parents": ""}], "a", "node 'a' has no path from the root 'A'"),
             ([{"subgoal": "a", "parents": "A, zz"}], "a", "names unknown node 'zz'"),
             ([{"subgoal": "a", "type": "xor", "parents": "A"}], "a", "expected 'and' or 'or'"),
             ([{"subgoal": "a", "parents": "A"}, {"subgoal": "a", "parents": "A"}], "a", "duplicate node name 'a'")]
    for rows, goal, message in cases:
        with pytest.raises(GraphError, match=message):
            D.graph_from_table(rows, goal)
    # Empty editor cells (None / NaN) are blanks, not names.
    assert D.split_parents(float("nan")) == [] and D.split_parents(" a ; b,") == ["a", "b"]


@pytest.mark.usefixtures("fresh_caches")
def test_draw_page_shows_the_message_then_hands_the_world_to_explore():
    before = """if st.session_state.get("bad"):
    st.session_state.setdefault("draw_rows", [{"subgoal": "a", "type": "and", "parents": "b"},
                                              {"subgoal": "b", "type": "or", "parents": "a"}])"""
    bad = page("draw", before)
    bad.session_state["bad"] = True
    bad.run()
    assert not bad.exception, bad.exception
    # The graph-file reader's own message, labelled as the drawn world.
    assert len(bad.error) == 1 and bad.error[0].value.startswith("drawn world: the graph has a cycle:")
    assert not bad.get("iframe")  # nothing drawn for a table that is not a graph
    at = page("draw", before).run()
    assert not at.exception, at.exception
    html = at.get("iframe")[0].proto.srcdoc
    assert "house" in html and "vis.DataSet" in html
    at.selectbox(key="draw_start").set_value("Mini-Craft's recipes").run()
    at.button(key="draw_reset").click().run()  # edit a known world: its table replaces the example
    assert "gold ore" in at.get("iframe")[0].proto.srcdoc and at.session_state["draw_goal"] == "gold ore"
    at.button(key="draw_run").click().run()
    upload = at.session_state["explore_upload"]
    assert upload[0] == "drawn-world.json" and upload[1].startswith("graph:")
    assert at.session_state["ex_world"] == "Uploaded file"


# ------------------------------------------------------------------ small defects
def test_frame_counters_never_pass_their_limit():
    from hrc.envs.render import step_counter

    # Reason: a replay trajectory ran past the episode limit and the frame said "146/100".
    assert step_counter(7, 100) == "7/100" and step_counter(100, 100) == "100/100"
    assert step_counter(146, 100) == "146"
    src = (Path(__file__).resolve().parent.parent / "app" / "screens" / "explore_panels" / "world.py").read_text(encoding="utf-8")
    assert '{**layout, "max_steps": len(steps)}' in src  # the replay counts against its trajectory length


@pytest.mark.usefixtures("fresh_caches")
def test_play_aims_at_the_new_worlds_goal_and_keeps_the_whole_log():
    at = page("play").run()
    names = list(at.session_state["play_world"].subgoal_graph.names)
    shared = next(n for n in ("wood", "stone", "stick") if n in names)
    at.selectbox(key="play_target").set_value(shared).run()
    at.selectbox(key="play_choice").set_value("2D-Minecraft").run()
    assert not at.exception, at.exception
    world = at.session_state["play_world"]
    assert shared in world.subgoal_graph.names  # the old target exists here too ...
    assert at.session_state["play_target"] == world.subgoal_graph.goal_name  # ... but the goal is aimed at
    at.button(key="play_oracle").click().run()
    log = list(at.session_state["play_log"])
    assert log and "got wood" in log[0]
    at.session_state["play_log"] = log = log + [f"step {100 + k}: got item{k}" for k in range(6)]
    at.run()
    assert len(log) > 8  # more than 8 entries: the log is never cut short
    text = "\n".join(m.value for m in at.markdown)
    assert f"**Collected** ({len(log)}): " + " · ".join(log) in text  # every entry, oldest first


@pytest.mark.slow  # builds an engine on the drawn world and steps it to its first intervention
@pytest.mark.usefixtures("fresh_caches")
def test_a_drawn_world_runs_in_explore():
    # AppTest runs one page: the switch to Explore that Draw asks for is made here, as the router would
    at = script("""from app.screens import draw, explore
if st.session_state.pop("draw_go_explore", False):
    st.session_state["on_explore"] = True
(explore if st.session_state.get("on_explore") else draw).render()""", timeout=180).run()
    assert not at.exception
    at.button(key="draw_run").click().run()      # the Draw page's own example, handed to Explore
    assert at.session_state["on_explore"] and at.session_state["ex_world"] == "Uploaded file"
    for _ in range(3):
        at.button(key="btn_next").click().run()
    assert not at.exception and not at.error, [e.value for e in at.error]
    live = at.session_state["explore_live"]
    assert live.settings["env"].startswith("graph:")
    from app.views.drawn_world import EXAMPLE
    assert set(live.engine.true_graph.names) == {r["subgoal"] for r in EXAMPLE}  # the drawn world itself
    assert any(e["kind"] == "InterventionChosen" for e in live.events)

