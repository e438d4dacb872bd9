"""Uploads never name server paths, cost no server CPU, leave no temp folders, and fail in one line;
a new upload clears the stale error, its toast names the user's file, and session folders are bounded."""

from __future__ import annotations

import gc
import io
import json
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

from app import runs as R
from tests.app_helpers import page_then

EVENTS = '{"kind": "Evaluated", "iteration": 0, "probes": 10, "training_probes": 10, "success": 0.0}\n'
CURVE = "probes,training_probes,success\n10,10,0.0\n"


def config(env: str) -> dict:
    """A run's recorded configuration as this engine writes it (every setting), for world ``env``."""
    from hrc.engine.config import HRCConfig
    return {**json.loads(HRCConfig().to_json()), "env": env}


def run_zip(env: str, extra: dict[str, bytes] | None = None, summary: dict | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("run/events.jsonl", EVENTS)
        zf.writestr("run/curve.csv", CURVE)
        zf.writestr("run/summary.json", json.dumps(summary if summary is not None else {"config": config(env)}))
        for name, raw in (extra or {}).items():
            zf.writestr(f"run/{name}", raw)
    return buf.getvalue()


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """A temp dir of this test's own: other processes on the machine make hrc-* folders too."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ----------------------------------------------------------------------------------------- server paths
@pytest.mark.parametrize("path", [str(REPO / "hrc" / "data" / "mining.json"), "/no/such/book.json"])
def test_an_uploaded_run_cannot_make_the_server_read_a_path(private_tmp, path):
    # the server never opens the path (loading an existing book, or saying a missing one is missing,
    # would be an oracle for which files exist)
    with pytest.raises(R.RunError) as info:
        R.load_run_zip(run_zip(f"recipes:{path}"), "evil.zip")
    msg = str(info.value)
    assert "cannot name files on the server" in msg
    assert str(Path(path).parent) not in msg  # the same answer whether or not the path exists
    assert leftovers(private_tmp) == []


def test_an_uploaded_run_brings_its_own_world_file(private_tmp):
    from tests.run_fixtures import iron_chain_graph

    graph = iron_chain_graph()
    raw = run_zip("graph:/home/someone/worlds/mine.json,noise=0.1",
                  extra={"mine.json": json.dumps(graph.to_dict()).encode()})
    run = R.load_run_zip(raw, "mine.zip")
    true = R.true_graph_of(run)
    assert tuple(true.names) == tuple(graph.names) and sorted(true.edges) == sorted(graph.edges)
    assert leftovers(private_tmp) == []  # read into memory, its temp folder removed


@pytest.mark.parametrize("env", ["semi-er:n=20000,c=0.5", "tree:b=1000000000,d=1000000000", "tree:b=1,d=600"])
def test_large_synthetic_specs_in_uploads_are_refused_at_once(private_tmp, monkeypatch, env):
    import hrc.envs.specs
    import hrc.graphs

    built = []

    def builder(name):
        def build(*args, **kw):
            built.append(name)
            raise AssertionError(f"{name} called for an upload over the bound")
        return build

    # refused unbuilt: building semi-er:n=20000 costs ~9 s of server CPU
    for module in (hrc.graphs, hrc.envs.specs):
        for name in ("semi_er_graph", "tree_graph"):
            monkeypatch.setattr(module, name, builder(name))
    monkeypatch.setattr(hrc.envs.specs, "ground_truth_graph", builder("ground_truth_graph"))
    with pytest.raises(R.RunError, match=f"more than {R.MAX_UPLOAD_SUBGOALS} subgoals"):
        R.load_run_zip(run_zip(env), "big.zip")
    assert built == []


def test_a_stored_graph_over_the_limit_is_refused(private_tmp):
    nodes = [{"id": "A"}] + [{"id": f"x{i}"} for i in range(R.MAX_UPLOAD_SUBGOALS + 1)]
    edges = [{"source": "A", "target": f"x{i}"} for i in range(R.MAX_UPLOAD_SUBGOALS + 1)]
    summary = {"config": config("minicraft"), "true_graph": {"nodes": nodes, "edges": edges, "graph": {"goal": "x0"}}}
    run = R.load_run_zip(run_zip("", summary=summary), "stored.zip")
    with pytest.raises(R.RunError, match="at most 500 subgoals"):
        R.true_graph_of(run)


def test_small_synthetic_and_builtin_worlds_still_rebuild(private_tmp):
    assert R.true_graph_of(R.load_run_zip(run_zip("tree:b=2,d=3"), "t.zip")).n == 7
    assert R.true_graph_of(R.load_run_zip(run_zip("minicraft"), "m.zip")).goal_name == "gold ore"


# ----------------------------------------------------------------------------------------- temp folders
def test_failed_and_successful_uploads_leave_no_temp_folder(private_tmp):
    not_utf8 = io.BytesIO()
    with zipfile.ZipFile(not_utf8, "w") as zf:
        zf.writestr("run/events.jsonl", b'{"kind": "\xff"}\n')
    with pytest.raises(R.RunError, match="not UTF-8"):
        R.load_run_zip(not_utf8.getvalue(), "bad.zip")
    damaged = run_zip("tree:b=2,d=3").replace(b"Evaluated", b"Evaluat\xff")  # its stored lengths no longer fit
    with pytest.raises(R.RunError, match="damaged"):
        R.load_run_zip(damaged, "damaged.zip")
    R.load_run_zip(run_zip("tree:b=2,d=3"), "good.zip")
    assert leftovers(private_tmp) == []


def test_error_messages_name_the_users_file_not_the_servers_temp_path(private_tmp):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("run/events.jsonl", "{not json\n")
    with pytest.raises(R.RunError) as info:
        R.load_run_zip(buf.getvalue(), "mine.zip")
    msg = str(info.value)
    assert msg.startswith("mine.zip") and "hrc-upload-" not in msg and str(private_tmp) not in msg


def test_session_folder_is_made_on_use_and_removed_with_the_session(private_tmp):
    state: dict = {}
    assert leftovers(private_tmp) == []  # a session that uploads nothing makes no folder
    folder = R.session_temp(state).sub("worlds")
    (folder / "w.json").write_text("{}")
    assert R.session_temp(state).path == folder.parent  # one per session
    state.clear()  # Streamlit drops the session's state when the session ends
    gc.collect()
    assert leftovers(private_tmp) == []


def test_session_folders_are_bounded(private_tmp):
    for _ in range(R.MAX_SESSION_FOLDERS + 10):  # sessions of a server that was killed: never cleaned up
        Path(tempfile.mkdtemp(prefix=R.SESSION_PREFIX))
    keep = R.SessionTemp()  # noqa: F841 - the next session prunes them
    assert len([p for p in private_tmp.iterdir() if p.name.startswith(R.SESSION_PREFIX)]) == R.MAX_SESSION_FOLDERS


# ----------------------------------------------------------------------------------------- the one-line boundary
def test_upload_error_is_one_line_with_the_label_once():
    assert R.upload_error("a.zip", ValueError("a.zip: bad\nmore")) == "a.zip: bad"
    assert R.upload_error("a.zip", RecursionError()) == "a.zip: the file is nested too deeply to read"
    msg = R.upload_error("a.zip", ZeroDivisionError("x"))
    assert msg == "a.zip: unexpected error (ZeroDivisionError); the server log has the details"
    tmp = Path(tempfile.gettempdir()) / "hrc-upload-x" / "run"
    assert str(tmp) not in R.upload_error("a.zip", ValueError(f"'{tmp}/events.jsonl' line 1: bad"), tmp)


def test_zipped_run_folder_leaves_the_lock_file_out(tmp_path):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "events.jsonl").write_text(EVENTS)
    (tmp_path / "r" / ".lock").write_text("123\n")
    names = zipfile.ZipFile(io.BytesIO(R.zip_directory(tmp_path / "r"))).namelist()
    assert names == ["r/events.jsonl"]


# ----------------------------------------------------------------------------------------- the Explore page
@pytest.mark.slow  # builds a live engine (imports torch): ~2 s warm, ~30 s cold on a loaded machine
def test_a_new_upload_clears_the_old_error_and_the_toast_names_the_users_file():
    from tests.run_fixtures import iron_chain_graph

    good = json.dumps(iron_chain_graph().to_dict()).encode()
    at = page_then("explore", f"""
page.handle_run_upload("broken.zip", b"not a zip")
st.session_state.first_error = st.session_state[page.K_ERROR]
page.handle_world_upload("my world.json", {good!r})
""")                                        # the two uploads, one after the other
    assert not at.exception
    assert "broken.zip" in at.session_state["first_error"]
    errors = " ".join(e.value for e in at.error)
    assert "broken.zip" not in errors  # the rejected upload's message went with the new upload
    at.button(key="btn_step").click().run()  # Step: a live run in the uploaded world
    assert not at.exception
    toasts = " ".join(t.value for t in at.toast)
    assert "my_world.json" in toasts or "my world.json" in toasts
    assert "hrc-session-" not in toasts and tempfile.gettempdir() not in toasts
