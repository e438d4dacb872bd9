"""The hard-world suite (hrc/data/hard/): every world loads, stresses what it says, and the
cheap ones are solved by a small hybrid run."""

import json
from pathlib import Path

import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.config import RankingConfig
from hrc.envs import load_recipe_book, make_batched

HARD = Path(__file__).resolve().parents[1] / "hrc" / "data" / "hard"
SPECS = {f.name: (f"graph:{f}" if "nodes" in json.loads(f.read_text()) else f"recipes:{f}")
         for f in sorted(HARD.glob("*.json"))}


def test_the_suite_has_the_five_stresses():
    assert {"and3_branches.json", "or_goal.json", "twin_products.json", "distractors8.json",
            "deep_chain.json"} <= set(SPECS)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_each_world_loads_and_describes_itself(name):
    doc = json.loads((HARD / name).read_text())
    desc = doc.get("description") or doc.get("graph", {}).get("description")
    assert isinstance(desc, str) and len(desc) > 20
    w = make_batched(SPECS[name], num_envs=2, seed=0)
    g = w.subgoal_graph
    assert g.goal_name and g.achievable()[g.goal]


def graph(name):
    return make_batched(SPECS[name], num_envs=1, seed=0).subgoal_graph


def test_each_world_stresses_what_it_says():
    g = graph("and3_branches.json")           # 3 AND parents with disjoint ancestries
    ps = g.parents[g.goal]
    assert g.types[g.goal] == "and" and len(ps) == 3
    anc = [g.ancestors(p) | {p} for p in ps]
    assert all(not (anc[a] & anc[b]) for a in range(3) for b in range(a + 1, 3))
    g = graph("or_goal.json")
    assert g.types[g.goal] == "or" and len(g.parents[g.goal]) == 2
    book = load_recipe_book(HARD / "twin_products.json")
    assert [[book.items[i] for i in grp] for grp in book.twin_groups()] == [["flour", "bran"]]
    g = graph("distractors8.json")
    roots = [i for i in range(g.n) if not g.parents[i]]
    on_path = [r for r in roots if r in g.ancestors(g.goal)]
    assert len(roots) == 8 and len(on_path) == 2
    g = graph("deep_chain.json")
    assert max(g.levels()) >= 11


def small_hybrid(spec: str, seed: int = 0) -> HRCEngine:
    return HRCEngine(HRCConfig(env=spec, discovery="ssd", rule="hybrid", seed=seed, budget=400_000, num_envs=32,
                               samples_per_iteration=64, delta=50, attempts_per_iteration=200,
                               train_chunk_attempts=100, eval_episodes=32, ranking=RankingConfig(rollouts=32),
                               goal_extra_attempts=400, goal_target_success=0.5))


def test_a_small_hybrid_run_solves_the_deep_chain():
    eng = small_hybrid(SPECS["deep_chain.json"])
    eng.run("end")
    # every one of the 11 links below the goal had to be intervened in order
    assert eng.state.finish_reason == "goal controllable" and eng.state.success >= 0.5
    assert [eng.names[i] for i in eng.state.intervened] == [f"c{i}" for i in range(11)]


@pytest.mark.slow
def test_a_small_hybrid_run_solves_the_twin_world():
    # flour and bran are made together; whichever twin becomes bread's parent, bread trains
    eng = small_hybrid(SPECS["twin_products.json"])
    eng.run("end")
    assert eng.state.finish_reason == "goal controllable"
    groups = [e.groups for e in eng.events if e.kind == "GraphUpdated" and e.groups]
    assert groups and groups[-1] == [["flour", "bran"]]      # reported as a group in the event stream
