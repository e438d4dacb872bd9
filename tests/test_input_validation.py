"""One validation for every entry point: each defect found by trying bad
inputs as a user would gets a test here. Commands are called in-process through ``hrc.cli.main``
(the one error boundary): bad input is exit code 2 with one line naming the setting, never exit 1
("unexpected error") and never exit 0 for a value another command refuses.
"""

from __future__ import annotations

import io
import json
import os
import threading
import zipfile
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

import hrc.limits as limits
from hrc.cli import main


def cli(argv: list[str]) -> tuple[int, str]:
    """Exit code and stderr of one in-process ``hrc`` call (argparse's exits included)."""
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as e:
            rc = e.code
    return int(rc or 0), err.getvalue().strip()


def refused(argv: list[str], *words: str) -> str:
    rc, err = cli(argv)
    assert rc == 2, f"exit {rc} for {argv}: {err}"
    assert "unexpected error" not in err and "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, err
    return err


# ------------------------------------------------------------------ hrc graph refuses what hrc run refuses
BAD_SPECS = {
    "tree:b=2,d=2,noise=nan": "noise must be a probability",
    "tree:b=2,d=2,noise=inf": "noise must be a probability",
    "tree:b=2,d=2,noise=-1": "noise must be a probability",
    "tree:b=2,d=2,false=2": "false_rate must be a probability",
    "tree:b=2,d=2,hidden=1.5": "a fraction must lie in [0, 1]",
    "tree:b=2,d=2,hidden=nan": "a fraction must lie in [0, 1]",
    "tree:b=2,d=2,hidden=x2": "the final goal 'x2' cannot be hidden",
    "tree:b=2,d=2,hidden_seed=-1": "hidden_seed must be a non-negative integer",
    "minicraft:layout=../../etc": "layout must be one of full, task, reference",
}


@pytest.mark.parametrize("spec", sorted(BAD_SPECS))
def test_graph_and_run_refuse_the_same_spec_with_the_same_message(spec, tmp_path):
    # the same words from both commands: one check, before anything is built or written
    g = refused(["graph", "--env", spec, "--out", tmp_path / "g.json"], BAD_SPECS[spec])
    r = refused(["run", "--env", spec, "--out", tmp_path / "run", "--budget", 10, "--quiet"], BAD_SPECS[spec])
    assert g.split("error: ", 1)[1] == r.split("error: ", 1)[1]
    assert not (tmp_path / "g.json").exists() and not (tmp_path / "run").exists()


def test_graph_writes_the_marginalised_truth_of_a_spec_that_hides(tmp_path):
    # a valid hidden= in the spec is honoured, not silently dropped: the file is what a run would see
    rc, err = cli(["graph", "--env", "tree:b=2,d=2,hidden=x1", "--out", tmp_path / "g.json"])
    assert rc == 0, err
    names = [n["id"] for n in json.loads((tmp_path / "g.json").read_text())["nodes"]]
    assert "x1" not in names and "x2" in names


# ------------------------------------------------------------------ --set
def test_set_policy_object_is_applied_and_checked(tmp_path):
    # once silently dropped: the object's settings join the policy's and go through its checks
    refused(["run", "--env", "tree:b=2,d=2", "--out", tmp_path / "r", "--set", 'policy={"lr": -1}'],
            "policy.lr must be positive")
    from hrc.engine.cli import build_config
    import argparse
    args = argparse.Namespace(config=None, env="tree:b=2,d=2", goal=None, layout=None, rule=None, discovery=None,
                              seed=None, budget=None, hidden=None, set=['policy={"lr": 0.0005}'])
    assert build_config(args).policy.lr == 0.0005


def test_set_env_options_with_an_engine_keyword_is_bad_input(tmp_path):
    # "rng" is the engine's own keyword to the world factory; as an option it is bad input (exit 2),
    # never a TypeError (exit 1)
    refused(["run", "--env", "tree:b=2,d=2", "--out", tmp_path / "r", "--set", 'env_options={"rng": 5}'],
            "unknown option 'rng'")


def test_set_learning_rate_past_its_bound_is_refused(tmp_path):
    refused(["run", "--env", "tree:b=2,d=2", "--out", tmp_path / "r", "--set", "policy.lr=1e308"],
            "policy.lr", f"the limit is {limits.MAX_LEARNING_RATE}")


def test_set_value_nested_past_the_json_bound_is_refused(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    refused(["run", "--env", "tree:b=2,d=2", "--out", tmp_path / "r", "--set", f"env_options={deep}"],
            f"nested more than {limits.MAX_JSON_DEPTH} levels")


def test_ranking_max_enumerate_has_one_bound():
    # the engine's config and the hybrid rule read the same constant: a value the config accepts ranks
    from hrc.engine.config import HRCConfig, RankingConfig
    from hrc.ranking.rules import RankOptions

    top = limits.MAX_RANK_ENUMERATE
    HRCConfig(ranking=RankingConfig(max_enumerate=top)).validate()
    RankOptions(max_enumerate=top)
    with pytest.raises(ValueError, match=f"ranking.max_enumerate is {top + 2}; the limit is {top}"):
        HRCConfig(ranking=RankingConfig(max_enumerate=top + 2)).validate()
    import hrc.ranking.rules as rules
    assert not any(hasattr(rules, n) for n in ("MAX_ENUMERATE_LIMIT", "MAX_ROLLOUTS", "MAX_HORIZON"))


# ------------------------------------------------------------------ resumes
@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "r"
    rc, err = cli(["run", "--env", "tree:b=2,d=2", "--out", out, "--budget", 400, "--max-probes", 200, "--quiet"])
    assert rc in (0, 2) and (out / "checkpoint" / "state.json").is_file(), err
    return out


def test_resume_refuses_hidden(small_run):
    # --hidden would change the world the checkpoint was trained on: refused, not ignored
    refused(["run", "--resume", small_run, "--hidden", "0.5"], "--hidden cannot be combined with --resume")


def test_resume_with_a_deeply_nested_unfinished_checkpoint_is_bad_input(small_run, tmp_path):
    import shutil
    run = tmp_path / "r"
    shutil.copytree(small_run, run)
    shutil.rmtree(run / "checkpoint")
    (run / "checkpoint.tmp").mkdir()
    for f in ("torch.pt", "arrays.npz", "events.jsonl"):
        shutil.copyfile(small_run / "checkpoint" / f, run / "checkpoint.tmp" / f)
    (run / "checkpoint.tmp" / "state.json").write_text("[" * 100_000 + "]" * 100_000)
    refused(["run", "--resume", run, "--quiet"])


# ------------------------------------------------------------------ sweeps
@pytest.mark.parametrize("seeds", ["0-99999999999", "0-999999"])
def test_sweep_seed_range_past_the_bound_is_refused_at_once(tmp_path, seeds):
    import tracemalloc

    argv = ["sweep", "--world", "tree:b=2,d=2", "--seeds", seeds, "--out", tmp_path / "s"]
    refused(argv)   # the first call imports the command's modules: their memory is not the refusal's
    tracemalloc.start()
    try:
        refused(argv, f"the limit is {limits.MAX_SWEEP_RUNS:,} runs")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # counted, never expanded: the refusal holds less than the list of the largest allowed seed range would
    assert peak < 8 * limits.MAX_SWEEP_RUNS, peak
    assert not (tmp_path / "s").exists()


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeps") / "s"
    argv = ["sweep", "--world", "tree:b=2,d=2", "--rules", "random", "--seeds", "0", "--budget", 300,
            "--out", out, "--quiet"]
    rc, err = cli(argv)
    assert rc == 0, err
    return out, argv


EDITS = {
    "spec a list": lambda d: {**d, "spec": [1, 2]},
    "seeds strings": lambda d: {**d, "spec": {**d["spec"], "seeds": ["a"]}},
    "worlds a number": lambda d: {**d, "spec": {**d["spec"], "worlds": 5}},
    "deep": lambda d: json.loads("[" * 60 + "]" * 60) and "[" * 100_000 + "]" * 100_000,
}


@pytest.mark.parametrize("edit", sorted(EDITS))
def test_sweep_json_edited_between_resumes_is_bad_input(small_sweep, tmp_path, edit):
    import shutil
    src, argv = small_sweep
    out = tmp_path / "s"
    shutil.copytree(src, out)
    data = EDITS[edit](json.loads((out / "sweep.json").read_text()))
    (out / "sweep.json").write_text(data if isinstance(data, str) else json.dumps(data))
    refused([a if a != src else out for a in argv], "sweep")


SUMMARY_EDITS = {
    "config a list": lambda s: {**s, "config": [1]},
    "deep": lambda s: "[" * 100_000 + "]" * 100_000,
    "intervention_order a number": lambda s: {**s, "intervention_order": 7},
    "seed a string": lambda s: {**s, "config": {**s["config"], "seed": "abc"}},
}


@pytest.mark.parametrize("edit", sorted(SUMMARY_EDITS))
def test_sweep_on_a_run_summary_edited_between_resumes_is_not_a_defect(small_sweep, tmp_path, edit):
    import shutil
    src, argv = small_sweep
    out = tmp_path / "s"
    shutil.copytree(src, out)
    summary = next(out.glob("runs/*/*/seed0/summary.json"))
    data = SUMMARY_EDITS[edit](json.loads(summary.read_text()))
    summary.write_text(data if isinstance(data, str) else json.dumps(data))
    rc, err = cli([a if a != src else out for a in argv])
    # an unreadable summary is a run to redo (exit 0) or a refusal (exit 2): never a traceback
    assert rc in (0, 2) and "unexpected error" not in err, err


class SilentRay:
    """Ray as seen from a driver whose cluster never answers: ``init`` blocks until released (or
    ``wait`` seconds pass), and nothing may be submitted."""

    def __init__(self, wait: float = 30.0):
        self.wait, self.inits, self.released = wait, [], threading.Event()

    def is_initialized(self) -> bool:
        return False

    def init(self, **kw):
        self.inits.append(kw)
        self.released.wait(self.wait)

    def remote(self, **kw):
        raise AssertionError("a task was submitted to a cluster that never answered")

    def shutdown(self):
        pass


def test_sweep_ray_address_that_does_not_answer_fails_fast(tmp_path, monkeypatch):
    import hrc.parallel as parallel

    ray = SilentRay()
    monkeypatch.setattr(parallel, "import_ray", lambda: ray)
    refused(["sweep", "--world", "tree:b=2,d=2", "--rules", "random", "--seeds", "0", "--budget", 300,
             "--out", tmp_path / "s", "--ray", "no-such-host:1", "--quiet"], "cannot connect to the Ray cluster")
    assert ray.inits == []   # an unknown host is refused before Ray is asked (Ray itself retries for minutes)
    # an address that accepts TCP but never answers Ray's protocol: given up after RAY_CONNECT_TIMEOUT_S
    import socket
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    monkeypatch.setattr(parallel, "RAY_CONNECT_TIMEOUT_S", 1.0)
    try:
        with pytest.raises(ValueError, match="no answer within 1 s"):
            parallel.run_tasks(abs, [1], lambda result, done: None, ray=f"127.0.0.1:{port}")
        # the sweep gave up while Ray's init was still waiting: the bound ended the wait, not Ray
        assert len(ray.inits) == 1 and not ray.released.is_set()
    finally:
        ray.released.set()
        server.close()


# ------------------------------------------------------------------ bounded memory
def test_a_world_past_the_run_subgoal_bound_is_refused_before_allocation(tmp_path):
    from hrc.graphs import save_graph, semi_er_graph
    path = tmp_path / "big.json"
    save_graph(semi_er_graph(limits.MAX_RUN_SUBGOALS + 10, 0.001, seed=0), path)  # sparse: quick to write and read
    refused(["run", "--env", f"graph:{path}", "--out", tmp_path / "r", "--budget", 10, "--quiet"],
            f"the limit is {limits.MAX_RUN_SUBGOALS:,}")
    with pytest.raises(ValueError, match="replay buffers of this run would take"):
        limits.check_replay_memory(1_500, 1_500, limits.MAX_REPLAY_CAPACITY, limits.MAX_REPLAY_CAPACITY)


def test_app_world_upload_holds_the_500_subgoal_bound():
    from app.screens.explore_settings import UploadError, validate_upload
    from hrc.graphs import tree_graph
    raw = json.dumps(tree_graph(3, 7).to_dict()).encode()   # 1,093 subgoals
    with pytest.raises(UploadError, match=f"limited to {limits.MAX_UPLOAD_SUBGOALS} subgoals"):
        validate_upload("big.json", raw)


def test_npz_member_without_npy_suffix_gets_the_header_check(tmp_path):
    from numpy.lib import format as npformat
    buf = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
    npformat.write_array_header_1_0(buf, header)
    path = tmp_path / "t.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("X_t", buf.getvalue() + b"\0" * 64)
    with pytest.raises(ValueError, match="claims shape"):
        limits.check_npz(path, "t.npz")
    from hrc.discovery.data import load_npz
    with pytest.raises(ValueError):
        load_npz(path)
