"""benchmarks/bench_pregoal.py's figures from a hand-made sweep table (no training)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

spec = importlib.util.spec_from_file_location("bench_pregoal", Path(__file__).parents[1] / "benchmarks" / "bench_pregoal.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def row(world, rule, probes, off, seen=100.0, choices=4, before=2, total=1000.0):
    return {"world": world, "rule": rule, "seed": 0, "probes_to_success": probes if probes else math.nan,
            "reached": probes is not None, "off_ancestry": off, "probes_until_goal_seen": seen,
            "training_probes": total, "choices": choices, "choices_until_goal_seen": before,
            "off_ancestry_before_goal_seen": off, "off_ancestry_after_goal_seen": 0,
            "training_probes_off_ancestry_before": 10 * off, "training_probes_off_ancestry_after": 0}


def test_geometric_mean_gap_and_blind_shares():
    table = pd.DataFrame([
        row("w1", "hybrid", 300.0, 1), row("w1", "random", 400.0, 4), row("w1", "oracle-hybrid", 200.0, 0),
        row("w2", "hybrid", 500.0, 2), row("w2", "random", 500.0, 2), row("w2", "oracle-hybrid", 480.0, 0),
        row("w3", "hybrid", None, 3), row("w3", "random", 800.0, 3), row("w3", "oracle-hybrid", 400.0, 0),
    ])
    got = bench.summarize(table, budget=1000, rng=np.random.default_rng(0))
    # a run that never reached 0.5 counts at the budget: w3's ratio is 1000/800
    want = math.exp((math.log(300 / 400) + math.log(1) + math.log(1000 / 800)) / 3)
    assert got["hybrid_over_random"]["geometric_mean"] == pytest.approx(want)
    assert got["unfinished"] == ["w3 hybrid seed 0"]
    # targeting matters on w1 (200 ≤ 0.8·400) and w3 (400 ≤ 0.8·800), not on w2 (480 > 400)
    assert got["gap_closed"]["pairs"] == 2
    assert got["gap_closed"]["share"] == pytest.approx(((400 - 300) + (800 - 1000)) / ((400 - 200) + (800 - 400)))
    assert got["gap_closed"]["off_ancestry_hybrid_over_random"] == pytest.approx((1 + 3) / (4 + 3))
    assert got["blind_phase"]["hybrid"]["probes_share_before_goal_seen"] == pytest.approx(0.1)
    assert got["blind_phase"]["random"]["choices_share_before_goal_seen"] == pytest.approx(0.5)


def test_the_families_are_the_generators():
    assert bench.family_worlds("dev", 3) == ["generated:seed=0", "generated:seed=1", "generated:seed=2"]
    ev = bench.family_worlds("eval", 40)
    assert len(ev) == 40 and all(int(w.split("seed=")[1].split(",")[0]) >= 1000 for w in ev)
    with pytest.raises(ValueError, match="unknown family"):
        bench.family_worlds("test", 1)


def test_slices_and_the_comparison_with_the_base_loop():
    table = pd.DataFrame([
        row("w1", "hybrid", 300.0, 1), row("w1", "random", 400.0, 4), row("w1", "oracle-hybrid", 200.0, 0),
        row("w2", "hybrid", 500.0, 2), row("w2", "random", 500.0, 2), row("w2", "oracle-hybrid", 480.0, 0),
    ])
    rng = np.random.default_rng(0)
    got = bench.summarize(table, budget=1000, rng=rng)
    # w1 and w2 are not recipe books: they join only the targeting slices (w1 matters, w2 does not)
    assert set(got["slices"]) == {"targeting matters (oracle ≤ 0.8 × random)", "targeting cannot matter"}
    assert got["slices"]["targeting matters (oracle ≤ 0.8 × random)"]["geometric_mean"] == pytest.approx(0.75)
    assert got["slices"]["targeting cannot matter"]["pairs"] == 1
    base = bench.summarize(table.assign(probes_to_success=table["probes_to_success"] * 2), budget=1000, rng=rng)
    vs = bench.versus({"base": base, "new": got}, "base", rng)
    # the new loop's hybrid against the base loop's hybrid (twice the probes on both worlds): 0.5
    assert vs["new hybrid / base hybrid"]["geometric_mean"] == pytest.approx(0.5)
    assert vs["new hybrid / base hybrid"]["pairs"] == 2 and "base hybrid / base hybrid" not in vs


def test_borrowed_runs_give_back_the_figures_of_the_json_they_come_from(tmp_path):
    """A variant that changes only hybrid is paired with an earlier JSON's runs: read back, they give that
    JSON's own hybrid / random and gap (an unfinished run comes back at the budget)."""
    table = pd.DataFrame([
        row("w1", "hybrid", 300.0, 1), row("w1", "random", 400.0, 4), row("w1", "oracle-hybrid", 200.0, 0),
        row("w2", "hybrid", 500.0, 2), row("w2", "random", None, 2), row("w2", "oracle-hybrid", 480.0, 0),
    ])
    first = bench.summarize(table, budget=1000, rng=np.random.default_rng(0))
    path = tmp_path / "old.json"
    path.write_text(__import__("json").dumps({"budget": 1000, "variants": {"base": first}, "provenance": {}}))
    again = bench.summarize(bench.read_variant(f"json:{path}:base"), budget=1000, rng=np.random.default_rng(0))
    for key in ("hybrid_over_random", "gap_closed", "unfinished", "per_pair"):
        assert again[key] == first[key], key
    mixed = bench.read_variant(f"json:{path}:base")
    mine = pd.DataFrame([row("w1", "hybrid", 250.0, 0)])
    combined = pd.concat([mine, mixed[[(w, r) != ("w1", "hybrid") for w, r in zip(mixed["world"], mixed["rule"])]]])
    assert bench.summarize(combined, 1000, np.random.default_rng(0))["per_pair"][0]["hybrid"] == 250.0
