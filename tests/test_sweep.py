"""``hrc sweep``: run directories and table, resume (skip / continue), pool vs Ray, bad input."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from hrc import cli
from hrc.engine.runs import load_run
from hrc.sweep import SweepSpec, choice_statistics, plan_runs, read_sweep, run_sweep, world_slug
from hrc.sweep.runner import SPEC_FILE

# Tree b=2, d=2: x0 -> {x1, x2}, goal x2. Every rule reaches it in ~14 k training probes
# (under a second of engine time), so a budget of 30 k finishes with the goal controllable.
WORLD = "tree:b=2,d=2"
BUDGET = 30_000
SETTINGS = ("num_envs=16",)
TIMING = ["wall_seconds", "cpu_seconds"]   # the only columns allowed to differ between equal runs


def spec(**kw) -> SweepSpec:
    base = dict(worlds=(WORLD,), rules=("hybrid", "random"), seeds=(0, 1), budget=BUDGET,
                settings=SETTINGS)
    return SweepSpec(**{**base, **kw})


def numbers(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=TIMING + ["run_dir"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_local")
    return out, run_sweep(spec(), out)


def test_table_rows_match_their_run_directories(in_process):
    out, table = in_process
    assert len(table) == 4 and list(table["rule"]) == ["hybrid", "hybrid", "random", "random"]
    assert set(read_sweep(out)["run"]) == set(table["run"])
    for _, row in table.iterrows():
        run = load_run(row["run_dir"])           # a standard run directory, as hrc run writes
        s = run.summary
        assert s["rule"] == row["rule"] and s["seed"] == row["seed"] and s["env"] == WORLD
        assert s["config"]["budget"] == BUDGET and s["config"]["num_envs"] == 16
        assert row["finish_reason"] == s["finish_reason"] == "goal controllable"
        # Probes to success are the training probes of the first evaluation ≥ 0.5.
        first = run.curve[run.curve["success"] >= 0.5].iloc[0]
        assert row["reached"] and row["probes_to_success"] == first["training_probes"]
        chosen = [e for e in run.events if e["kind"] == "InterventionChosen"]
        assert row["choices"] == len(chosen) >= 1
        single = sum(len(e["candidates"]) == 1 for e in chosen) / len(chosen)
        assert row["single_candidate_fraction"] == pytest.approx(single)
        # The goal x2's only ancestor is x0; an intervention on its sibling x1 is off-ancestry.
        assert row["off_ancestry"] == sum(x == "x1" for x in s["intervention_order"])
    # The random rule computes no ECE: its fraction is empty, not 0.
    assert table.loc[table["rule"] == "random", "nonzero_ece_fraction"].isna().all()
    assert table.loc[table["rule"] == "hybrid", "nonzero_ece_fraction"].notna().all()
    csv = (out / "table.csv").read_text().splitlines()
    assert csv[0].startswith("world,rule,discovery,seed,probes_to_success") and len(csv) == 5


def test_choice_statistics_by_hand():
    events = [{"kind": "InterventionChosen", "candidates": [{"ece": 0.0}, {"ece": 0.25}]},
              {"kind": "InterventionChosen", "candidates": [{"ece": 0.0}]},
              {"kind": "Evaluated"},
              {"kind": "InterventionChosen", "candidates": [{"ece": None}, {"ece": 0.0}]},
              {"kind": "InterventionChosen", "ece_defined": False, "candidates": [{"ece": 0.0}, {"ece": 0.0}]}]
    st = choice_statistics(events)
    # 1 of 4 choices had a non-zero ECE; 1 of 4 had a single candidate; the last was made before
    # the goal was in D, so of the 3 made once it was, 1 had a non-zero ECE.
    assert st == {"choices": 4, "nonzero_ece_fraction": pytest.approx(1 / 4),
                  "goal_seen_choices": 3, "nonzero_ece_fraction_goal_seen": pytest.approx(1 / 3),
                  "ancestor_choices": None, "nonzero_ece_fraction_ancestor": None,
                  "single_candidate_fraction": pytest.approx(1 / 4)}
    assert choice_statistics([])["nonzero_ece_fraction"] is None


def test_choice_statistics_over_choices_with_a_candidate_on_the_goals_ancestry():
    events = [{"kind": "InterventionChosen", "candidates": [{"subgoal": "ore", "ece": 0.5}, {"subgoal": "reed", "ece": 0.0}]},
              {"kind": "InterventionChosen", "candidates": [{"subgoal": "reed", "ece": 0.0}]},     # none on the way
              {"kind": "InterventionChosen", "candidates": [{"subgoal": "coal", "ece": 0.0}, {"subgoal": "bone", "ece": 0.0}]},
              {"kind": "InterventionChosen", "ece_defined": False,
               "candidates": [{"subgoal": "ore", "ece": 0.0}]}]                                    # goal not in D yet
    st = choice_statistics(events, ancestors={"ore", "coal"})
    # of the 3 goal-seen choices, 2 had an ancestor among the candidates and 1 of those a non-zero ECE;
    # the choice among distractors alone has a true ECE of 0 and is not counted there
    assert st["goal_seen_choices"] == 3 and st["ancestor_choices"] == 2
    assert st["nonzero_ece_fraction_ancestor"] == pytest.approx(1 / 2)
    assert choice_statistics(events[1:2], ancestors={"ore"})["nonzero_ece_fraction_ancestor"] is None


def test_resume_skips_finished_and_continues_unfinished(tmp_path, in_process, monkeypatch):
    from hrc.engine.engine import HRCEngine
    from hrc.engine.recording import record_run

    _, reference = in_process
    # Part one: only seed 0 (finished runs). Then an interrupted seed 1: paused after its
    # first iterations with a checkpoint, as a killed sweep leaves it.
    run_sweep(spec(seeds=(0,)), tmp_path)
    partial = [t for t in plan_runs(spec(), tmp_path) if t.seed == 1]
    for t in partial:
        from hrc.engine.config import HRCConfig
        engine = HRCEngine(HRCConfig.from_dict(t.config))
        (tmp_path / t.directory).mkdir(parents=True, exist_ok=True)
        record_run(engine, t.directory, resume=True, progress=False, max_probes=8_000)
        assert not engine.finished
    seed0 = [t for t in plan_runs(spec(), tmp_path) if t.seed == 0]
    stamps = {t.directory: (tmp_path / t.directory / "events.jsonl").stat().st_mtime_ns for t in seed0}

    created, loaded = [], []
    real_init, real_load = HRCEngine.__init__, HRCEngine.load.__func__

    def counting_init(self, config):
        created.append(config.seed)
        real_init(self, config)

    def counting_load(cls, directory):
        loaded.append(str(directory))
        return real_load(cls, directory)

    monkeypatch.setattr(HRCEngine, "__init__", counting_init)
    monkeypatch.setattr(HRCEngine, "load", classmethod(counting_load))
    table = run_sweep(spec(), tmp_path)
    # Finished runs were neither rebuilt nor rewritten; the paused ones were resumed from
    # their checkpoints (each engine built is one loaded from a seed-1 checkpoint).
    assert len(loaded) == 2 and all("seed1" in d for d in loaded) and created == [1, 1]
    for t in seed0:
        assert (tmp_path / t.directory / "events.jsonl").stat().st_mtime_ns == stamps[t.directory]
    # Resumed runs end exactly where uninterrupted ones do.
    pd.testing.assert_frame_equal(numbers(table), numbers(reference))
    # A third call has nothing left to do.
    created.clear(), loaded.clear()
    run_sweep(spec(), tmp_path)
    assert created == [] and loaded == []


@pytest.mark.slow
@pytest.mark.xdist_group("ray")   # one local Ray instance at a time under pytest-xdist
def test_process_pool_and_ray_give_the_in_process_table(tmp_path, in_process):
    ray = pytest.importorskip("ray")
    _, reference = in_process
    one = spec(rules=("hybrid",))
    pooled = run_sweep(one, tmp_path / "pool", workers=2)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_sweep(one, tmp_path / "ray", ray="auto")
        assert ray.is_initialized()          # an instance the caller started is left running
    finally:
        ray.shutdown()
    mine = numbers(reference[reference["rule"] == "hybrid"])
    pd.testing.assert_frame_equal(numbers(pooled), mine)
    pd.testing.assert_frame_equal(numbers(on_ray), mine)


def test_bad_input_is_refused_before_running(tmp_path):
    with pytest.raises(ValueError, match="unknown|rule"):
        run_sweep(spec(rules=("greedy",)), tmp_path / "a")
    assert not (tmp_path / "a").exists()              # nothing written for a bad sweep
    with pytest.raises(ValueError, match="listed twice"):
        spec(seeds=(0, 0))
    with pytest.raises(ValueError, match="budget must be a positive"):
        spec(budget=0)
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / SPEC_FILE).write_text(json.dumps({"format": "hrc-sweep", "spec": {
        "discovery": "ssd", "budget": 5, "settings": list(SETTINGS)}}))
    with pytest.raises(ValueError, match="budget=5"):
        run_sweep(spec(), tmp_path / "b")
    with pytest.raises(ValueError, match="holds no sweep table"):
        read_sweep(tmp_path / "a")


def test_world_folders_are_readable_and_distinct():
    assert world_slug("tree:b=3,d=4") == "tree_b_3_d_4"
    assert world_slug("minecraft:goal=iron,layout=reference") == "minecraft_goal_iron_layout_reference"
    a = world_slug("recipes:/x/hard/and3.json")
    b = world_slug("recipes:/y/hard/and3.json")
    assert a.startswith("recipes_and3-") and a != b


def test_cli_sweep_and_resume(tmp_path, capsys):
    argv = ["sweep", "--world", WORLD, "--rules", "hybrid", "--seeds", "0", "--budget", str(BUDGET),
            "--set", "num_envs=16", "--out", str(tmp_path), "--quiet"]
    assert cli.main(argv) == 0
    first = capsys.readouterr().out
    assert "1 runs in" in first and "reached 1/1" in first
    assert cli.main(argv) == 0                                  # resumes: nothing to do
    assert math.isfinite(read_sweep(tmp_path)["probes_to_success"].iloc[0])
    with pytest.raises(SystemExit):                             # argparse: one line, exit 2
        cli.main(["sweep", "--world", WORLD, "--seeds", "0-x", "--out", str(tmp_path)])
    assert "--seeds: expected integers or ranges" in capsys.readouterr().err
