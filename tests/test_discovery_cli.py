"""`hrc discover` end to end: Mini-Craft with its exact graph, transition files, bad input."""

import json

import numpy as np
import pytest

from hrc.cli import main


def test_discover_minicraft_exact_graph(tmp_path, capsys):
    out = tmp_path / "est.json"
    npz = tmp_path / "data.npz"
    rc = main(["discover", "--env", "minicraft", "--method", "ssd-l0", "--samples", "32", "--seed", "0",
               "--num-envs", "32", "--out", str(out), "--save-data", str(npz)])
    assert rc == 0
    d = json.loads(out.read_text())
    # Mini-Craft: wood + stone at the workbench give the pickaxe, the pickaxe at the mine gold ore
    assert {(e["source"], e["target"]) for e in d["edges"]} == {
        ("A", "wood"), ("A", "stone"), ("wood", "pickaxe"), ("stone", "pickaxe"), ("pickaxe", "gold ore")}
    assert d["types"]["pickaxe"] == "and"
    for ref in ("true", "discoverable"):
        assert d["comparison"][ref]["shd"] == 0
    assert d["n_transitions"] > 0 and d["probes"]["total"] == d["probes"]["reach"] + d["probes"]["exploration"]
    assert "SHD vs true 0" in capsys.readouterr().out

    # the saved transitions go back in through --data, scored against a truth file
    from hrc.envs import make_batched
    from hrc.graphs import save_graph
    truth = save_graph(make_batched("minicraft").subgoal_graph, tmp_path / "truth.json")
    out2 = tmp_path / "est2.json"
    assert main(["discover", "--data", str(npz), "--truth", str(truth), "--method", "ssd", "--out", str(out2)]) == 0
    d2 = json.loads(out2.read_text())
    assert d2["comparison"]["discoverable"]["shd"] == 0 and d2["persistence_violations"] == 0


def test_discover_frontier_on_minicraft(tmp_path):
    out = tmp_path / "f.json"
    assert main(["discover", "--env", "minicraft", "--interventions", "frontier", "--samples", "32",
                 "--num-envs", "32", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    # HRC's growth order: the roots from random play, then the pickaxe, then gold ore
    assert [r["reachable"] for r in d["frontier_rounds"]] == [["wood", "stone"], ["pickaxe"], ["gold ore"], []]
    assert d["comparison"]["true"]["shd"] == 0


def test_discover_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, X_t=np.zeros((2, 2)), X_next=np.full((2, 2), 7), action=np.zeros(2, np.int64),
             intervened=np.zeros(0, np.int64), names=np.array(["a", "b"]))
    assert main(["discover", "--data", str(bad)]) == 2
    assert "binary" in capsys.readouterr().err
    assert main(["discover", "--env", "minicraft", "--samples", "0"]) == 2
    assert "--samples must be ≥ 1" in capsys.readouterr().err
    assert main(["discover", "--env", "nowhere"]) == 2
    assert "unknown environment kind" in capsys.readouterr().err
