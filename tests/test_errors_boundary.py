"""Every bad input is one line and exit 2, every
bound lives in hrc.limits and is stated in its error, and `import hrc` registers the Gymnasium ids.

Each test pins one input that must never crash, hang or be accepted silently; its comment names it."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import hrc.limits as limits
from hrc.cli import main
from hrc.discovery.data import TransitionData, load_npz
from hrc.graphs import GraphError, load_graph, save_graph, semi_er_graph, tree_graph

ROOT = Path(__file__).resolve().parents[1]
DEEP = "[" * 100_000 + "]" * 100_000  # a RecursionError in json.loads without the depth check


def run_cli(capsys, *argv) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


def assert_one_line(code: int, err: str, *needles: str, exit_code: int = 2) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == exit_code, err
    assert len(lines) == 1, err  # one line, no traceback
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], lines[0]


# ---------------------------------------------------------------- one line, never a traceback
@pytest.mark.parametrize("kind", ["graph", "recipes"])
def test_deeply_nested_json_in_env_files_is_one_line(tmp_path, capsys, kind):
    # deeply nested JSON in graph: and recipes: files: one line, never a RecursionError
    f = tmp_path / "deep.json"
    f.write_text(DEEP)
    code, err = run_cli(capsys, "graph", "--env", f"{kind}:{f}", "--out", str(tmp_path / "o.json"))
    assert_one_line(code, err, "deep.json", f"{limits.MAX_JSON_DEPTH} levels")


def test_deeply_nested_json_in_config_and_truth(tmp_path, capsys):
    # the same for deeply nested JSON in --config and --truth
    f = tmp_path / "deep.json"
    f.write_text(DEEP)
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--config", str(f), "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "--config", "levels")
    assert not (tmp_path / "r").exists()  # refused before anything is written
    data = tmp_path / "d.npz"
    TransitionData(np.zeros((4, 2)), np.ones((4, 2)), np.zeros(4, dtype=int), frozenset(), ("a", "b")).save_npz(data)
    code, err = run_cli(capsys, "discover", "--data", str(data), "--truth", str(f))
    assert_one_line(code, err, "deep.json", "levels")


def test_deeply_nested_upload_is_an_upload_error(tmp_path):
    # ... and in app uploads
    from app.screens.explore_settings import UploadError, validate_upload

    with pytest.raises(UploadError, match="levels deep"):
        validate_upload("deep.json", DEEP.encode(), folder=str(tmp_path))


def test_tree_seed_that_is_not_a_number(tmp_path, capsys):
    # tree:b=3,d=3,seed=abc: one line, never a TypeError
    code, err = run_cli(capsys, "graph", "--env", "tree:b=3,d=3,seed=abc", "--out", str(tmp_path / "o.json"))
    assert_one_line(code, err, "seed", "'abc'")


@pytest.mark.parametrize("value", ["nan", "NaN", "Infinity", "[1]", "\"0.1\""])
def test_set_policy_lr_not_a_finite_number(tmp_path, capsys, value):
    # --set policy.lr=nan: one line, never a TypeError; NaN and infinities are refused
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--set", f"policy.lr={value}",
                        "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "policy.lr", "finite number")


def test_config_holding_a_list(tmp_path, capsys):
    # --config holding a list: one line, never a TypeError
    f = tmp_path / "c.json"
    f.write_text("[1, 2]")
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--config", str(f), "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "c.json", "JSON object")
    f.write_text('{"policy": [1]}')
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--config", str(f), "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "policy")


def test_set_budget_true_is_refused(tmp_path, capsys):
    # --set budget=true is refused, never run silently with budget 1
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--set", "budget=true", "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "budget", "integer", "True")


def test_config_built_in_python_is_type_checked_too():
    # the library path: HRCConfig(budget=True) fails validation too (True is an int, yet no budget)
    from hrc.engine import HRCConfig
    from hrc.policies.config import PolicyConfig

    with pytest.raises(ValueError, match="budget must be an integer, got True"):
        HRCConfig(budget=True).validate()
    with pytest.raises(ValueError, match="policy.lr must be a finite number"):
        HRCConfig(policy=PolicyConfig(lr=float("inf"))).validate()
    HRCConfig().validate()  # the defaults pass


@pytest.mark.parametrize("value", ["-1", "0"])
def test_max_probes_must_be_positive(tmp_path, capsys, value):
    # --max-probes below 1 is refused
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--max-probes", value, "--out", str(tmp_path / "r"))
    assert_one_line(code, err, "--max-probes", "≥ 1")


def test_unwritable_or_full_out_is_one_line(tmp_path, capsys, monkeypatch):
    # every unwritable or full --out: one line, never an OSError traceback
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, err = run_cli(capsys, "graph", "--env", "minicraft", "--out", str(blocker / "sub" / "g.json"))
    assert_one_line(code, err, str(blocker))
    if Path("/proc/self/fd").is_dir():  # a full disk: ENOSPC on every write into tmp_path
        real_write = os.write

        def full_disk(fd, data):
            if os.readlink(f"/proc/self/fd/{fd}").startswith(str(tmp_path)):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return real_write(fd, data)

        monkeypatch.setattr(os, "write", full_disk)
        full = tmp_path / "full.json"
        code, err = run_cli(capsys, "graph", "--env", "minicraft", "--out", str(full))
        assert_one_line(code, err, "full.json", "no space left")
        code, err = run_cli(capsys, "discover", "--env", "minicraft", "--samples", "2", "--num-envs", "2",
                            "--out", str(full))
        assert_one_line(code, err, "full.json", "no space left")


# ---------------------------------------------------------------- the boundary itself
def test_unexpected_error_says_so_and_points_to_debug(monkeypatch, capsys):
    import hrc.envs.cli as envs_cli

    def broken(args):
        raise TypeError("a defect of ours")

    monkeypatch.setattr(envs_cli, "cmd_envs", broken)
    code, err = run_cli(capsys, "envs")
    assert_one_line(code, err, "unexpected error", "TypeError", "--debug", exit_code=1)
    with pytest.raises(TypeError):  # --debug, before or after the command: the traceback
        main(["envs", "--debug"])
    with pytest.raises(TypeError):
        main(["--debug", "envs"])


@pytest.mark.parametrize("argv,needle", [(["run", "--seed", "abc"], "--seed: invalid int value"),
                                          (["nope"], "invalid choice"), ([], "required")])
def test_usage_errors_are_one_line(capsys, argv, needle):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert_one_line(e.value.code, capsys.readouterr().err, needle, "--help")


def test_multi_line_messages_are_joined(monkeypatch, capsys):
    import hrc.envs.cli as envs_cli

    monkeypatch.setattr(envs_cli, "cmd_envs", lambda args: (_ for _ in ()).throw(ValueError("one\ntwo")))
    code, err = run_cli(capsys, "envs")
    assert_one_line(code, err, "one two")


def test_the_engine_module_entry_uses_the_same_boundary(tmp_path, capsys):
    from hrc.engine.cli import main as engine_main

    code = engine_main(["run", "--env", "minicraft", "--set", "budget=true", "--out", str(tmp_path / "r")])
    assert code == 2 and "budget" in capsys.readouterr().err


# ---------------------------------------------------------------- bounds, one place, stated
@pytest.mark.parametrize("argv,needle", [
    (["discover", "--env", "minicraft", "--num-envs", "100000000"], f"limit is {limits.MAX_NUM_ENVS:,}"),
    (["discover", "--env", "minicraft", "--delta", "1000000000"], f"limit is {limits.MAX_DELTA:,}"),
    (["discover", "--env", "minicraft", "--samples", "1000000000"], f"limit is {limits.MAX_SAMPLES:,}"),
    (["graph", "--env", "tree:b=2,d=14", "--out", "x.json"], f"limit is {limits.MAX_GRAPH_NODES:,}"),
    (["graph", "--env", "tree:b=1,d=100", "--out", "x.json"], f"limit {limits.MAX_TREE_DEPTH}"),
    (["graph", "--env", "tree:b=100000000,d=3", "--out", "x.json"], f"{limits.MAX_GRAPH_NODES:,}"),
    (["graph", "--env", "semi-er:n=100000,c=0.5", "--out", "x.json"], f"limit {limits.MAX_GRAPH_NODES:,}"),
    (["graph", "--env", "tree:b=2,d=3,max_steps=1000000000", "--out", "x.json"],
     f"limit is {limits.MAX_EPISODE_STEPS:,}"),
])
def test_upper_bounds_are_refused_with_the_bound(tmp_path, capsys, monkeypatch, argv, needle):
    # without bounds --num-envs 100000000, --delta 1000000000 and tree:b=2,d=14 run for minutes and
    # hrc graph --env semi-er:n=100000 for about 4 min: each is refused at once
    monkeypatch.chdir(tmp_path)
    code, err = run_cli(capsys, *argv)
    assert_one_line(code, err, needle)
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("setting,limit", [("num_envs", limits.MAX_NUM_ENVS), ("delta", limits.MAX_DELTA),
                                           ("ranking.max_enumerate", limits.MAX_RANK_ENUMERATE),
                                           ("recovery.empty_delta", limits.MAX_EPISODE_STEPS),
                                           ("policy.replay_capacity", limits.MAX_REPLAY_CAPACITY)])
def test_run_settings_have_the_same_bounds(tmp_path, capsys, setting, limit):
    code, err = run_cli(capsys, "run", "--env", "minicraft", "--set", f"{setting}={limit + 1}",
                        "--out", str(tmp_path / "r"))
    assert_one_line(code, err, setting, f"limit is {limit:,}")


@pytest.mark.slow  # about 6 s: generates, writes and reads a 10,000-node graph
def test_the_largest_generated_graph_is_readable_by_graph_spec(tmp_path, capsys):
    # hrc graph never writes a file that graph: then refuses (a 41 MB file against the 20 MiB limit)
    n = limits.MAX_GRAPH_NODES
    g = semi_er_graph(n, 1.0, seed=0)  # the densest family at the largest size
    for ext in (".json", ".graphml"):
        path = save_graph(g, tmp_path / f"big{ext}")
        assert path.stat().st_size <= limits.MAX_GRAPH_FILE_BYTES
    back = load_graph(tmp_path / "big.json")
    assert back.n == n and back.edges == g.edges


def test_hrc_graph_never_writes_a_file_graph_spec_refuses(tmp_path, monkeypatch):
    # the writer checks the reader's bound before writing (here made small to show it)
    import hrc.graphs.io as gio

    monkeypatch.setattr(gio, "MAX_GRAPH_FILE_BYTES", 1000)
    with pytest.raises(GraphError, match="read up to 1,000 bytes"):
        save_graph(tree_graph(3, 4), tmp_path / "t.json")
    assert not (tmp_path / "t.json").exists()


def test_graph_file_node_bound(tmp_path):
    nodes = [{"id": "A"}] + [{"id": f"x{i}"} for i in range(limits.MAX_GRAPH_NODES + 1)]
    edges = [{"source": "A", "target": f"x{i}"} for i in range(limits.MAX_GRAPH_NODES + 1)]
    f = tmp_path / "g.json"
    f.write_text(json.dumps({"graph": {"goal": "x0"}, "nodes": nodes, "edges": edges}))
    with pytest.raises(GraphError, match=f"limit is {limits.MAX_GRAPH_NODES:,}"):
        load_graph(f)


# ---------------------------------------------------------------- npz decompressed size
def _npz_with_zeros(path: Path, nbytes: int) -> None:
    n = 2
    rows = nbytes // (2 * n)
    x = np.zeros((rows, n), dtype=np.uint8)
    np.savez_compressed(path, X_t=x, X_next=x, action=np.zeros(rows, dtype=np.uint8),
                        intervened=np.zeros(0, dtype=np.int64), names=np.array(["a", "b"]))


def test_npz_bomb_is_refused_before_decompression(tmp_path, monkeypatch, capsys):
    # a 3 MB file that expands to 3 GiB is refused before decompression (unbounded, hrc discover --data
    # reaches 6.4 GB and a MemoryError).
    # The same file shape, 1,000x smaller: the bound is lowered so the test stays fast.
    monkeypatch.setattr(limits, "MAX_NPZ_DECOMPRESSED_BYTES", 2 * limits.MiB)
    f = tmp_path / "bomb.npz"
    _npz_with_zeros(f, 3 * limits.MiB)
    assert f.stat().st_size < 100_000  # small on disk
    with pytest.raises(ValueError, match="decompresses to .* the limit is 2,097,152"):
        load_npz(f)
    code, err = run_cli(capsys, "discover", "--data", str(f))
    assert_one_line(code, err, "bomb.npz", "decompresses")


def test_npz_header_claiming_a_huge_shape_is_refused(tmp_path):
    # a header may describe far more bytes than the member holds; numpy would allocate the shape first
    from numpy.lib import format as npformat
    import io

    buf = io.BytesIO()
    npformat.write_array_header_1_0(buf, {"descr": "|u1", "fortran_order": False, "shape": (10**9, 22)})
    buf.write(b"\0" * 64)
    f = tmp_path / "liar.npz"
    with zipfile.ZipFile(f, "w") as z:
        z.writestr("X_t.npy", buf.getvalue())
    with pytest.raises(ValueError, match="claims shape"):
        load_npz(f)


def _rewrite_manifest(folder: Path) -> None:
    """Record the files' current sizes and checksums in state.json, as a complete save would."""
    import hashlib
    import json

    state = json.loads((folder / "state.json").read_text())
    for name, rec in state.get("files", {}).items():
        raw = (folder / name).read_bytes()
        rec.update(bytes=len(raw), sha256=hashlib.sha256(raw).hexdigest())
    (folder / "state.json").write_text(json.dumps(state))


def test_checkpoint_arrays_npz_bomb_is_refused(tmp_path, monkeypatch):
    # the same bound for a checkpoint's arrays.npz
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.engine.config import RankingConfig

    eng = HRCEngine(HRCConfig(env="tree:b=2,d=2", discovery="oracle", num_envs=4, samples_per_iteration=4,
                              eval_episodes=4, ranking=RankingConfig(rollouts=8), seed=0))
    eng.step()
    ck = eng.save(tmp_path / "ck") if hasattr(eng, "save") else None
    ck = Path(ck) if ck else tmp_path / "ck"
    arrays = next(ck.rglob("arrays.npz"))
    monkeypatch.setattr(limits, "MAX_NPZ_DECOMPRESSED_BYTES", 1 * limits.MiB)
    x = np.zeros(2 * limits.MiB, dtype=np.uint8)
    np.savez_compressed(arrays, big=x)
    _rewrite_manifest(arrays.parent)  # a well-formed checkpoint whose array file is a bomb: the size bound, not the checksum, must refuse it
    with pytest.raises(ValueError, match="decompresses to"):
        HRCEngine.load(arrays.parent)
    # torch.pt is a zip as well: its declared sizes are bounded before torch allocates them
    import hrc.engine.checkpoint as checkpoint

    monkeypatch.setattr(checkpoint, "MAX_TORCH_STATE_BYTES", 1000)
    with pytest.raises(ValueError, match="torch.pt decompresses to .* the limit is 1,000"):
        HRCEngine.load(arrays.parent)


# ---------------------------------------------------------------- goals and labels
def _book(count: int) -> dict:
    return {"name": "kitchen", "grid": {"height": 6, "width": 6}, "max_steps": 50, "goal": "meal",
            "objects": [{"name": "field", "kind": "resource", "count": 1},
                        {"name": "stove", "kind": "station", "count": count}],
            "items": ["grain", "meal", "lunch"],
            "recipes": [{"item": "grain", "op": "pickup", "at": "field", "requires": []},
                        {"item": "meal", "op": "transform", "at": "stove", "requires": ["grain"]},
                        {"item": "lunch", "op": "transform", "at": "stove", "requires": ["meal"]}]}


def test_graph_and_discover_refuse_an_unreachable_goal(tmp_path, capsys):
    # hrc graph and hrc discover refuse an unreachable goal, as hrc run does, never silently
    f = tmp_path / "k.json"
    f.write_text(json.dumps(_book(count=0)))  # no stove on the map: meal can never be made
    code, err = run_cli(capsys, "graph", "--env", f"recipes:{f}", "--out", str(tmp_path / "o.json"))
    assert_one_line(code, err, "'meal' is unreachable", "no sequence of actions")
    assert not (tmp_path / "o.json").exists()
    code, err = run_cli(capsys, "discover", "--env", f"recipes:{f}", "--samples", "2", "--num-envs", "2")
    assert_one_line(code, err, "'meal' is unreachable")
    code, err = run_cli(capsys, "graph", "--env", f"recipes:{f},goal=grain", "--out", str(tmp_path / "o.json"))
    assert code == 0  # grain needs only the field, which is placed


def test_spec_goal_and_goal_option_must_agree(tmp_path, capsys):
    # recipes:K,goal=pizza --goal lunch is refused, never run with lunch while printing pizza
    f = tmp_path / "k.json"
    f.write_text(json.dumps(_book(count=1)))
    code, err = run_cli(capsys, "graph", "--env", f"recipes:{f},goal=meal", "--goal", "lunch",
                        "--out", str(tmp_path / "o.json"))
    assert_one_line(code, err, "goal=meal", "lunch", "once")
    code, err = run_cli(capsys, "graph", "--env", f"recipes:{f},goal=lunch", "--goal", "lunch",
                        "--out", str(tmp_path / "o.json"))
    assert code == 0  # the same goal twice is no conflict


def test_recipe_book_errors_name_the_book_once(tmp_path):
    # no doubled labels ("recipe book 'x.json': recipe book 'kitchen': ...")
    from hrc.envs.recipes import load_recipe_book

    book = _book(1)
    book["recipes"][0]["requires"] = ["lunch"]  # grain <- lunch <- meal <- grain: a cycle
    f = tmp_path / "x.json"
    f.write_text(json.dumps(book))
    with pytest.raises(GraphError) as e:
        load_recipe_book(f)
    assert str(e.value).count("recipe book") == 1, e.value
    assert str(e.value).startswith("recipe book 'x.json': the recipes form a cycle")


def test_edge_counts_agree_with_shd(tmp_path, capsys):
    # "N edges" counts the edges SHD counts (between subgoals), the action-root ones apart
    out = tmp_path / "d.json"
    assert main(["discover", "--env", "minicraft", "--method", "ssd-l0", "--samples", "32", "--num-envs", "8",
                 "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    d = json.loads(out.read_text())
    n_sub = sum(1 for e in d["edges"] if e["source"] != "A")
    assert f"{n_sub} edges between subgoals (+{len(d['edges']) - n_sub} from A)" in line
    assert d["comparison"]["true"]["shd"] == 0  # SHD is over the same edges between subgoals


@pytest.mark.parametrize("text", [
    '<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
    '<graph edgedefault="undirected"><node id="A"/><node id="x"/><edge source="A" target="x"/></graph></graphml>',
])
def test_undirected_graphml_is_refused(tmp_path, text):
    # undirected GraphML is refused, never read as directed without a word
    f = tmp_path / "u.graphml"
    f.write_text(text)
    with pytest.raises(GraphError, match="undirected"):
        load_graph(f)
    j = tmp_path / "u.json"
    j.write_text(json.dumps({"directed": False, "graph": {"goal": "x"}, "nodes": [{"id": "A"}, {"id": "x"}],
                             "edges": [{"source": "A", "target": "x"}]}))
    with pytest.raises(GraphError, match="undirected"):
        load_graph(j)


def test_dot_files_are_refused_by_name(tmp_path):
    f = tmp_path / "g.dot"
    save_graph(tree_graph(2, 2), f)
    with pytest.raises(GraphError, match="DOT files are written"):
        load_graph(f)


@pytest.mark.parametrize("spec", ["minecraft,goal=diamond", "minecraft:goal=diamond"])
def test_both_goal_forms_of_hrc_envs_work(tmp_path, capsys, spec):
    # hrc envs says "add ,goal=NAME": --env minecraft,goal=diamond works, as minecraft:goal=diamond does
    assert main(["graph", "--env", spec, "--out", str(tmp_path / "g.json")]) == 0
    assert load_graph(tmp_path / "g.json").goal_name == "diamond"


def test_hrc_envs_advice_names_forms_that_work(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "minecraft:goal=iron" in out and "minecraft,goal=iron" in out


# ---------------------------------------------------------------- ecosystem
def test_import_hrc_registers_the_gymnasium_ids():
    # gym.make("hrc/Minecraft2D-v0") works after `import hrc`, never NamespaceNotFound
    code = ("import sys, hrc, gymnasium as gym\n"
            "env = gym.make('hrc/Minecraft2D-v0'); obs, _ = env.reset(seed=0)\n"
            "assert obs.shape[0] > 0\n"
            "for i in ('hrc/MiniCraft-v0', 'hrc/CraftingWorld-v0', 'hrc/SubgoalGraph-v0'): assert i in gym.registry\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_import_hrc_stays_light():
    # start-up: importing hrc registers ids by string entry points; no world, graph or torch import
    code = ("import sys, hrc\n"
            "heavy = [m for m in ('hrc.envs', 'networkx', 'torch', 'pandas') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


DIST_OF_MODULE = {"PIL": "pillow", "sklearn": "scikit-learn", "stable_baselines3": "stable-baselines3",
                  "yaml": "pyyaml"}


def test_every_imported_package_is_declared():
    # every imported package is declared in pyproject.toml (scipy, Pillow and jinja2 included)
    import ast
    import re
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = {re.split(r"[<>=!~ \[]", d)[0].lower() for d in project["dependencies"]}
    for extra in project.get("optional-dependencies", {}).values():
        declared |= {re.split(r"[<>=!~ \[]", d)[0].lower() for d in extra}
    imported: set[str] = set()
    for folder in ("hrc", "app"):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    imported |= {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    imported.add(node.module.split(".")[0])
    third_party = {m for m in imported if m not in sys.stdlib_module_names and m not in ("hrc", "app")}
    missing = sorted(m for m in third_party if DIST_OF_MODULE.get(m, m).lower().replace("_", "-") not in declared)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    assert {"scipy", "pillow", "jinja2"} <= declared
