"""The user-facing ways into the Crafter world: ``hrc discover``, ``make_env`` and ``hrc envs``."""

from __future__ import annotations

import json

import pytest

from hrc.cli import main

TINY = "crafter:goal=collect_wood,size=16,worlds=1,max_steps=40,creatures=off"


def test_hrc_envs_lists_no_gymnasium_id_beside_crafter(capsys):
    assert main(["envs", "--json"]) == 0
    rows = {r["spec"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["crafter"]["id"] is None                   # make_env refuses it, so no id is offered
    assert rows["tree:b=3,d=4"]["id"] == "hrc/SubgoalGraph-v0"
    assert main(["envs"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("crafter "))
    assert "SubgoalGraph" not in line and "no Gymnasium id" in line


def test_make_env_refuses_crafter_in_one_line():
    pytest.importorskip("crafter")
    from hrc.envs import make_env

    with pytest.raises(ValueError, match="the crafter world has no Gymnasium env; use it batched") as e:
        make_env("crafter:size=24")
    assert "\n" not in str(e.value)


def test_hrc_discover_runs_on_crafter_with_its_scripted_controller(tmp_path, capsys):
    pytest.importorskip("crafter")
    from hrc.envs import make_batched, oracle_controller
    from hrc.envs.crafter_oracle import CrafterOracle

    assert isinstance(oracle_controller(make_batched(TINY, 1, seed=0), seed=3), CrafterOracle)
    out = tmp_path / "d.json"
    assert main(["discover", "--env", TINY, "--samples", "2", "--delta", "10", "--num-envs", "2",
                 "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["goal"] == "collect_wood" and "make_wood_pickaxe" in result["names"]
    assert result["probes"]["total"] > 0


def test_hrc_discover_refuses_a_bad_crafter_option_with_exit_code_2(capsys):
    assert main(["discover", "--env", "crafter:size=8"]) == 2
    err = capsys.readouterr().err.strip()
    assert "size= must be an integer from 16 to 128" in err and "Traceback" not in err
    assert len(err.splitlines()) == 1
