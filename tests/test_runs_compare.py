"""``hrc compare``: aggregation over seeds, tables, HTML with every curve, and the CLI."""

import argparse
import re

import numpy as np
import pandas as pd
import pytest

from hrc.engine.cli_compare import register
from hrc.engine.compare import RULE_COLORS, aggregate, load_runs, success_tables, write_comparison
from hrc.engine.runs import RunError, RunWriter, load_run


def make_run(d, points, summary):
    with RunWriter(d) as w:
        w.event({"kind": "Finished", "reason": "budget"})
        for p, s in points:
            w.curve_point(p, p // 2, s)
        w.write_summary(summary)
    return d


@pytest.fixture
def runs(tmp_path):
    hrc = {"config": {"rule": "hybrid", "discovery": "ssd"}}
    a = make_run(tmp_path / "hyb0", [(0, 0.0), (100, 0.4), (200, 0.8)], {**hrc, "config": {**hrc["config"], "seed": 0}})
    b = make_run(tmp_path / "hyb1", [(0, 0.0), (100, 0.6), (300, 1.0)], {**hrc, "config": {**hrc["config"], "seed": 1}})
    c = make_run(tmp_path / "cdhrl0", [(0, 0.0), (150, 0.2), (400, 0.6)], {"algo": "cdhrl", "seed": 0})
    return [a, b, c]


def test_aggregate_mean_and_band_on_a_common_grid(runs):
    agg = aggregate([load_run(runs[0]), load_run(runs[1])], grid_points=4)   # grid 0, 100, 200, 300
    np.testing.assert_allclose(agg["probes"], [0, 100, 200, 300])
    # run 0: 0, .4, .8, .8 (last value carried forward); run 1: 0, .6, .8 (interpolated), 1.0
    np.testing.assert_allclose(agg["mean"], [0, 0.5, 0.8, 0.9])
    np.testing.assert_allclose(agg["sd"], [0, np.std([0.4, 0.6], ddof=1), 0, np.std([0.8, 1.0], ddof=1)])
    assert (agg["upper"] <= 1).all() and (agg["n"] == 2).all()


def test_tables_per_run_and_per_group(runs):
    per_run, per_group = success_tables(load_runs(runs))
    assert per_run.set_index("run")["probes_to_0.5"].to_dict() == {"hyb0": 200, "hyb1": 100, "cdhrl0": 400}
    g = per_group.set_index("group")
    assert g.loc["hybrid+ssd", "reached"] == "2/2" and g.loc["hybrid+ssd", "mean_probes_to_0.5"] == 150
    assert g.loc["cdhrl", "runs"] == 1


def test_compare_writes_html_with_every_curve_and_a_csv(runs, tmp_path):
    out = tmp_path / "cmp" / "compare.html"
    per_run, per_group, table = write_comparison(runs, out)
    html = out.read_text()
    # plotly writes non-ASCII as \u escapes in the embedded JSON
    assert '"name":"hybrid+ssd (mean \\u00b1 1 s.d., 2 seeds)"' in html and '"name":"cdhrl (cdhrl0)"' in html
    for name in ("hyb0", "hyb1"):                 # the seeds are drawn faintly behind the mean
        assert f'"name":"{name}"' in html
    assert RULE_COLORS["hybrid"] in html and RULE_COLORS["cdhrl"] in html
    assert table == out.with_suffix(".csv") and table.read_text().count("\n") == 3 + 2 + 1  # runs + groups + header


def test_compare_cli(runs, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["compare", *map(str, runs), "--out", str(tmp_path / "c.html"), "--x", "training_probes"])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert re.search(r"hyb1\s+hybrid\+ssd\s+1\s+50", printed)   # training probes = probes // 2 = 50
    assert (tmp_path / "c.html").exists()


def test_compare_bad_input(runs, tmp_path):
    with pytest.raises(ValueError, match="unknown x axis 'wall'; valid: probes, training_probes"):
        write_comparison(runs, tmp_path / "c.html", x="wall")
    with pytest.raises(ValueError, match="must name an .html file"):
        write_comparison(runs, tmp_path / "c.png")
    with pytest.raises(RunError, match="given twice"):
        write_comparison([runs[0], runs[0]], tmp_path / "c.html")
    with pytest.raises(RunError, match="does not exist"):
        write_comparison([tmp_path / "missing"], tmp_path / "c.html")


def test_a_run_without_evaluations_yet_is_tabulated_not_drawn(runs, tmp_path):
    empty = make_run(tmp_path / "fresh", [], {"config": {"rule": "random", "discovery": "sdi", "seed": 0}})
    per_run, per_group, _ = write_comparison([*runs, empty], tmp_path / "c.html")
    row = per_run.set_index("run").loc["fresh"]
    assert row["group"] == "random+sdi" and pd.isna(row["final_success"]) and pd.isna(row["probes_to_0.5"])
    assert per_group.set_index("group").loc["random+sdi", "reached"] == "0/1"
    assert '"name":"random+sdi' not in (tmp_path / "c.html").read_text()


def test_a_baseline_that_is_an_engine_configuration_is_grouped_by_its_algo(tmp_path):
    from hrc.engine.compare import method_of

    # CDHRL's summary carries the engine config (random + SDI) and algo = cdhrl: it must not be
    # pooled with HRC's own random+sdi runs, and its SDI still sets the dash.
    cdhrl = {"algo": "cdhrl", "config": {"rule": "random", "discovery": "sdi", "seed": 1}}
    assert method_of(cdhrl) == ("cdhrl", "cdhrl", "sdi")
    assert method_of({"config": {"rule": "random", "discovery": "sdi"}}) == ("random+sdi", "random", "sdi")
    assert method_of({"config": {"rule": "hybrid"}}) == ("hybrid", "hybrid", None)
    assert method_of({"seed": 3}) is None
    infos = load_runs([make_run(tmp_path / "c1", [(0, 0.0), (10, 0.7)], cdhrl),
                       make_run(tmp_path / "r1", [(0, 0.0), (10, 0.2)], {"config": cdhrl["config"]})])
    assert [(i.group, i.discovery, i.seed) for i in infos] == [("cdhrl", "sdi", 1), ("random+sdi", "sdi", 1)]


def test_compare_layout_updates_reach_the_html(runs, tmp_path):
    out = tmp_path / "titled.html"
    write_comparison(runs, out, layout={"title": "iron: HRC and the baselines"})
    assert "iron: HRC and the baselines" in out.read_text()
