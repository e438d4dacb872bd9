"""What a semi-ER node that drew no parent becomes, in the cost study (docs/cost_study.md).

``parentless="root"`` (the cost study's default) leaves it a child of the action ``A``,
controllable from the first iteration, as the published simulation does; ``"start"`` hangs
it under node 0. These tests pin the two readings down on graphs small enough to check by
hand, check that the generator's two readings differ by exactly those edges, and that the
sweep keeps the two apart.
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from hrc.cost import CostGraph, SweepConfig, exact_expected_cost, run_sweep, simulate_cost
from hrc.cost import cli as cost_cli
from hrc.cost.sweep import CellTask, make_graph
from hrc.graphs import OR, GraphError, SubgoalGraph, semi_er_graph


def _graph(parents, goal) -> CostGraph:
    n = len(parents)
    types = (OR,) * n
    return CostGraph.from_subgoal_graph(
        SubgoalGraph(tuple(f"x{i}" for i in range(n)), tuple(types), tuple(parents), goal))


# The same drawn graph read both ways: node 0 is a root, node 1 drew no parent, node 2
# hangs under 0 (it leads nowhere), the goal 3 needs node 1.
ROOT_READING = _graph([(), (), (0,), (1,)], goal=3)
START_READING = _graph([(), (0,), (0,), (1,)], goal=3)


def test_parentless_root_is_controllable_from_the_start_hand_checked():
    # Root reading: roots {0, 1} cost 1 each. ECE prefers 1 (the goal's only ancestor in
    # CS): the goal becomes controllable at |IS| = 1 for 2, total 4. Random: 1 first (½) → 4;
    # 0 first (½) trains 2 for 2, then 1 (½) → goal for 3, total 7, or 2 then 1 → goal for 4,
    # total 8; expectation ½·4 + ¼·7 + ¼·8 = 5.75.
    assert exact_expected_cost(ROOT_READING, "ece", "none") == pytest.approx(4.0)
    assert exact_expected_cost(ROOT_READING, "random", "none") == pytest.approx(5.75)
    # Start reading: only 0 is a root (1); intervening on it is forced and trains 1 and 2
    # for 2 each (5); ECE then takes 1 → goal for 3, total 8; random takes 1 (½) → 8 or 2
    # first → goal for 4, total 9: 8.5. The hub costs every rule the same extra training.
    assert exact_expected_cost(START_READING, "ece", "none") == pytest.approx(8.0)
    assert exact_expected_cost(START_READING, "random", "none") == pytest.approx(8.5)
    # the simulation agrees with the hand count on the deterministic runs
    for seed in range(5):
        assert simulate_cost(ROOT_READING, "ece", "none", np.random.default_rng(seed)).cost == 4
        assert simulate_cost(START_READING, "ece", "none", np.random.default_rng(seed)).cost == 8


def test_a_parentless_goal_costs_only_the_roots():
    # The published generator can draw no parent for the goal (about one graph in ten at
    # n = 100, c = 0.5); it is then controllable at once and a run costs the roots' training.
    g = _graph([(), (), ()], goal=2)
    assert simulate_cost(g, "random", "none", np.random.default_rng(0)).cost == 3
    assert simulate_cost(g, "random", "none", np.random.default_rng(0)).interventions == 0


@pytest.mark.parametrize("seed", range(8))
def test_generator_readings_differ_only_by_the_edges_from_node_0(seed):
    # Same coins, two readings: a node with drawn parents keeps them; one without gets
    # (0,) under "start" and nothing under "root". So the comparison isolates this choice.
    start = semi_er_graph(60, 0.5, seed=seed, parentless="start")
    root = semi_er_graph(60, 0.5, seed=seed, parentless="root")
    assert start.types == root.types
    assert start == semi_er_graph(60, 0.5, seed=seed)  # "start" stays the generator's default
    orphans = [j for j in range(1, 60) if not root.parents[j]]
    assert orphans  # at p ≈ 0.035 some node draws no parent
    for j in range(60):
        assert start.parents[j] == (root.parents[j] or ((0,) if j else ()))
    assert len(start.edges) - len(root.edges) == len(orphans)
    assert len(CostGraph.from_subgoal_graph(root).roots) == 1 + len(orphans)


def test_generator_refuses_an_unknown_reading():
    with pytest.raises(GraphError, match="parentless must be one of start, root"):
        semi_er_graph(10, 0.5, parentless="orphan")


def test_sweep_uses_the_root_reading_and_keeps_the_readings_apart(tmp_path):
    assert SweepConfig(family="semi-er", sizes=(10,)).parentless == "root"
    task = CellTask("semi-er", 3, 0.5, 100, 0, "mixed", 0)
    assert len(make_graph(task).roots) > 1
    assert len(make_graph(CellTask(**{**task.__dict__, "parentless": "start"})).roots) == 1
    with pytest.raises(ValueError, match="parentless must be one of"):
        SweepConfig(family="semi-er", sizes=(10,), parentless="orphan")
    cfg = dict(family="semi-er", sizes=(10,), c=(0.5,), graphs=1, rules=("random",))
    run_sweep(SweepConfig(**cfg, parentless="start"), tmp_path)
    # rows of one reading are not comparable with the other's: a resume must refuse them
    with pytest.raises(ValueError, match="use another --out folder"):
        run_sweep(SweepConfig(**cfg), tmp_path)


def _ratio(tmp_path, parentless: str) -> float:
    parser = argparse.ArgumentParser()
    cost_cli.register(parser.add_subparsers())
    out = tmp_path / parentless
    args = parser.parse_args(["cost", "--family", "semi-er", "--sizes", "100", "--c", "0.5",
                              "--graphs", "50", "--errors", "none", "--rules", "random,ece",
                              "--parentless", parentless, "--out", str(out), "--workers", "1"])
    assert args.func(args) == 0
    import pandas as pd
    mean = pd.read_csv(out / "results.csv").groupby("rule")["cost"].mean()
    return float(mean["ece"] / mean["random"])


def test_the_headline_command_reading_sets_the_ece_to_random_ratio(tmp_path):
    # The study's headline (`hrc cost --family semi-er --sizes 100 --c 0.5 --graphs 50
    # --errors none`): 0.075 with parentless nodes as roots, 0.122 with them under node 0
    # (docs/cost_study.md). Pinned to the seeded numbers, so a change of the family or of the
    # seeding shows here rather than silently in the benchmark.
    assert _ratio(tmp_path, "root") == pytest.approx(72.82 / 970.16, abs=5e-4)
    assert _ratio(tmp_path, "start") == pytest.approx(0.122, abs=5e-4)
