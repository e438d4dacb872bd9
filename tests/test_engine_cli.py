"""`hrc run` writes a complete run directory; `--resume` continues it; an existing run is not overwritten."""

import argparse
import pytest

from hrc.engine.cli import register
from hrc.engine.runs import RunError, load_run

SMALL = ["--env", "tree:b=2,d=3", "--discovery", "oracle", "--rule", "hybrid", "--seed", "1", "--quiet",
         "--set", "num_envs=16", "--set", "samples_per_iteration=16", "--set", "delta=10",
         "--set", "attempts_per_iteration=200", "--set", "train_chunk_attempts=100", "--set", "eval_episodes=16",
         "--set", "ranking.rollouts=32", "--set", "policy.replay_capacity=20000"]


def hrc_run(argv):
    p = argparse.ArgumentParser()
    register(p.add_subparsers(dest="command"))
    args = p.parse_args(["run", *argv])
    return args.func(args)


def test_run_writes_a_run_directory_and_resumes(tmp_path):
    out = tmp_path / "run"
    assert hrc_run([*SMALL, "--budget", "60000", "--out", str(out), "--max-probes", "700"]) == 0
    paused = load_run(out, allow_partial=True)
    assert not paused.summary["finished"]
    assert (out / "checkpoint" / "state.json").is_file()
    assert hrc_run(["--resume", str(out), "--quiet"]) == 0
    run = load_run(out)
    # oracle discovery on a 7-node tree reaches the goal in about 2k probes, far inside the
    # 60k budget: the run must end because the goal became controllable, not on the budget
    assert run.summary["finished"] and run.summary["finish_reason"] == "goal controllable"
    assert run.summary["total_probes"] < 60000
    assert run.summary["final_success"] >= run.summary["threshold"]
    trained = [e for e in run.events if e["kind"] == "SubgoalsTrained"]
    assert run.summary["goal"] in trained[-1]["controllable"]
    kinds = [e["kind"] for e in run.events]
    assert kinds.count("Finished") == 1 and kinds[-1] == "Finished"
    # the curve has one row per evaluation, its x-axis (training probes) never decreases
    assert len(run.curve) == kinds.count("Evaluated")
    assert run.curve["training_probes"].is_monotonic_increasing
    for key in ("probes_to_success", "training_probes_to_success", "final_success", "wall_seconds",
                "subgoals_trained", "shd_true", "shd_discoverable", "config", "reference_probes"):
        assert key in run.summary
    # identical to a run that was never paused (same seed): resume is exact
    out2 = tmp_path / "whole"
    assert hrc_run([*SMALL, "--budget", "60000", "--out", str(out2)]) == 0
    strip = lambda evs: [{k: v for k, v in e.items() if k not in ("wall", "fit_seconds")} for e in evs]
    assert strip(load_run(out2).events) == strip(run.events)


def test_existing_run_is_not_overwritten(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "events.jsonl").write_text('{"kind": "x"}\n')
    with pytest.raises(RunError, match="already holds a run"):
        hrc_run([*SMALL, "--budget", "1000", "--out", str(out)])
    assert (out / "events.jsonl").read_text() == '{"kind": "x"}\n'
