"""Property-based fuzz test of every loader: whatever the input, a loader returns a
valid result or raises a clean error (ValueError, of which GraphError, RunError and UploadError
are subclasses, with a message); never another exception, never a traceback.

Inputs are generated two ways: structured (valid files with random edits at random places,
which reach deep into the validation) and raw (random JSON, bytes, text). Loaders covered:
graph files (JSON, GraphML, DOT), recipe books, npz transition files, checkpoints, run zips
and run folders, environment spec strings, ``--set`` and ``--config``.

Case count: :data:`CASES` (the sum of every test's ``max_examples``; at least 1,000). The
tests are derandomized (same cases every run, as CI needs); run with
``HRC_FUZZ_RANDOM=1`` to explore new cases.
"""

from __future__ import annotations

import argparse
import atexit
import copy
import io
import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import hrc.limits as limits
from hrc.discovery.data import NPZ_KEYS, TransitionData, load_npz
from hrc.envs.recipes import builtin_book, recipe_book_from_bytes, recipe_book_from_json
from hrc.envs.specs import VALID_KEYS, ground_truth_graph, parse_env_spec, world_args
from hrc.graphs import load_graph, save_graph, tree_graph
from hrc.graphs.io import graph_from_json

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {
    "graph_json": 150, "graph_json_raw": 60, "graphml": 120, "dot": 30, "recipes": 170, "recipes_raw": 50,
    "npz_arrays": 120, "npz_bytes": 60, "checkpoint": 70, "checkpoint_values": 25, "run_zip": 100, "run_dir": 60, "spec": 250,
    "set": 140, "config": 80,
}
CASES = sum(EXAMPLES.values())
"""Generated cases in all: 1,485, every one of which must give a clean error or a valid result.
Eight explicit @example cases (inputs that once gave tracebacks) run besides."""
assert CASES >= 1000
RANDOM = os.environ.get("HRC_FUZZ_RANDOM", "") not in ("", "0")


def fuzz(name: str):
    return settings(max_examples=EXAMPLES[name], deadline=None, derandomize=not RANDOM, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


def clean(fn, *args, **kwargs):
    """Call a loader: a result, or a ValueError with a message; anything else fails the test."""
    try:
        return fn(*args, **kwargs)
    except ValueError as e:
        assert str(e).strip(), f"{type(e).__name__} without a message"
        return None


_WORK = Path(tempfile.mkdtemp(prefix="hrc-fuzz-"))
atexit.register(shutil.rmtree, _WORK, True)  # also when the module is only collected


def scratch(name: str) -> Path:
    return _WORK / name


# ---------------------------------------------------------------- generic generators
SCALARS = (st.none() | st.booleans() | st.integers(-3, 40) | st.integers() | st.floats(allow_nan=True)
           | st.text(max_size=12) | st.sampled_from(["A", "and", "or", "goal", "x0", "x1", "wood", "iron", ""]))
DEEP_TEXT = st.integers(1, 20_000).map(lambda k: "[" * k + "]" * k) | st.integers(1, 20_000).map(
    lambda k: '{"a":' * k + "1" + "}" * k)
"""Nesting past any recursion limit (a RecursionError without the depth check)."""
JSON = st.recursive(SCALARS, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
                    max_leaves=20)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:6]):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw, base):
    """A deep copy of ``base`` with 1-3 edits: a value replaced, a key or item deleted, a list item duplicated."""
    obj = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(obj) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = obj
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "duplicate"]))
        if op == "replace":
            parent[key] = draw(JSON)
        elif op == "delete":
            del parent[key]
        elif isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        else:
            parent[draw(st.text(max_size=6))] = copy.deepcopy(parent[key])
    return obj


@st.composite
def edited_text(draw, base: str, tokens: list[str]):
    """``base`` with 1-4 character-level edits (cut, insert a token, truncate)."""
    s = base
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(s)))
        op = draw(st.sampled_from(["cut", "insert", "truncate"]))
        if op == "cut":
            s = s[:i] + s[i + draw(st.integers(1, 40)):]
        elif op == "insert":
            s = s[:i] + draw(st.sampled_from(tokens) | st.text(max_size=8)) + s[i:]
        else:
            s = s[:i]
    return s


# ---------------------------------------------------------------- graph files
GRAPH = tree_graph(2, 3).to_dict()


@fuzz("graph_json")
@given(mutated(GRAPH))
def test_graph_json_files(data):
    f = scratch("g.json")
    f.write_text(json.dumps(data), encoding="utf-8")
    g = clean(load_graph, f)
    if g is not None:  # a valid result is a valid graph: acyclic, every node reachable
        assert g.n >= 1 and len(g.topological_order) == g.n and not g.unreachable()


@fuzz("graph_json_raw")
@given(JSON | st.binary(max_size=200).map(lambda b: {"raw": b.hex()}) | DEEP_TEXT)
def test_graph_json_raw(data):
    if not isinstance(data, str) or not data.startswith(("[", "{")):
        clean(graph_from_json, data, "fuzz")
    f = scratch("raw.json")
    f.write_text(data if isinstance(data, str) and data.startswith(("[", "{")) else json.dumps(data),
                 encoding="utf-8")
    clean(load_graph, f)


save_graph(tree_graph(2, 3), scratch("base.graphml"))
GRAPHML = scratch("base.graphml").read_text(encoding="utf-8")
GRAPHML_TOKENS = ['edgedefault="undirected"', '<node id="A"/>', '<edge source="x1" target="x0"/>', "<graph>",
                  '<data key="d0">or</data>', '<!DOCTYPE x [<!ENTITY a "aaaa">]>', "&a;", "\x00", "</graphml>",
                  '<node id="x9"/>', '<key id="d9" for="node" attr.name="type" attr.type="int"/>']


@fuzz("graphml")
@given(edited_text(GRAPHML, GRAPHML_TOKENS))
def test_graphml_files(text):
    f = scratch("g.graphml")
    f.write_bytes(text.encode("utf-8", "surrogatepass"))
    clean(load_graph, f)


@fuzz("dot")
@given(edited_text(open(save_graph(tree_graph(2, 2), scratch("base.dot"))).read(), ["->", "{", "}", '"A"']))
def test_dot_files(text):
    # DOT is written, not read: refused by name, and the same text under .json is invalid JSON
    f = scratch("g.dot")
    f.write_text(text, encoding="utf-8")
    assert clean(load_graph, f) is None
    j = scratch("dot.json")
    j.write_text(text, encoding="utf-8")
    clean(load_graph, j)


# ---------------------------------------------------------------- recipe books
BOOK = builtin_book("minicraft").to_dict()


@fuzz("recipes")
@given(mutated(BOOK))
def test_recipe_books(data):
    book = clean(recipe_book_from_json, data, "fuzz book")
    if book is not None:  # a valid book derives a valid graph for every goal
        for goal in book.items:
            assert book.subgoal_graph(goal).goal_name == goal


@fuzz("recipes_raw")
@given(st.binary(max_size=300) | JSON.map(lambda d: json.dumps(d).encode()) | DEEP_TEXT.map(str.encode))
def test_recipe_book_bytes(raw):
    clean(recipe_book_from_bytes, raw, "fuzz book")


# ---------------------------------------------------------------- npz transition files
DTYPES = st.sampled_from(["u1", "i8", "f4", "f8", "?", "U3", "S2", "c8", "m8"])


@st.composite
def npz_arrays(draw):
    arrays = {}
    for key in NPZ_KEYS:
        if draw(st.integers(0, 9)) == 0:
            continue  # a missing array
        ndim = draw(st.integers(0, 3))
        shape = tuple(draw(st.lists(st.integers(0, 4), min_size=ndim, max_size=ndim)))
        dtype = np.dtype(draw(DTYPES))
        values = draw(st.lists(st.integers(-2, 3), min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
        arrays[key] = np.array(values).astype(dtype).reshape(shape) if values or shape else np.zeros(shape, dtype)
    if draw(st.booleans()):  # a well-formed core, so validation reaches the names and indices
        n = draw(st.integers(1, 3))
        rows = draw(st.integers(1, 5))
        arrays["X_t"] = np.array(draw(st.lists(st.integers(0, 1), min_size=rows * n, max_size=rows * n))).reshape(rows, n)
        arrays["X_next"] = arrays["X_t"].copy()
        arrays["action"] = np.zeros(rows, dtype=np.int64)
    return arrays


@fuzz("npz_arrays")
@given(npz_arrays())
def test_npz_arrays(arrays):
    f = scratch("d.npz")
    np.savez(f, **arrays)
    d = clean(load_npz, f)
    if d is not None:
        assert isinstance(d, TransitionData) and d.x_t.shape == d.x_next.shape and len(d) > 0


_VALID = scratch("valid.npz")
TransitionData(np.eye(3, dtype=np.uint8), np.ones((3, 3), dtype=np.uint8), np.arange(3), frozenset({1}),
               ("a", "b", "c")).save_npz(_VALID)
NPZ_BYTES = _VALID.read_bytes()


@st.composite
def flipped(draw, base: bytes):
    b = bytearray(base)
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(b) - 1))
        b[i] = draw(st.integers(0, 255))
    if draw(st.booleans()):
        b = b[:draw(st.integers(0, len(b)))]
    return bytes(b)


@fuzz("npz_bytes")
@given(flipped(NPZ_BYTES))
def test_npz_bytes(raw):
    f = scratch("flip.npz")
    f.write_bytes(raw)
    clean(load_npz, f)


# ---------------------------------------------------------------- checkpoints
_CHECKPOINT: dict = {}


def checkpoint() -> Path:
    """A real checkpoint of a tiny run (built once)."""
    if "path" not in _CHECKPOINT:
        from hrc.engine import HRCConfig, HRCEngine
        from hrc.engine.config import RankingConfig

        eng = HRCEngine(HRCConfig(env="tree:b=2,d=2", discovery="oracle", num_envs=4, samples_per_iteration=4,
                                  eval_episodes=4, ranking=RankingConfig(rollouts=8), attempts_per_iteration=16,
                                  train_chunk_attempts=8, seed=0))
        for _ in range(3):
            eng.step()
        eng.save(scratch("ck-base"))
        _CHECKPOINT["path"] = next(scratch("ck-base").rglob("state.json")).parent
    return _CHECKPOINT["path"]


@st.composite
def checkpoint_edit(draw):
    base = checkpoint()
    target = draw(st.sampled_from(["state.json", "arrays.npz", "torch.pt", "events.jsonl"]))
    raw = (base / target).read_bytes()
    if target == "state.json" and draw(st.booleans()):  # the configuration and version, edited
        state = json.loads(raw)
        top = {k: state[k] for k in ("version", "config") if k in state}
        edit = draw(mutated(top))
        state.update(edit)
        for k in set(top) - set(edit):
            state.pop(k, None)
        return target, json.dumps(state).encode()
    return target, draw(flipped(raw))


def _load_checkpoint_copy(target: str, raw: bytes):
    from hrc.engine import HRCEngine

    d = scratch("ck")
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(checkpoint(), d)
    (d / target).write_bytes(raw)
    return clean(HRCEngine.load, d)


@fuzz("checkpoint")
@given(checkpoint_edit())
def test_checkpoints(edit):
    eng = _load_checkpoint_copy(*edit)
    if eng is not None:
        assert eng.state.phase in PHASES


PHASES = ("choose", "sample", "discover", "train", "evaluate", "finish", "done")
STATE_KEYS = ("phase", "iteration", "intervened", "controllable", "hierarchy", "reachable", "set_aside", "stats",
              "g_costs", "plan", "probes", "rng", "edges", "trained_order", "success")


@fuzz("checkpoint_values")
@given(st.sampled_from(STATE_KEYS), JSON)
def test_checkpoint_values(key, value):
    state = json.loads((checkpoint() / "state.json").read_text())
    state[key] = value
    eng = _load_checkpoint_copy("state.json", json.dumps(state).encode())
    if eng is not None:  # what loads must be a state the engine can step from
        assert eng.state.phase in PHASES
        if eng.state.phase != "done":
            clean(eng.step)


# ---------------------------------------------------------------- run zips and run folders
RUN = ROOT / "assets" / "runs" / "tree-hybrid"
RUN_FILES = {name: (RUN / name).read_bytes() for name in ("events.jsonl", "curve.csv", "summary.json")}


def _short(raw: bytes, lines: int = 12) -> bytes:
    return b"\n".join(raw.splitlines()[:lines]) + b"\n"


@st.composite
def run_zip(draw):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, raw in RUN_FILES.items():
            if draw(st.integers(0, 7)) == 0:
                continue
            raw = _short(raw) if name == "events.jsonl" else raw
            if draw(st.integers(0, 2)) == 0:
                raw = draw(flipped(raw))
            member = draw(st.sampled_from([name, f"run/{name}", f"a/b/{name}", f"../{name}", f"/{name}",
                                           f"c:{name}"]))
            z.writestr(member, raw)
    raw = buf.getvalue()
    return draw(flipped(raw)) if draw(st.integers(0, 4)) == 0 else raw


@fuzz("run_zip")
@given(run_zip())
def test_run_zips(raw):
    from app.runs import load_run_zip

    tempfile.tempdir = str(_WORK)  # the loader's temporary folders land in (and leave with) the scratch folder
    try:
        clean(load_run_zip, raw, "fuzz.zip")
    finally:
        tempfile.tempdir = None


@fuzz("run_dir")
@given(st.sampled_from(sorted(RUN_FILES)), st.data())
def test_run_folders(target, data):
    from hrc.engine.runs import load_run

    d = scratch("run")
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    for name, raw in RUN_FILES.items():
        (d / name).write_bytes(_short(raw, 30) if name == "events.jsonl" else raw)
    raw = (d / target).read_bytes()
    if target != "curve.csv" and data.draw(st.booleans()):
        lines = raw.decode().splitlines()
        k = data.draw(st.integers(0, len(lines) - 1))
        lines[k] = data.draw(st.builds(json.dumps, mutated(json.loads(lines[k])) | JSON) | DEEP_TEXT)
        raw = "\n".join(lines).encode() + b"\n"
    else:
        raw = data.draw(flipped(raw))
    (d / target).write_bytes(raw)
    clean(load_run, d, allow_partial=data.draw(st.booleans()))


# ---------------------------------------------------------------- spec strings
VALUES = (st.integers(-3, 12).map(str) | st.sampled_from(["abc", "1.5", "nan", "inf", "-0", "", "1e400", "10" * 30,
                                                          "1000000", "0.5", "and", "or", "mixed", "x3", "full",
                                                          "task", "iron", "wood", "true"]))
CONFUSING = ["abc", "1.5", "nan", "inf", "-1", "0", "1e400", "true", "10" * 30, "x3", "-0.0"]
"""Values of the wrong type or range for most keys (a TypeError without the type check: seed=abc)."""
KEYS = st.sampled_from(["b", "d", "n", "c", "seed", "types", "goal", "noise", "false", "max_steps", "layout",
                        "counts", "path", "x", "B"])


@st.composite
def spec_string(draw):
    if draw(st.integers(0, 4)) == 0:
        return draw(st.text(alphabet="minecraftreesgph:,=-.0123456789/ ", max_size=40))
    kind = draw(st.sampled_from(["minecraft", "minicraft", "tree", "semi-er", "graph", "recipes", "Tree", "foo"]))
    parts = []
    if kind in ("graph", "recipes"):
        parts.append(draw(st.sampled_from([str(scratch("base.graphml")), str(_VALID), "missing.json",
                                           str(ROOT / "hrc" / "data" / "minicraft.json"), ""])))
    required = {"tree": ("b", "d"), "semi-er": ("n", "c"), "Tree": ("b", "d")}.get(kind, ())
    for key in required:  # mostly present and small, so the options after them are reached
        if draw(st.integers(0, 4)):
            parts.append(f"{key}={draw(st.sampled_from(['0.5', '1.0'] if key == 'c' else ['2', '3']))}")
    own_keys = [k for k in VALID_KEYS.get(kind.lower(), ()) if k not in ("path", "counts", "false_rate",
                                                                          "graph_seed")]
    for _ in range(draw(st.integers(0, 3))):
        key = draw(st.sampled_from(own_keys)) if own_keys and draw(st.integers(0, 3)) else draw(KEYS)
        value = draw(st.sampled_from(CONFUSING) if draw(st.booleans()) else VALUES)
        parts.append(f"{key}={value}" if draw(st.integers(0, 5)) else draw(st.text(max_size=5)))
    sep = draw(st.sampled_from([":", ":", ","]))
    return kind + (sep + ",".join(parts) if parts else "")


@fuzz("spec")
@given(spec_string(), st.none() | st.sampled_from(["iron", "x1", "gold ore", "nope"]))
@example("tree:b=3,d=3,seed=abc", None)  # known hard inputs, always among the cases
@example("semi-er:n=5,c=0.5,seed=1.5", None)
@example("tree:b=2,d=14", None)
@example("minecraft,goal=diamond", None)
@example("tree:b=2,d=2,max_steps=abc", "x1")
def test_spec_strings(spec, goal):
    es = clean(parse_env_spec, spec)
    if es is None:
        return
    if clean(world_args, spec, goal=goal) is not None:
        g = clean(ground_truth_graph, spec, goal=goal)
        assert g is None or g.n <= limits.MAX_GRAPH_NODES


# ---------------------------------------------------------------- --set and --config
def _args(**kw) -> argparse.Namespace:
    base = dict(config=None, set=[], env=None, goal=None, rule=None, discovery=None, seed=None, budget=None,
                layout=None)
    base.update(kw)
    return argparse.Namespace(**base)


def _fields():
    from dataclasses import fields

    from hrc.engine.config import GROUPS, HRCConfig

    return [f.name for f in fields(HRCConfig)] + [f"{g}.{f.name}" for g, cls in GROUPS.items() for f in fields(cls)]


SET_VALUES = st.one_of(
    st.sampled_from(["true", "false", "null", "nan", "NaN", "Infinity", "-Infinity", "1e999", "[]", "{}", "[1,2]",
                     '"x"', "0", "-1", "1.5", "64", "0.5", "abc", "", "[" * 3000, "9" * 5000, "2000000",
                     "1000000000000000"]),
    st.integers().map(str), st.floats().map(str), st.text(max_size=10))


@fuzz("set")
@given(st.lists(st.tuples(st.sampled_from(_fields() + ["nope", "policy.nope", "policy", ""]), SET_VALUES),
                min_size=1, max_size=3),
       st.lists(st.text(max_size=12), max_size=1))
@example([("budget", "true")], [])  # never a run with budget 1
@example([("policy.lr", "nan")], [])  # never a TypeError
@example([("policy.lr", "NaN")], [])
def test_set_options(pairs, junk):
    from hrc.engine.cli import build_config

    items = [f"{k}={v}" for k, v in pairs] + junk
    cfg = clean(build_config, _args(set=items))
    if cfg is not None:
        cfg.validate()  # a returned configuration is a valid one, each value of its setting's type
        for name, value in cfg.to_dict().items():
            assert not isinstance(value, bool) or name in ("hindsight", "mask_self_by_type"), (name, value)


@fuzz("config")
@given(st.dictionaries(st.sampled_from(_fields()[:12] + ["policy", "nope"]), JSON, max_size=4)
       | JSON | st.binary(max_size=80).map(lambda b: b.hex()) | DEEP_TEXT)
def test_config_files(data):
    from hrc.engine.cli import build_config

    f = scratch("c.json")
    if isinstance(data, dict) and "policy" in data and not isinstance(data["policy"], dict):
        data = dict(data, policy={"lr": data["policy"]})
    f.write_text(json.dumps(data) if not isinstance(data, str) else data, encoding="utf-8")
    cfg = clean(build_config, _args(config=str(f)))
    if cfg is not None:
        cfg.validate()
