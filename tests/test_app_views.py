"""The app's UI-free building blocks: snapshots of event dicts, graph views and HTML, run zips,
world uploads and the background worker (no Streamlit needed)."""

from __future__ import annotations

import io
import json
import threading
import zipfile

import pytest


from app import runs as R
from app.screens import explore_settings as ES
from app.session import LiveRun
from app.views import graph_view as G
from app.views import snapshot as S
from hrc.graphs import SubgoalGraph, discoverable_parents, semi_er_graph
from tests.run_fixtures import iron_chain_graph, recorded_events, recorded_run_names


# ------------------------------------------------------------------ snapshots
@pytest.mark.parametrize("name", ["tree-hybrid", "minecraft-iron-hybrid"])
def test_snapshot_folds_events_into_sets(name):
    # Runs the real engine recorded; every expected value is computed here from the raw log,
    # independently of the fold, so a fold that drops, reorders or misreads events fails.
    events = recorded_events(name)
    first_graph = next(k for k, e in enumerate(events) if e["kind"] == "GraphUpdated")
    snap = S.build_snapshot(events, first_graph)
    # Iteration 0 intervenes on nothing: what it can reach are the children of A alone.
    assert snap.intervened == []
    roots = {t for s, t in events[first_graph]["edges"] if s == "A"}
    assert roots and set(snap.reachable) <= roots
    final = S.build_snapshot(events)
    # IS is the chosen subgoals in the order they were chosen (Algorithm 1), and it is the
    # set the last sampling ran with.
    chosen = [e["chosen"] for e in events if e["kind"] == "InterventionChosen"]
    assert final.intervened == chosen
    assert final.intervened == [e for e in events if e["kind"] == "InterventionSampled"][-1]["intervention_set"]
    # CS = the last trained controllable set minus IS (module Decision); disjoint from IS.
    last_trained = [e for e in events if e["kind"] == "SubgoalsTrained"][-1]["controllable"]
    assert set(final.controllable) == set(last_trained) - set(chosen)
    assert not set(final.controllable) & set(final.intervened)
    goal = next(e["goal"] for e in events if e["kind"] == "Evaluated")
    last_success = [e for e in events if e["kind"] == "Evaluated"][-1]["success"]
    assert final.goal_status(goal) == ("reached" if last_success >= 0.5 else "controllable")
    assert final.finished == events[-1] and final.probes == events[-1]["probes"]
    # the state at any moment only depends on the events up to it
    k = len(events) // 2
    early, cut = S.build_snapshot(events, k), S.build_snapshot(events[: k + 1])
    cut.n_events = early.n_events
    assert early == cut


def test_snapshot_before_any_event_is_empty():
    snap = S.build_snapshot([], None)
    assert snap.index == -1 and snap.event is None and snap.probes == 0


def test_probes_to_success_is_first_crossing():
    pts = [(100, 0.0), (200, 0.49), (300, 0.5), (400, 0.9)]
    assert S.probes_to_success(pts) == 300  # 0.5 counts as reached (>=)
    assert S.probes_to_success(pts[:2]) is None


def test_every_event_kind_has_a_sentence():
    from hrc.engine.events import EVENT_TYPES

    seen = set()
    for name in recorded_run_names():
        for e in recorded_events(name):
            text = S.describe_event(e)
            assert text and text != e["kind"], e["kind"]
            seen.add(e["kind"])
    assert seen <= set(EVENT_TYPES)
    # kinds no recorded run holds yet: the engine's own event with its default fields
    for kind in set(EVENT_TYPES) - seen:
        e = EVENT_TYPES[kind](iteration=0, probes=0, probes_by_phase={}, reference_probes=0, wall=0.0).to_dict()
        text = S.describe_event(e)
        assert text and text != kind, kind


# ------------------------------------------------------------------ graph views
def _chain_with_undiscoverable_edge() -> SubgoalGraph:
    # c is AND over {a, b} and b needs a: b can never be on with a off, so a -> c is not discoverable.
    return SubgoalGraph.from_edges(["a", "b", "c"], [("a", "b"), ("a", "c"), ("b", "c")], "c", "and")


def test_edge_statuses_cover_the_four_cases():
    g = _chain_with_undiscoverable_edge()
    d = discoverable_parents(g)
    assert ("a", "c") not in d.edge_names()
    est = [("A", "a"), ("b", "c"), ("c", "a")]  # ("c","a") is wrong
    st = G.edge_statuses(est, g.edge_names(), d.edge_names())
    assert st[("A", "a")] == "correct"
    assert st[("b", "c")] == "correct"
    assert st[("c", "a")] == "extra"
    assert st[("a", "b")] == "missing"
    assert st[("a", "c")] == "undiscoverable"


def test_roles_are_exclusive_with_intervened_first():
    roles = G.node_roles(["x", "y", "z", "w"], ["x"], ["x", "y"], ["y", "z"])
    assert roles == {"x": "intervened", "y": "controllable", "z": "reachable", "w": "untouched"}


def test_graph_html_is_self_contained_and_shaped():
    g = iron_chain_graph()
    view = G.overlay_view(g, discoverable_parents(g), [("A", "wood")], ["wood"], ["stone"], [])
    html = G.graph_to_html(view)
    assert "cdn.jsdelivr" not in html and "<link" not in html and "node_modules" not in html
    assert "vis.DataSet" in html and '"physics": {"enabled": false}' in html.replace("False", "false")
    assert '"shape": "box"' in html  # the iron chain is all AND: boxes
    assert "stone pickaxe" in html
    # The key round-trips, so the HTML cache can take a plain string.
    assert G.view_from_key(view.key()).key() == view.key()


def test_served_graph_page_loads_vis_network_from_the_app_server_only(tmp_path):
    # In line, every page carries vis-network (hundreds of kB, compiled again in each pane); served,
    # the page is small and its only scripts and styles are the app server's own copies of pyvis's.
    import re

    g = iron_chain_graph()
    view = G.overlay_view(g, discoverable_parents(g), [("A", "wood")], ["wood"], ["stone"], [])
    url = G.served_assets(tmp_path)
    assert url == "/app/static/pyvis"
    for rel in G.SERVED_FILES:
        assert (tmp_path / "pyvis" / rel).stat().st_size > 1000
    served, inline = G.graph_to_html(view, url), G.graph_to_html(view)
    assert len(served) < 50_000 < len(inline)
    refs = re.findall(r'(?:src|href)="([^"]*)"', served)
    assert sorted(refs) == sorted(f"{url}/{rel}" for rel in G.SERVED_FILES)
    assert "vis.DataSet" in served and "stone pickaxe" in served
    # A folder that cannot be written: the pages stay self-contained.
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    assert G.served_assets(blocked) is None


def test_layout_handles_500_nodes_with_distinct_positions():
    g = semi_er_graph(500, 0.5, seed=1)
    view = G.overlay_view(g, discoverable_parents(g), [], [], [], [])
    pos = G.layered_positions(view)
    assert len(pos) == 501  # 500 subgoals + A
    assert len(set(pos.values())) == 501  # no two nodes drawn on top of each other
    html = G.graph_to_html(view)
    assert html.count('"x": ') >= 501


# ------------------------------------------------------------------ runs and zips
def _zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return buf.getvalue()


def test_run_zip_round_trip(tmp_path):
    run = R.load_shipped("tree-hybrid")
    back = R.load_run_zip(R.run_to_zip(run), "tree-hybrid.zip")
    assert back.events == run.events and back.events == recorded_events("tree-hybrid")
    assert R.true_graph_of(back).edge_names() == R.true_graph_of(run).edge_names()


@pytest.mark.parametrize("text, expected", [
    ("tree-hybrid", "tree-hybrid"),            # a shipped run name is kept as it is
    ("stone pickaxe", "stone-pickaxe"),        # a branch folder's choice: one dash per gap
    ("../../etc/passwd", "etc-passwd"),        # never a path, never a dot-file
    ("a / b : c", "a-b-c"),
    ("", "run"), ("...", "run"),               # never empty
    ("x" * 80, "x" * 60),                      # folder names stay short
])
def test_slug_is_one_safe_file_name(text, expected):
    # One slug for run zips, upload folders and branch folders (one function, never two copies that drift).
    assert R.slug(text) == expected


@pytest.mark.parametrize("files, message", [
    ({"../evil/events.jsonl": b"{}"}, "unsafe path"),
    ({"run/curve.csv": b"probes\n"}, "events.jsonl is missing"),
    ({"a/events.jsonl": b'{"kind": "Finished"}\n', "b/events.jsonl": b'{"kind": "Finished"}\n'}, "more than one"),
    ({"events.jsonl": b"\xff\xfe"}, "not UTF-8"),
])
def test_bad_run_zips_are_refused_with_a_reason(files, message):
    with pytest.raises(R.RunError, match=message):
        R.load_run_zip(_zip(files), "bad.zip")


def test_oversized_zip_is_refused_before_it_is_opened(monkeypatch):
    raw = _zip({"events.jsonl": b'{"kind": "Finished"}\n'})
    from app import run_uploads   # the module that reads the bound when a zip arrives

    monkeypatch.setattr(run_uploads, "MAX_ZIP_BYTES", len(raw) - 1)   # one byte over the bound
    with pytest.raises(R.RunError, match=rf"big.zip is too large \({len(raw):,} bytes; the limit is {len(raw) - 1:,}\)"):
        R.load_run_zip(raw, "big.zip")
    monkeypatch.setattr(run_uploads, "MAX_ZIP_BYTES", len(raw))        # at the bound: opened and read
    with pytest.raises(R.RunError, match="missing curve.csv"):
        R.load_run_zip(raw, "big.zip")


def test_not_a_zip_is_refused():
    with pytest.raises(R.RunError, match="not a zip"):
        R.load_run_zip(b"hello", "x.zip")


# ------------------------------------------------------------------ world uploads
def test_upload_of_a_valid_graph_gives_a_graph_spec(tmp_path):
    g = iron_chain_graph()
    spec, kind, desc = ES.validate_upload("mine.json", json.dumps(g.to_dict()).encode(), str(tmp_path))
    assert kind == "graph" and spec.startswith("graph:") and "8 subgoals" in desc


@pytest.mark.parametrize("name, raw, message", [
    ("g.json", b"{not json", "not valid JSON"),
    ("g.json", json.dumps({"nodes": [{"id": "A"}, {"id": "x"}, {"id": "y"}],
                           "edges": [{"source": "x", "target": "y"}, {"source": "y", "target": "x"}],
                           "graph": {"goal": "y"}}).encode(), "cycle"),
    ("g.txt", b"{}", "use a .json"),
    ("book.json", json.dumps({"format": "hrc-recipe-book", "recipes": "nope"}).encode(), "missing required key"),
])
def test_bad_world_uploads_give_the_loaders_message(tmp_path, name, raw, message):
    with pytest.raises(ES.UploadError, match=message):
        ES.validate_upload(name, raw, str(tmp_path))


def test_env_specs_follow_the_contract_grammar():
    assert ES.env_spec("Synthetic tree", tree_b=2, tree_d=3, noise=0.1, seed=4) == "tree:b=2,d=3,noise=0.1,seed=4"
    assert ES.env_spec("Synthetic semi-ER", er_n=20, er_c=0.5, noise=0.0, seed=0) == \
        "semi-er:n=20,c=0.5,noise=0,seed=0"
    with pytest.raises(ES.UploadError):
        ES.env_spec("Uploaded file")


# ------------------------------------------------------------------ the worker
class _FakeEngine:
    """Replays a recorded run's events; each step can be slowed down by an Event gate."""

    def __init__(self, gate: threading.Event | None = None):
        self._events = recorded_events("tree-random")
        self._k = 0
        self.gate = gate
        self.events = []

    @property
    def finished(self) -> bool:
        return self._k >= len(self._events)

    def step(self):
        if self.gate is not None:
            self.gate.wait(5)
        ev = self._events[self._k]
        self._k += 1
        return ev


def test_worker_runs_to_the_end_and_refuses_duplicates():
    gate = threading.Event()
    live = LiveRun({"budget": 100_000}, engine=_FakeEngine(gate))
    assert live.start_worker()
    assert not live.start_worker()  # a second click must not start a second worker
    assert live.step() is None       # nor may the page step the engine under the worker
    gate.set()
    live.join(10)
    assert not live.running
    assert live.events == recorded_events("tree-random")
    assert live.finished and live.progress.read()["error"] is None


def test_worker_stops_when_asked():
    gate = threading.Event()
    live = LiveRun({"budget": 100_000}, engine=_FakeEngine(gate))
    live.start_worker()
    live.stop()
    gate.set()
    live.join(10)
    # It finishes the step in flight, then stops: far fewer events than the whole run.
    assert len(live.events) <= 1 and live.progress.read()["stopped"]


def test_rule_colours_match_the_engines():
    # The app keeps a copy so its cold path needs no torch; the copy must equal the source of truth.
    from app.views import colors
    from hrc.engine import compare

    assert colors.ENGINE_RULE_COLORS == compare.RULE_COLORS
    assert tuple(colors._EXTRA_PALETTE) == tuple(compare.FALLBACK_COLORS)
    assert colors.rule_color("someone-new") == compare.color_for("someone-new")


def test_chosen_subgoal_joins_the_intervention_set_at_once():
    events = recorded_events("tree-hybrid")
    k = next(i for i, e in enumerate(events) if e["kind"] == "InterventionChosen")
    snap = S.build_snapshot(events, k)
    # Algorithm 1 adds x to IS when it is chosen, before sampling with it; CS loses it.
    assert snap.intervened == [events[k]["chosen"]]
    assert events[k]["chosen"] not in snap.controllable


def test_sidebar_rules_are_the_ranking_packages():
    import hrc.ranking

    assert set(ES.rule_names()) == set(hrc.ranking.RULES) and len(ES.rule_names()) == len(hrc.ranking.RULES)


def test_replay_frame_counts_the_replay_step_not_the_world_behind_it():
    import numpy as np

    from app.views import world as W
    from hrc.envs import make_batched
    from hrc.envs.render import render_replay_frame

    w = make_batched("minecraft", 1, seed=3)
    layout = w.describe_layout(0)
    step = {"agent": [int(v) for v in w.agent_pos[0]], "items": [], "action": 0}
    frame = W.frame_from_replay(layout, step, 7)
    np.testing.assert_array_equal(frame, render_replay_frame(layout, step["agent"], [], 7))
    # Same state, another step: only the counter differs, so the frames must differ.
    assert not np.array_equal(frame, W.frame_from_replay(layout, step, 8))
    # A layout the renderer cannot draw (no item names) gives None: the page draws the SVG instead.
    broken = {k: v for k, v in layout.items() if k != "item_names"}
    assert W.frame_from_replay(broken, step, 7) is None


def test_recovery_lines_say_why_they_sampled():
    from app.views.snapshot import describe_event
    base = {"kind": "RecoveryStarted", "trajectories": 128}
    stuck = describe_event({**base, "subgoals": ["bread"], "held": ["grain", "salt"]})
    assert stuck.startswith("recovery: {bread} kept failing")
    blind = describe_event({**base, "subgoals": [], "held": ["grain", "salt"]})
    assert blind.startswith("nothing reachable") and "grain" in blind and "{}" not in blind
    pre = describe_event({**base, "purpose": "pregoal", "subgoals": [], "held": ["ore"]})
    assert "the goal has not appeared in the data yet" in pre and "random half of CS" in pre
