"""Generated crafting worlds (``generated:seed=K,...``): valid books for many seeds, the requested
structure (goal depth, distractors off the goal's ancestry, shared ones, twins), determinism, the
development / evaluation split, refused parameters, the commands that read them, an engine smoke run.

The structural checks below are computed here from the book alone (not with the generator's own
checker), so a generator bug cannot vouch for itself."""

from __future__ import annotations

import json
import math

import pytest

from hrc.cli import main
from hrc.envs import generated as G
from hrc.envs.crafting import BatchedCraftingWorld
from hrc.envs.reach import achievable_items
from hrc.envs.recipes import MAX_ITEMS, load_recipe_book, recipe_book_from_json
from hrc.envs.specs import ground_truth_graph, make_batched, parse_env_spec, world_args
from hrc.graphs import AND, OR


def structure(book) -> dict:
    """What a reader of the book sees: the goal's ancestors, the crafted items off them, which of
    those cannot be made without an ancestor, the goal's level and its fewest crafting steps."""
    g = book.subgoal_graph()
    anc = {g.names[i] for i in g.ancestors(g.goal)}
    roots = {g.names[i] for i in g.roots}
    off = [n for n in book.items if n not in anc | roots | {book.goal}]
    made: set[str] = set()  # fixed point of the recipes with the goal's ancestry (and goal) unavailable
    grew = True
    while grew:
        grew = False
        for r in book.recipes:
            if r.item not in made and r.item not in anc | {book.goal} and set(r.requires) <= made:
                made.add(r.item)
                grew = True
    steps: dict[int, int] = {}
    for i in g.topological_order:
        ps = [steps[q] for q in g.parents[i]]
        steps[i] = 0 if not ps else 1 + (max(ps) if g.types[i] == AND else min(ps))
    return {"anc": anc, "roots": roots, "off": off, "needy": [n for n in off if n not in made],
            "level": g.levels()[g.goal], "steps": steps[g.goal], "graph": g}


def assert_valid(book, depth, distractors, shared, twins=0):
    # the book is a valid recipe-book JSON: it reads back as the same book
    again = recipe_book_from_json(json.loads(json.dumps(book.to_dict())))
    assert again == book
    assert len(book.items) <= MAX_ITEMS
    # every item can be obtained with the objects the world places (nothing generated is dead)
    assert achievable_items(book, book.default_counts).all()
    s = structure(book)
    # the goal is as deep as asked both ways: its hierarchy level and the fewest crafting steps
    # (an OR one step from a root would make a "deep" goal shallow)
    assert s["level"] == depth == s["steps"], (s["level"], s["steps"], book.description)
    # distractors (and twins) are off the goal's ancestry, as many as asked; shared ones need an ancestor
    assert len(s["off"]) == distractors + twins, book.description
    groups = book.twin_groups()
    assert len(groups) == twins and all(len(t) == 2 for t in groups)  # no accidental twins
    # a twin pair adds one item that needs an ancestor exactly when its original does (the copy of an
    # ancestor, or of a shared distractor); a pair's two members are otherwise indistinguishable
    needy_twins = sum(1 for t in groups if any(book.items[i] in s["needy"] or book.items[i] in s["anc"] for i in t))
    assert len(s["needy"]) == shared + needy_twins, (s["needy"], book.description)
    return s


SEEDS = range(0, 60)


@pytest.mark.parametrize("seed", SEEDS)
def test_default_books_are_valid_sized_and_as_documented(seed):
    book = G.generated_book({"seed": seed})
    d = G.PARAMS
    s = assert_valid(book, d["depth"][0], d["distractors"][0], d["shared"][0])
    # sized like the hard suite's distractors8 (15 items) so a default run stays runnable on 2 cores
    assert 14 <= len(book.items) <= 24, len(book.items)
    assert len(s["roots"]) == d["roots"][0]
    # the ancestry takes at most half the roots (rounded up): the rest lead distractors
    assert len(s["roots"] & s["anc"]) <= math.ceil(d["roots"][0] / 2)
    assert (book.height, book.width, book.max_steps) == (9, 9, 100)


CASES = [
    dict(depth=1, roots=2, distractors=0, shared=0),
    dict(depth=1, roots=1, distractors=3, shared=3),
    dict(depth=6, roots=8, distractors=10, shared=5, fanin=3),
    dict(depth=3, or_frac=1.0, distractors=4, shared=1),
    dict(depth=5, or_frac=0.0, fanin=1),
    dict(depth=4, twins=3, distractors=6, shared=2),
    dict(stations=1, distractors=10, shared=2),
    dict(depth=8, roots=16, distractors=20, shared=10, fanin=3, twins=4, or_frac=0.5, grid=12),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_requested_structure_holds_across_parameters(case):
    for seed in range(12):
        p = G.resolve_params({"seed": seed, **case})
        book = G.generated_book(p)
        s = assert_valid(book, p["depth"], p["distractors"], p["shared"], p["twins"])
        g = s["graph"]
        assert len(s["roots"]) == p["roots"] and (book.height, book.width) == (p["grid"], p["grid"])
        assert sum(o.kind == "station" for o in book.objects) <= p["stations"]
        if p["or_frac"] == 0.0:
            assert OR not in g.types
        if p["or_frac"] == 1.0:  # every crafted item draws OR; the goal always gets its two alternatives
            assert g.types[g.goal] == OR
        if p["fanin"] == 1:  # an AND recipe holds at most one requirement
            assert all(len(g.parents[i]) <= 1 for i in range(g.n) if g.types[i] == AND)


def test_or_alternatives_sit_one_level_below():
    # why: the documented guarantee behind "depth": an OR's alternatives are all one level down
    for seed in range(40):
        g = G.generated_book({"seed": seed, "or_frac": 0.6}).subgoal_graph()
        lv = g.levels()
        for i in range(g.n):
            if g.types[i] == OR and i in g.ancestors(g.goal) | {g.goal}:
                assert {lv[q] for q in g.parents[i]} == {lv[i] - 1}


def test_same_seed_same_book_and_seeds_differ():
    G._book.cache_clear()  # build twice for real, not from the cache
    a = G.generated_book({"seed": 7, "depth": 5})
    G._book.cache_clear()
    b = G.generated_book({"seed": 7, "depth": 5})
    assert a is not b and a == b and a.to_dict() == b.to_dict()
    # through the spec as every command reads it (parameter order does not matter)
    assert world_args("generated:seed=7,depth=5")[1] == world_args("generated:depth=5,seed=7")[1] == a
    shapes = set()
    for seed in range(50):
        d = G.generated_book({"seed": seed}).to_dict()
        del d["name"], d["description"]  # these name the seed itself
        shapes.add(json.dumps(d, sort_keys=True))
    assert len(shapes) == 50
    assert G.generated_book({"seed": 7}) != G.generated_book({"seed": 7, "shared": 3})


def test_development_and_evaluation_families_are_disjoint():
    dev = set(G.DEVELOPMENT_SEEDS)
    assert dev == set(range(1000))
    specs = [parse_env_spec(s) for s in G.EVALUATION_FAMILY]
    assert len(specs) >= 40 and len(set(G.EVALUATION_FAMILY)) == len(G.EVALUATION_FAMILY)
    eval_seeds = {s.params["seed"] for s in specs}
    assert all(s.kind == "generated" for s in specs) and not eval_seeds & dev and min(eval_seeds) >= 1000
    assert {G.family_of(s) for s in dev} == {"development"} and {G.family_of(s) for s in eval_seeds} == {"evaluation"}
    # every evaluation world is a distinct valid world at the default parameters
    books = [world_args(s)[1] for s in G.EVALUATION_FAMILY]
    assert len({json.dumps(b.to_dict()["recipes"]) for b in books}) == len(books)
    for b in books[:10]:
        assert_valid(b, 4, 6, 2)


@pytest.mark.parametrize("spec, needle", [
    ("generated:depth=3", "needs seed"),
    ("generated:seed=1,depth=0", "depth=0 is out of range (1..8)"),
    ("generated:seed=1,depth=9", "depth=9 is out of range (1..8)"),
    ("generated:seed=-1", "seed=-1 is out of range"),
    ("generated:seed=abc", "seed must be an integer"),
    ("generated:seed=1.5", "seed must be an integer"),
    ("generated:seed=1,or_frac=1.5", "or_frac=1.5 is out of range [0, 1]"),
    ("generated:seed=1,or_frac=nan", "or_frac=nan is out of range"),
    ("generated:seed=1,shared=7", "shared=7 is more than distractors=6"),
    ("generated:seed=1,roots=1", "need at least 2 roots"),
    ("generated:seed=1,roots=16,stations=8,grid=5", "do not fit in the 9 free cells"),
    ("generated:seed=1,twins=4,depth=1,distractors=2,shared=0", "twins=4 needs as many crafted items"),
    ("generated:seed=1,size=3", "unknown option 'size' for generated; valid: seed, depth"),
])
def test_bad_parameters_are_refused_with_the_reason(spec, needle, tmp_path, capsys):
    with pytest.raises(ValueError, match=None) as e:
        ground_truth_graph(spec)
    assert needle in str(e.value)
    # the command line says the same in one line, exit 2, and writes nothing
    out = tmp_path / "g.json"
    assert main(["graph", "--env", spec, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and not out.exists()


def test_spec_options_and_the_world_it_builds():
    world = make_batched("generated:seed=3,depth=3,max_steps=40", num_envs=4, seed=0)
    assert isinstance(world, BatchedCraftingWorld)  # the same kind of world recipes:PATH gives
    book = G.generated_book({"seed": 3, "depth": 3}, max_steps=40)
    assert world.book == book and world.max_steps == 40 and book.max_steps == 40
    # another item as the final goal, as in every crafting world
    other = book.items[0] if book.items[0] != book.goal else book.items[1]
    assert ground_truth_graph(f"generated:seed=3,depth=3,goal={other}").goal_name == other
    assert str(parse_env_spec("generated:seed=3,depth=3")) == "generated:seed=3,depth=3"
    assert G.spec_string({"seed": 3, "depth": 4, "or_frac": 0.5}) == "generated:seed=3,or_frac=0.5"


def test_hrc_graph_writes_the_truth_and_a_readable_recipe_book(tmp_path, capsys):
    graph_file, book_file = tmp_path / "g.json", tmp_path / "book.json"
    assert main(["graph", "--env", "generated:seed=5", "--out", str(graph_file), "--recipes-out", str(book_file)]) == 0
    printed = capsys.readouterr().out
    book = load_recipe_book(book_file)
    assert book == G.generated_book({"seed": 5})
    # the truth graph holds the goal's ancestry and the distractors; the printout names both
    truth = json.loads(graph_file.read_text())
    names = {n["id"] if "id" in n else n.get("name") for n in truth["nodes"]}
    assert set(book.items) <= names
    s = structure(book)
    assert "its ancestry: " + ", ".join(sorted(s["anc"])) in printed
    assert all(d in printed for d in s["off"])
    # the written book is a world of its own: recipes:PATH has the same truth
    assert ground_truth_graph(f"recipes:{book_file}").to_dict() == ground_truth_graph("generated:seed=5").to_dict()
    # a synthetic world has no book: refused before anything is written
    assert main(["graph", "--env", "tree:b=2,d=2", "--out", str(tmp_path / "t.json"),
                 "--recipes-out", str(tmp_path / "t_book.json")]) == 2
    assert "no recipe book" in capsys.readouterr().err and not (tmp_path / "t.json").exists()


def test_app_rebuilds_a_generated_run_without_files():
    # why: uploaded and shipped runs are rebuilt from their env spec; a generated spec names no file
    from app.runs import LoadedRun, true_graph_of

    import pandas as pd

    run = LoadedRun("gen", [], pd.DataFrame(), {"config": {"env": "generated:seed=11"}})
    assert true_graph_of(run).to_dict() == ground_truth_graph("generated:seed=11").to_dict()


def test_engine_smoke_run_on_a_generated_world_writes_its_run_files(tmp_path):
    out = tmp_path / "run"
    argv = ["run", "--env", "generated:seed=2,depth=2,distractors=2,shared=1,roots=3", "--discovery", "oracle",
            "--rule", "hybrid", "--seed", "0", "--budget", "2500", "--quiet", "--out", str(out),
            "--set", "num_envs=16", "--set", "samples_per_iteration=16", "--set", "delta=10",
            "--set", "attempts_per_iteration=50", "--set", "train_chunk_attempts=25", "--set", "eval_episodes=16",
            "--set", "ranking.rollouts=16", "--set", "policy.replay_capacity=5000"]
    assert main(argv) == 0
    for name in ("events.jsonl", "curve.csv", "summary.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["finished"] and summary["config"]["env"].startswith("generated:seed=2")
    kinds = [json.loads(line)["kind"] for line in (out / "events.jsonl").read_text().splitlines()]
    assert kinds[0] == "InterventionSampled" and kinds[-1] == "Finished"
