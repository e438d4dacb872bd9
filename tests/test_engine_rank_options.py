"""The ranking model and tie_break: config, checkpoint, and what they change in a run."""

import json

import pytest

from hrc.engine import HRCConfig, HRCEngine, InterventionChosen
from hrc.engine.config import RankingConfig
from hrc.ranking.data_model import AllDataModel
from tests.engine_fixtures import assert_resume_is_exact
from tests.engine_fixtures import small


def test_defaults_and_bad_values():
    cfg = HRCConfig()
    assert cfg.ranking.tie_break == "lowest-g"
    with pytest.raises(ValueError, match=r"unknown ranking.tie_break 'oldest'; valid: lowest-g, first-accepted"):
        HRCConfig(ranking=RankingConfig(tie_break="oldest")).validate()


def test_options_round_trip_through_json_and_the_cli_set():
    import argparse

    from hrc.engine.cli import build_config, register

    cfg = HRCConfig(ranking=RankingConfig(tie_break="first-accepted"))
    assert HRCConfig.from_dict(json.loads(cfg.to_json())) == cfg
    p = argparse.ArgumentParser()
    register(p.add_subparsers(dest="command"))
    args = p.parse_args(["run", "--out", "x", "--set", "ranking.tie_break=first-accepted"])
    assert build_config(args).ranking.tie_break == "first-accepted"
    args = p.parse_args(["run", "--out", "x", "--set", "tie_break=first-accepted"])
    with pytest.raises(ValueError, match="this engine names it ranking.tie_break"):
        build_config(args)


def test_the_engine_ranks_on_the_all_data_model_fitted_once_per_size_of_d(monkeypatch):
    import hrc.ranking

    fitted, ranked_on = [], []
    fit, rank = AllDataModel.fit, hrc.ranking.rank

    def counting_fit(*args, **kw):
        fitted.append(fit(*args, **kw))
        return fitted[-1]

    def recording_rank(rule, choosable, intervened, model, *args, **kw):
        ranked_on.append(model)
        return rank(rule, choosable, intervened, model, *args, **kw)

    monkeypatch.setattr(AllDataModel, "fit", staticmethod(counting_fit))
    monkeypatch.setattr(hrc.ranking, "rank", recording_rank)
    eng = HRCEngine(small(discovery="ssd"))
    eng.run("iteration")
    assert eng.state.phase == "choose"
    fitted.clear(), ranked_on.clear()
    rows = len(eng.data_a)
    eng.preview_choice()                                         # every base rule ranks, then the step does
    assert isinstance(eng.step(), InterventionChosen) and len(eng.data_a) == rows
    assert len(ranked_on) > 1 and len(fitted) == 1               # one fit per size of D
    assert all(model is fitted[0] for model in ranked_on)


@pytest.mark.parametrize("options", [dict(ranking=RankingConfig(rollouts=32, tie_break="first-accepted")),
                                     dict()])
def test_checkpoint_keeps_the_options_and_resume_is_exact(tmp_path, options):
    assert_resume_is_exact(small(discovery="ssd", **options), tmp_path)


def test_all_data_model_gives_the_tree_non_zero_ece():
    # tree b=2, d=3: random play turns the goal on by chance in the first iteration's data, and the
    # all-data model learns from those rows, so ECE is defined and some candidate carries effect
    eng = HRCEngine(small(discovery="ssd"))
    chosen = [e for e in eng.run("end") if isinstance(e, InterventionChosen)]
    assert chosen and all(e.ece_defined for e in chosen)
    assert any((c["ece"] or 0) > 0 for e in chosen for c in e.candidates)
