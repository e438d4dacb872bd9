"""Evidence anyone can regenerate: the provenance record, the run-folder reuse rule (benchmarks
re-run, ``hrc sweep`` refuses) and the README tables written from results JSON by report.py."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from hrc import provenance
from hrc.sweep import SweepSpec, plan_runs
from hrc.sweep.runner import run_state

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import report  # noqa: E402


def test_provenance_record_has_every_field_a_reader_needs():
    rec = provenance.finish(provenance.start(["--seeds", "0-7", "a b"], script=ROOT / "benchmarks" / "x.py"))
    # the command is typed again from the repository root, arguments quoted as a shell needs
    assert rec["command"] == "python benchmarks/x.py --seeds 0-7 'a b'"
    assert len(rec["commit"]) == 40 and isinstance(rec["dirty"], bool)
    assert rec["cores"] >= 1 and rec["cores_usable"] >= 1
    assert len(rec["load_average_start"]) == 3 and len(rec["load_average_end"]) == 3
    assert rec["python"].count(".") == 2 and rec["torch"] and rec["numpy"]
    assert rec["code_version"] == provenance.code_version() and rec["code_version"].startswith("src-")


def test_code_version_follows_the_package_files_not_their_caches(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "world.json").write_text("{}")
    v1 = provenance.hash_sources(pkg)
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"junk")
    assert provenance.hash_sources(pkg) == v1          # byte-code caches are not the code
    (pkg / "sub" / "world.json").write_text('{"n": 2}')
    assert provenance.hash_sources(pkg) != v1          # a shipped world file is part of what runs


CONFIG = provenance.requested_config("tree:b=2,d=2", "hybrid", seed=0, budget=30_000)


def fake_run(d: Path, config: dict, code: str | None, finished: bool = True, checkpoint: bool = False) -> Path:
    """A run folder as the engine leaves it, without training anything."""
    d.mkdir(parents=True)
    summary = {"finished": finished, "config": config, "seed": config["seed"]}
    if code is not None:
        summary["code_version"] = code
    (d / "summary.json").write_text(json.dumps(summary))
    (d / "events.jsonl").write_text("{}\n")
    (d / "curve.csv").write_text("probes,training_probes,success\n")
    if checkpoint:
        (d / "checkpoint").mkdir()
        (d / "checkpoint" / "state.json").write_text("{}")
    return d


def test_a_benchmark_reuses_only_a_run_of_the_same_config_and_code(tmp_path):
    said = []
    same = fake_run(tmp_path / "same", CONFIG, provenance.code_version())
    assert provenance.prepare_run_folder(same, CONFIG, said.append) == "finished" and not said
    half = fake_run(tmp_path / "half", CONFIG, provenance.code_version(), finished=False, checkpoint=True)
    assert provenance.prepare_run_folder(half, CONFIG, said.append) == "resume"

    old = fake_run(tmp_path / "old", CONFIG, "src-0000000000000000", checkpoint=True)
    assert provenance.prepare_run_folder(old, CONFIG, said.append) == "new"
    # both versions are named, and nothing of the old run is left to be mistaken for this code's
    assert "src-0000000000000000" in said[-1] and provenance.code_version() in said[-1]
    assert not any((old / f).exists() for f in ("summary.json", "events.jsonl", "curve.csv", "checkpoint"))

    other = fake_run(tmp_path / "other", {**CONFIG, "budget": 10_000}, provenance.code_version())
    assert provenance.prepare_run_folder(other, CONFIG, said.append) == "new"
    assert "budget" in said[-1]

    legacy = fake_run(tmp_path / "legacy", CONFIG, None)   # recorded before runs kept a code version
    assert provenance.prepare_run_folder(legacy, CONFIG, said.append) == "new"
    assert "no code version" in said[-1]


def test_sweep_refuses_a_run_of_other_code_unless_asked_to_rerun_it(tmp_path):
    spec = SweepSpec(worlds=("tree:b=2,d=2",), rules=("hybrid",), seeds=(0,), budget=30_000)
    task = plan_runs(spec, tmp_path)[0]
    fake_run(Path(task.directory), task.config, "src-0000000000000000")
    with pytest.raises(ValueError, match="src-0000000000000000.*--rerun-stale"):
        run_state(task)
    assert run_state(task, "rerun") == "stale"
    # a configuration that differs is another experiment: refused whatever the policy
    other = plan_runs(SweepSpec(worlds=("tree:b=2,d=2",), rules=("hybrid",), seeds=(0,), budget=20_000),
                      tmp_path)[0]
    with pytest.raises(ValueError, match="other settings \\(budget\\)"):
        run_state(other, "rerun")
    (Path(task.directory) / "summary.json").write_text(
        json.dumps({"finished": True, "config": task.config, "code_version": provenance.code_version()}))
    assert run_state(task) == "finished"


def test_run_configs_are_recorded_losslessly():
    a, b = dict(CONFIG), {**CONFIG, "seed": 1, "rule": "random"}
    block = provenance.compact_configs({"a": a, "b": b})
    assert set(block["per_run"]["b"]) == {"seed", "rule"}
    assert provenance.expand_config(block, "a") == json.loads(json.dumps(a))
    assert provenance.expand_config(block, "b") == json.loads(json.dumps(b))


TARGETING = {
    "seeds": [0, 1], "budget": 1000, "runs": 4, "unfinished_runs": 1,
    "provenance": {"command": "python benchmarks/bench_targeting.py --smoke"},
    "per_world": {"recipes:hrc/data/hard/toy.json": {
        "rules": {r: {"mean_counting_unfinished_at_budget": m, "unfinished_seeds": u, "off_ancestry_interventions": o,
                      "nonzero_ece_fraction": 0.25, "nonzero_ece_fraction_goal_seen": 1.0, "goal_seen_choices": 3}
                  for r, m, u, o in (("hybrid", 400.0, [], 1), ("random", 800.4, [1], 5))},
        "hybrid_over_random": {"ratio": 0.5, "ci95": [0.3, 0.9], "pairs": 2, "censored": True},
        "single_candidate_fraction": 0.125}},
}


def test_report_renders_a_table_from_the_json_and_check_finds_a_stale_readme(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    (results / "targeting_suite.json").write_text(json.dumps(TARGETING))
    table = report.render_block("targeting_suite", results)
    row = next(line for line in table.splitlines() if line.startswith("| toy "))
    # every figure of the row comes from the JSON: means, the unfinished seed, the ratio (bold: interval
    # below 1, censored), ECE shares with their choice count, single-candidate share, off-ancestry counts
    assert row == ("| toy | 400 | 800 (1 unfinished) | **0.50 (0.30–0.90)**, censored, 2 pairs | 0.25 / 1.00 (3) "
                   "| 0.12 | 1 / 5 |")
    assert "`python benchmarks/bench_targeting.py --smoke`" in table

    readme = tmp_path / "README.md"
    readme.write_text("intro\n\n- item:\n  <!-- BEGIN generated:targeting_suite -->\n  | old | table |\n"
                      "  <!-- END generated:targeting_suite -->\n\nafter\n")
    argv = ["--results", str(results), str(readme)]
    assert report.main(["--check", *argv]) == 1                      # hand-typed table: stale
    assert "| old |" in readme.read_text()                           # --check writes nothing
    assert report.main(argv) == 0
    text = readme.read_text()
    assert "  | toy | 400 |" in text                                  # indented like its marker, in the item
    assert text.startswith("intro\n\n- item:\n") and text.endswith("\n\nafter\n")
    assert report.main(["--check", *argv]) == 0                       # now up to date
    TARGETING["per_world"]["recipes:hrc/data/hard/toy.json"]["rules"]["hybrid"]["off_ancestry_interventions"] = 2
    (results / "targeting_suite.json").write_text(json.dumps(TARGETING))
    assert report.main(["--check", *argv]) == 1                       # the JSON moved on: stale again


def test_report_refuses_broken_markers(tmp_path):
    with pytest.raises(ValueError, match="without its END"):
        report.regenerate("<!-- BEGIN generated:targeting_suite -->\n", tmp_path)
    with pytest.raises(ValueError, match="unknown generated block"):
        report.regenerate("<!-- BEGIN generated:nope -->\n<!-- END generated:nope -->\n", tmp_path)


def test_the_readme_tables_are_the_json_figures():
    """README.md's generated blocks are what benchmarks/results says (python benchmarks/report.py)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert report.regenerate(text)[1] == []


def test_app_table_marks_each_figure_against_its_target():
    # The App section of docs/benchmarks.md is written from app.json: a figure over its target reads
    # "missed", one within it "met", and every row carries the load it was measured at.
    live = {"config": {}, "plain": {"wall_s": 2.0}, "app": {"wall_s": 2.4}, "ratio_app_to_plain": 1.2,
            "ratio_of": "wall_s", "ratio_target": 1.3, "ratio_met": True, "classroom_target_s": 15.0,
            "classroom_met": True, "loadavg": [[0.4, 0.3, 0.2], [0.9, 0.5, 0.3]]}
    data = {"cold_start": {"restart_seconds": [3.5, 3.6, 3.7], "first_ever_start_s": 4.0, "median_s": 3.6,
                           "target_s": 3.0, "met": False, "loadavg": [[0.5, 0, 0], [0.7, 0, 0]]},
            "live": {"tree": live, "stop": {"world": "tree", "after_s": 6.0, "latency_s": 0.8,
                                            "acknowledged_s": 0.3, "target_s": 1.0, "met": True,
                                            "loadavg": [1.1, 1.0, 0.9]}}}
    rows = report.app_table(data).splitlines()
    cold = next(r for r in rows if r.startswith("| cold load"))
    assert "3.6 s" in cold and "**missed**" in cold and "0.5–0.7" in cold
    tree = next(r for r in rows if r.startswith("| Run to end, tree"))
    assert "1.20×" in tree and "| met |" in tree and "0.4–0.9" in tree
    stop = next(r for r in rows if r.startswith("| Stop on tree"))
    assert "0.3 s / 0.8 s" in stop and "| met |" in stop
