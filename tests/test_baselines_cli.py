"""`hrc baseline` and the baselines' input checks (fast: no training beyond a few hundred probes)."""

import json

import numpy as np

import pytest

from hrc.baselines import ALGOS, BaselineConfig, run_baseline
from hrc.baselines.cdhrl import CDHRL_SETTINGS, cdhrl_config
from hrc.cli import main
from hrc.engine.runs import load_run


def test_unknown_algo_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown baseline 'sac'; valid: cdhrl, ppo, dqn-her, hac"):
        run_baseline(BaselineConfig(algo="sac"))


@pytest.mark.parametrize("budget", [0, -5])
def test_budget_must_be_positive(budget):
    with pytest.raises(ValueError, match="budget must be a positive number of system probes"):
        run_baseline(BaselineConfig(algo="ppo", budget=budget))


def test_unknown_hyperparameter_names_the_valid_fields(tmp_path):
    with pytest.raises(ValueError, match=r"unknown HACParams field\(s\) \['levles'\]; valid: .*levels"):
        run_baseline(BaselineConfig(algo="hac", budget=100, params={"levles": 3}))
    with pytest.raises(ValueError, match="HAC levels must be 2 or 3"):
        run_baseline(BaselineConfig(algo="hac", budget=100, params={"levels": 4}))


def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys):
    assert main(["baseline", "--algo", "a3c", "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "unknown baseline 'a3c'; valid: cdhrl, ppo, dqn-her, hac" in err and "Traceback" not in err
    assert main(["baseline", "--algo", "ppo", "--budget", "0", "--out", str(tmp_path / "y"), "--no-progress"]) == 2
    assert "budget must be a positive" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()  # nothing written on bad input


def test_cli_writes_a_run_directory_and_refuses_to_overwrite_it(tmp_path, capsys):
    out = tmp_path / "hac-run"
    args = ["baseline", "--algo", "hac", "--env", "minicraft", "--seed", "1", "--budget", "600",
            "--eval-every", "300", "--eval-episodes", "2", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out.splitlines()[0])
    assert printed["algo"] == "hac" and printed["training_probes"] == 600
    run = load_run(out)
    assert list(run.curve["training_probes"]) == [300, 600]  # one evaluation every 300 probes
    assert run.summary["config"]["seed"] == 1
    assert main(args) == 2  # a second run into the same directory would overwrite it
    assert "already holds a run" in capsys.readouterr().err


def test_same_seed_same_run(tmp_path):
    def curve(algo, d):
        run_baseline(BaselineConfig(algo=algo, env="minicraft", seed=4, budget=1_500, eval_every=500,
                                    eval_episodes=3), tmp_path / d)
        return load_run(tmp_path / d).curve

    for algo in ("hac", "dqn-her"):
        a, b = curve(algo, f"{algo}-a"), curve(algo, f"{algo}-b")
        assert a.equals(b), algo


def test_cdhrl_is_the_engine_with_sdi_and_the_random_rule():
    cfg = cdhrl_config(env="minecraft", goal="iron", seed=2, budget=1_000)
    assert (cfg.rule, cfg.discovery) == ("random", "sdi") == (CDHRL_SETTINGS["rule"], CDHRL_SETTINGS["discovery"])
    assert (cfg.env, cfg.goal, cfg.seed, cfg.budget) == ("minecraft", "iron", 2, 1_000)
    cfg.validate()
    with pytest.raises(ValueError, match="cdhrl fixes"):
        cdhrl_config(rule="hybrid")
    assert set(ALGOS) == {"cdhrl", "ppo", "dqn-her", "hac"}


def test_hac_three_levels_store_hindsight_transitions_at_every_level():
    from hrc.baselines.hac import HAC, HACParams
    from hrc.envs import make_env

    env = make_env("minicraft")
    u = env.unwrapped
    agent = HAC(HACParams(levels=3), env.observation_space.shape[0], len(u.ev_names), env.action_space.n,
                u.subgoal_graph.goal, seed=0)
    for ep in range(30):
        agent.run_episode(env, seed=ep, learn=True)
    sizes = [len(b) for b in agent.buffers]
    # Level 0 stores one transition per probe (plus relabels); 30 random-ish episodes on a 4x4
    # interior pick up wood/stone often, which gives the two upper levels hindsight transitions.
    assert sizes[0] >= agent.probes
    assert sizes[1] > 0 and sizes[2] > 0
    # Every reward is HAC's: 0 (goal reached), -1 (not yet), or -horizon (failed subgoal test).
    for level, buf in enumerate(agent.buffers):
        rewards = set(np.unique(buf.data["reward"][: len(buf)]).tolist())
        assert rewards <= {0.0, -1.0, -float(agent.horizons[level])}, (level, rewards)
