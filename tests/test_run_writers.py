"""Every path that writes an HRC run directory writes one summary.json layout (HRCRunWriter)."""

import json

import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.recording import record_run
from hrc.engine.runs import load_run

SETTINGS = {"env": "tree:b=2,d=3", "rule": "hybrid", "discovery": "ssd", "seed": 0, "budget": 12_000}
RUN_TO_RUN = {"wall_seconds", "name"}  # timing, and the folder's own name


@pytest.fixture(scope="module")
def three_runs(tmp_path_factory):
    from app.record_demo import record
    from app.session import LiveRun

    root = tmp_path_factory.mktemp("writers")
    cli = record_run(HRCEngine(HRCConfig(**SETTINGS)), root / "cli", progress=False)
    demo = record(SETTINGS["env"], SETTINGS["rule"], SETTINGS["seed"], SETTINGS["budget"], root / "demo",
                  verbose=False)
    live = LiveRun(dict(SETTINGS))
    while not live.finished:
        live.step()
    live.save(root / "live")
    return root, {"cli": cli, "demo": demo, "live": live}


def test_the_three_writers_write_the_same_summary_keys(three_runs):
    root, _ = three_runs
    keys = {name: set(json.loads((root / name / "summary.json").read_text())) for name in ("cli", "demo", "live")}
    assert keys["cli"] == keys["demo"] == keys["live"]
    # the layout carries every key a reader of any writer's runs looks for
    assert {"name", "events", "true_graph", "config", "probes_to_success", "final_success",
            "finish_reason", "intervention_order", "shd_true", "probes_by_phase"} <= keys["cli"]


def test_the_same_run_gets_the_same_summary_whichever_writer(three_runs):
    # `hrc run` and the app's Save of the same config and seed: one run, so one summary (bar timing and name)
    root, out = three_runs
    cli, live = (load_run(root / name).summary for name in ("cli", "live"))
    assert {k: v for k, v in cli.items() if k not in RUN_TO_RUN} == {k: v for k, v in live.items()
                                                                     if k not in RUN_TO_RUN}
    assert cli["name"] == "cli" and live["name"] == "live"
    assert cli["events"] == len(load_run(root / "cli").events) == len(out["live"].events)


def test_the_three_writers_write_the_same_curve_columns(three_runs):
    root, _ = three_runs
    columns = {name: list(load_run(root / name).curve.columns) for name in ("cli", "demo", "live")}
    assert columns["cli"] == columns["demo"] == columns["live"]
    assert columns["cli"][:3] == ["probes", "training_probes", "success"]


def test_shipped_runs_still_load_and_their_keys_are_part_of_the_layout(three_runs):
    # every shipped run (assets/runs, re-recorded with record_demo) loads, and every key it has is in the layout
    # the writers write today, so a reader written for that layout finds what it reads
    from app import runs as R

    root, _ = three_runs
    new = set(json.loads((root / "demo" / "summary.json").read_text()))
    folders = sorted(p for p in R.RUNS_DIR.iterdir() if (p / "summary.json").is_file())
    assert folders
    for folder in folders:
        old = load_run(folder).summary
        assert set(old) <= new, (folder.name, sorted(set(old) - new))


def test_benchmark_runs_still_load_and_hrc_ones_fit_the_layout(three_runs):
    # assets/benchmark_runs holds `hrc run` folders (a subset of the layout)
    # and baseline folders (their own layout, told apart by "algo"); the reader takes both unchanged
    from pathlib import Path

    root, _ = three_runs
    new = set(json.loads((root / "cli" / "summary.json").read_text()))
    base = Path(__file__).resolve().parents[1] / "assets" / "benchmark_runs"
    folders = sorted(p.parent for p in base.rglob("summary.json"))
    assert folders
    for folder in folders:
        summary = load_run(folder).summary
        if "algo" not in summary:
            assert set(summary) <= new, (folder.name, sorted(set(summary) - new))


def test_the_shipped_runs_are_the_table_of_record_demo_at_todays_defaults():
    # assets/runs holds exactly app.record_demo.SHIPPED, each recorded with what the table says and
    # today's defaults for the rest: a default that changes makes this fail until they are re-recorded
    # (python -m app.record_demo --shipped), so the app never shows runs of an engine that is gone.
    # A setting recorded under an older name is read under today's (hrc.engine.migration.MOVED).
    from app import runs as R
    from app.record_demo import REPLAY_TRAJECTORIES, SHIPPED
    from hrc.engine.migration import migrate_config

    folders = sorted(p.name for p in R.RUNS_DIR.iterdir() if (p / "summary.json").is_file())
    assert folders == sorted(SHIPPED)
    for name, settings in SHIPPED.items():
        recorded = migrate_config(json.loads(json.dumps(load_run(R.RUNS_DIR / name).summary["config"])))
        table = {k: v for k, v in settings.items() if k != "settings"}
        want = HRCConfig.from_dict({**settings.get("settings", {}), **table, "n_replay": REPLAY_TRAJECTORIES}).to_dict()
        assert recorded == json.loads(json.dumps(want)), name


def test_record_demo_refuses_an_unknown_shipped_name(tmp_path):
    from app.record_demo import main

    with pytest.raises(SystemExit, match="unknown shipped run"):
        main(["--shipped", "tree-ece", "--root", str(tmp_path)])
    assert not any(tmp_path.iterdir())
