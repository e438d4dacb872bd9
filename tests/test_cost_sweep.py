"""Cost sweeps: determinism, local pool / Ray equality, resume, bad parameters, outputs, CLI."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd
import pytest

from hrc.cost import SweepConfig, cost_figure, exponents, run_sweep, summarize, write_outputs
from hrc.cost import cli as cost_cli
from hrc.cost.analysis import fit_exponent
from hrc.cost.sweep import RESULTS_FILE, plan_tasks

# Tiny sweeps: every rule and error model, sizes that run in milliseconds.
TREE_CFG = dict(family="tree", sizes=(2, 3, 4), graphs=3)
SER_CFG = dict(family="semi-er", sizes=(8, 16), graphs=4, c=(0.5, 1.0))
TIMING = ["seconds"]  # wall time: the only column allowed to differ between equal runs


def numbers(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=TIMING).reset_index(drop=True)


@pytest.fixture(scope="module")
def local_semi_er() -> pd.DataFrame:
    return run_sweep(SweepConfig(**SER_CFG))


def test_sweep_rows_are_tidy_and_complete(local_semi_er):
    df = local_semi_er
    # 2 sizes × 2 c × 4 graphs = 16 graphs; per graph random once + 3 rules × 2 models = 7.
    assert len(df) == 16 * 7
    assert set(df["rule"]) == {"random", "ece", "shortest-path", "hybrid"}
    assert (df.loc[df["rule"] == "random", "error_model"] == "none").all()
    assert (df["cost"] >= df["n"].clip(upper=1)).all()
    # A run trains at least the goal and the roots, never more nodes than exist.
    assert ((df["controllable"] >= 2) & (df["controllable"] <= df["n"])).all()


def test_same_seed_same_numbers_other_seed_other_numbers(local_semi_er):
    again = run_sweep(SweepConfig(**SER_CFG))
    pd.testing.assert_frame_equal(numbers(again), numbers(local_semi_er))
    other = run_sweep(SweepConfig(**SER_CFG, seed=1))
    assert not numbers(other).equals(numbers(local_semi_er))


def test_process_pool_equals_in_process(local_semi_er):
    pooled = run_sweep(SweepConfig(**SER_CFG, workers=2))
    pd.testing.assert_frame_equal(numbers(pooled), numbers(local_semi_er))


@pytest.fixture(scope="module")
def ray_instance():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.xdist_group("ray")   # one local Ray instance at a time under pytest-xdist
def test_ray_equals_local(ray_instance, local_semi_er):
    on_ray = run_sweep(SweepConfig(**SER_CFG, ray="auto"))
    assert ray_instance.is_initialized()   # an instance the caller started is left running
    pd.testing.assert_frame_equal(numbers(on_ray), numbers(local_semi_er))


class Interrupt(Exception):
    pass


@pytest.mark.parametrize("workers", [1, 2])
def test_interrupted_sweep_resumes_without_recomputing(tmp_path, workers):
    cfg = SweepConfig(**TREE_CFG, workers=workers)
    full = run_sweep(SweepConfig(**TREE_CFG))
    total = len(plan_tasks(cfg))                       # 3 sizes × 3 graphs = 9 cells

    def stop_after_four(done, _total):
        if done == 4:
            raise Interrupt
    with pytest.raises(Interrupt):
        run_sweep(cfg, tmp_path, progress=stop_after_four)
    # Four cells (7 rows each) were written before the interruption; tear the last line
    # as a kill during a write would.
    path = tmp_path / RESULTS_FILE
    text = path.read_text()
    assert text.count("\n") == 1 + 4 * 7
    path.write_text(text + "tree,3,,4,40,39")
    seen = []
    resumed = run_sweep(cfg, tmp_path, progress=lambda d, t: seen.append(t))
    assert seen[0] == total - 4                          # only the missing cells ran
    pd.testing.assert_frame_equal(numbers(resumed), numbers(full))
    # Nothing left to do: a third call runs no cell and returns the same table.
    seen.clear()
    again = run_sweep(cfg, tmp_path, progress=lambda d, t: seen.append(t))
    assert seen == [0]
    pd.testing.assert_frame_equal(numbers(again), numbers(full))


def test_resume_into_folder_of_another_seed_is_refused(tmp_path):
    run_sweep(SweepConfig(family="tree", sizes=(2,), graphs=1), tmp_path)
    with pytest.raises(ValueError, match="use another --out folder"):
        run_sweep(SweepConfig(family="tree", sizes=(2,), graphs=1, seed=7), tmp_path)


@pytest.mark.parametrize("kwargs,message", [
    (dict(family="semi-er", sizes=(10,), c=(0.0,)), r"c must lie in \(0, 1\]"),
    (dict(family="semi-er", sizes=(10,), c=(1.5,)), r"c must lie in \(0, 1\]"),
    # a tree sweep ignores c, but a bad value is still the user's mistake, not silently dropped
    (dict(family="tree", sizes=(3,), c=(2.0,)), r"c must lie in \(0, 1\]"),
    (dict(family="tree", sizes=(0,)), "depth must be ≥ 1"),
    (dict(family="tree", sizes=(12,)), "265,720 nodes"),
    (dict(family="semi-er", sizes=(1_000_000,)), "exceeds the cost study's limit"),
    (dict(family="tree", rules=("random", "magic")), "unknown rule 'magic'"),
    (dict(family="tree", error_models=("often",)), "unknown error model 'often'"),
    (dict(family="lattice"), "unknown graph family 'lattice'"),
    (dict(family="tree", graphs=0), "graphs per size must be an integer ≥ 1"),
])
def test_bad_parameters_refused_with_clear_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SweepConfig(**kwargs)


def test_exponent_fit_and_figure(tmp_path, local_semi_er):
    n = np.array([10, 100, 1000])
    slope, _ = fit_exponent(n, 3 * n**2.0)
    assert slope == pytest.approx(2.0)       # exact power law: the slope is its exponent
    summary = summarize(local_semi_er)
    row = summary.iloc[0]
    assert row["ci_low"] <= row["mean"] <= row["ci_high"]
    fits = exponents(summary)
    assert len(fits) == 2 * 7                # 2 values of c × 7 curves
    fig = cost_figure(summary, "semi-er", 0.5)
    names = [t.name for t in fig.data]
    assert any("random bound Ω(n²), scaled through random" in s for s in names)
    assert any("targeted bound O(n^1.67·log n), scaled through hybrid" in s for s in names)
    doc = write_outputs(local_semi_er, tmp_path)
    assert sorted(doc["figures"]) == ["cost_semi-er_c0.5.html", "cost_semi-er_c1.html"]
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert len(saved["exponents"]) == 14
    assert (tmp_path / "results.parquet").exists()


def test_cli_runs_and_resumes(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    cost_cli.register(parser.add_subparsers())
    argv = ["cost", "--family", "tree", "--sizes", "2,3", "--graphs", "2", "--rules",
            "random,hybrid", "--errors", "none", "--out", str(tmp_path), "--workers", "1"]
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    rows = (tmp_path / RESULTS_FILE).read_text().count("\n") - 1
    assert rows == 2 * 2 * 2                 # sizes × graphs × (random, hybrid error-free)
    assert "slope" in capsys.readouterr().out
    args = parser.parse_args(argv)
    assert args.func(args) == 0              # resume: nothing recomputed, nothing duplicated
    assert (tmp_path / RESULTS_FILE).read_text().count("\n") - 1 == rows


def test_cli_bad_c_is_a_value_error(tmp_path):
    parser = argparse.ArgumentParser()
    cost_cli.register(parser.add_subparsers())
    args = parser.parse_args(["cost", "--family", "semi-er", "--c", "2", "--out", str(tmp_path)])
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        args.func(args)
