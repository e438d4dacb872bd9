"""rank_model and tie_break: config, checkpoint, and what they change in a run."""

import json

import numpy as np
import pytest

from hrc.engine import HRCConfig, HRCEngine, InterventionChosen
from hrc.ranking import LearnedModel
from hrc.ranking.data_model import AllDataModel
from tests.engine_fixtures import assert_resume_is_exact
from tests.test_engine_loop import small


def test_defaults_and_bad_values():
    cfg = HRCConfig()
    assert cfg.rank_model == "all-data" and cfg.tie_break == "lowest-g"
    with pytest.raises(ValueError, match=r"unknown rank_model 'ssd'; valid: all-data, clean-rows"):
        HRCConfig(rank_model="ssd").validate()
    with pytest.raises(ValueError, match=r"unknown tie_break 'oldest'; valid: lowest-g, first-accepted"):
        HRCConfig(tie_break="oldest").validate()


def test_options_round_trip_through_json_and_the_cli_set():
    import argparse

    from hrc.engine.cli import build_config, register

    cfg = HRCConfig(rank_model="clean-rows", tie_break="first-accepted")
    assert HRCConfig.from_dict(json.loads(cfg.to_json())) == cfg
    p = argparse.ArgumentParser()
    register(p.add_subparsers(dest="command"))
    args = p.parse_args(["run", "--out", "x", "--set", "rank_model=clean-rows", "--set", "tie_break=first-accepted"])
    built = build_config(args)
    assert (built.rank_model, built.tie_break) == ("clean-rows", "first-accepted")


def test_the_engine_ranks_on_the_model_the_option_names():
    eng = HRCEngine(small(discovery="ssd"))
    eng.run("iteration")
    assert eng.state.phase == "choose"
    assert isinstance(eng._ranking_model(), AllDataModel)
    assert eng._ranking_model() is eng._ranking_model()          # one fit per size of D
    old = HRCEngine(small(discovery="ssd", rank_model="clean-rows"))
    old.run("iteration")
    assert isinstance(old._ranking_model(), LearnedModel)


@pytest.mark.parametrize("options", [dict(rank_model="clean-rows", tie_break="first-accepted"), dict()])
def test_checkpoint_keeps_the_options_and_resume_is_exact(tmp_path, options):
    assert_resume_is_exact(small(discovery="ssd", **options), tmp_path)


def test_all_data_model_gives_the_tree_non_zero_ece_where_clean_rows_gives_none():
    # tree b=2, d=3: random play turns the goal on by chance in the first iteration's data
    def chosen(rank_model):
        eng = HRCEngine(small(discovery="ssd", rank_model=rank_model))
        return [e for e in eng.run("end") if isinstance(e, InterventionChosen)]

    new, old = chosen("all-data"), chosen("clean-rows")
    assert all(e.ece_defined for e in new)
    assert any((c["ece"] or 0) > 0 for e in new for c in e.candidates)
    assert not any((c["ece"] or 0) > 0 for e in old for c in e.candidates)


def test_a_checkpoint_from_before_rank_model_resumes_on_the_clean_row_model(tmp_path):
    # such a run ranked on the clean-row mechanisms: switching model mid-run would break exact resume
    eng = HRCEngine(small(discovery="ssd", rank_model="clean-rows"))
    eng.run("intervention")
    eng.save(tmp_path / "ck")
    state = json.loads((tmp_path / "ck" / "state.json").read_text())
    del state["config"]["rank_model"]
    (tmp_path / "ck" / "state.json").write_text(json.dumps(state))
    assert HRCEngine.load(tmp_path / "ck").config.rank_model == "clean-rows"
