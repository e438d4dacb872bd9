"""Bad input is refused with a message naming the problem (and the valid choices)."""

import json

import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.cli import build_config, register


def test_budget_seed_and_names_are_checked():
    with pytest.raises(ValueError, match="budget must be a positive"):
        HRCConfig(budget=0).validate()
    with pytest.raises(ValueError, match="seed must be a non-negative"):
        HRCConfig(seed=-1).validate()
    with pytest.raises(ValueError, match=r"unknown rule 'best'; valid: random, ece, shortest-path, hybrid"):
        HRCConfig(rule="best").validate()
    with pytest.raises(ValueError, match=r"unknown discovery method 'pc'; valid: ssd, ssd-l0, sdi, oracle"):
        HRCConfig(discovery="pc").validate()
    with pytest.raises(ValueError, match="keep_threshold"):
        HRCConfig(keep_threshold=0.6, controllable_threshold=0.5).validate()
    with pytest.raises(ValueError, match="policy.lr must be positive"):
        HRCConfig.from_dict({"policy": {"lr": 0}})
    with pytest.raises(ValueError, match="unknown setting"):
        HRCConfig.from_dict({"budgett": 5})


def test_unknown_env_and_goal_list_the_valid_ones():
    with pytest.raises(ValueError, match="minecraft"):
        HRCEngine(HRCConfig(env="doom"))
    with pytest.raises(ValueError, match=r"unknown goal 'gold bar'; valid goals: wood"):
        HRCEngine(HRCConfig(env="minicraft", goal="gold bar"))


def test_unreachable_goal_is_reported_before_training():
    # no furnace on the map: iron can never be smelted, whatever the policies learn
    with pytest.raises(ValueError, match=r"goal 'iron' is unreachable.*iron"):
        HRCEngine(HRCConfig(env="minecraft", goal="iron", env_options={"counts": {"furnace": 0}}))


def test_config_round_trips_through_json():
    cfg = HRCConfig(env="minecraft", goal="iron", seed=7)
    again = HRCConfig.from_dict(json.loads(cfg.to_json()))
    assert again == cfg


def test_cli_overrides_and_refuses_unknown_keys():
    import argparse

    p = argparse.ArgumentParser()
    register(p.add_subparsers(dest="command"))
    args = p.parse_args(["run", "--env", "minicraft", "--out", "x", "--set", "num_envs=8", "--set", "policy.lr=0.01"])
    cfg = build_config(args)
    assert cfg.num_envs == 8 and cfg.policy.lr == 0.01
    with pytest.raises(ValueError, match="unknown setting 'speed'"):
        build_config(p.parse_args(["run", "--out", "x", "--set", "speed=3"]))
