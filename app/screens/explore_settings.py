"""The Explore sidebar: world, rule, discovery, seed and budget, turned into engine settings.

Uploaded graph / recipe files are validated with hrc's own loaders the moment they arrive; a bad
file gives the loader's message (the page shows it with ``st.error``), never a traceback. Valid files
are written to a per-session temporary folder so the engine can open them by path
(``graph:PATH`` / ``recipes:PATH`` env specs).
"""

from __future__ import annotations

import importlib.util
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

def crafter_available() -> bool:
    """Whether the optional ``crafter`` package is installed (looked up, not imported: the sidebar stays fast)."""
    try:
        return importlib.util.find_spec("crafter") is not None
    except (ImportError, ValueError):
        return False


CRAFTER = "Crafter"
CRAFTER_INSTALL_NOTE = "Crafter is not installed here: `pip install 'hrc[crafter]'` adds it to this list."
# Decision: Crafter is offered only where its package imports; elsewhere the sidebar says how to add it.
ENV_CHOICES = ("Mini-Craft", "2D-Minecraft") + ((CRAFTER,) if crafter_available() else ()) + (
    "Synthetic tree", "Synthetic semi-ER", "Uploaded file")
ENV_HELP = {
    CRAFTER: "Crafter (Hafner, ICLR 2022), its achievements as subgoals: choose the final goal.",
    "Mini-Craft": "The teaching world: wood + stone at the workbench give a pickaxe; the pickaxe at the mine gives gold ore.",
    "2D-Minecraft": "The 10×10 Mining world of the publication: 18 craftable items, choose the final goal.",
    "Synthetic tree": "An abstract world over a full b-ary tree of AND/OR subgoals (A-SCM with noise ρ).",
    "Synthetic semi-ER": "An abstract world over a random semi-Erdős–Rényi DAG of AND/OR subgoals.",
    "Uploaded file": "Your own subgoal graph (node-link JSON / GraphML) or recipe book (JSON).",
}
RULES = ("random", "ece", "shortest-path", "hybrid", "oracle-random", "oracle-ece", "oracle-shortest-path",
         "oracle-hybrid")
"""hrc.ranking.RULES, repeated so the sidebar needs no import of the ranking package (scipy) on the
cold path; tests/test_app_views.py checks the two stay equal."""
DISCOVERY_METHODS = ("ssd", "ssd-l0", "sdi")
DEFAULT_GOAL_MINECRAFT = "iron"
DEFAULT_BUDGET = 300_000
DEFAULT_GOAL_CRAFTER = "collect_stone"
CRAFTER_OPTIONS = "size=64,worlds=8"
"""The world of benchmarks/results/crafter_run.json (and of the shipped crafter-stone-hybrid run)."""
CRAFTER_ENGINE = {"num_envs": 16, "policy": {"replay_capacity": 100_000}}
"""The engine settings of that benchmark's command, which a live Crafter run takes too."""
CRAFTER_RECORDED_RUN = "crafter-stone-hybrid"
from hrc.limits import MAX_GRAPH_FILE_BYTES as MAX_UPLOAD_BYTES  # noqa: E402  (the graph reader's bound)
from hrc.atomic import write_bytes_atomic  # noqa: E402


@dataclass(frozen=True)
class Preset:
    """A world's classroom defaults: the budget and sidebar values a live lesson starts from.

    Decision: a preset sets only what a class would otherwise have to guess (the budget, the
    world's size); the engine's method settings stay the publication's defaults, so a live run
    is the same HRC as ``hrc run`` with that budget. The budget is a cap: the three teaching worlds
    end earlier, by "goal controllable"."""

    budget: int
    sidebar: dict
    """Sidebar values set with the world (keys of the ``ex_`` session state without the prefix)."""
    note: str
    """One sentence shown under the world selector: what to expect live."""

    def describe(self) -> str:
        extra = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in self.sidebar.items())
        return f"Classroom preset: budget {self.budget:,} probes" + (f", {extra}" if extra else "") + f". {self.note}"


PRESETS: dict[str, Preset] = {
    "Mini-Craft": Preset(300_000, {}, "Live on 2 cores it ends with the goal controllable in well under 30 s."),
    "2D-Minecraft": Preset(600_000, {"goal": "iron"},
                           "Iron reaches success 0.5 within a few minutes live (about 330-450 k probes); "
                           "the run then trains on toward 0.9."),
    "Synthetic tree": Preset(200_000, {"tree_b": 2, "tree_d": 4, "noise": 0.1},
                             "A 15-subgoal tree: live it ends within 15 s."),
    "Synthetic semi-ER": Preset(300_000, {"er_n": 20, "er_c": 0.5, "noise": 0.1},
                                "A 20-node random graph: each Step answers at once."),
    "Uploaded file": Preset(DEFAULT_BUDGET, {}, "Your world: raise the budget if it has many subgoals."),
}
"""Decision: one preset per world of the sidebar (ENV_CHOICES and Crafter); choosing a world applies it."""


def crafter_benchmark() -> tuple[int, float, bool] | None:
    """(budget, wall minutes, goal reached) of benchmarks/results/crafter_run.json; None without it."""
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "crafter_run.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return int(data["budget"]), float(data["wall_seconds"]) / 60, bool(data["reached_success_threshold"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _crafter_note() -> str:
    measured = crafter_benchmark()
    if measured is None:
        speed = "A live Crafter run is slow on this machine"
    else:
        budget, minutes, reached = measured
        speed = (f"A live Crafter run is slow on this machine: {budget // 1000:,} k probes took about "
                 f"{minutes:.0f} min and {'reached' if reached else 'did not reach'} the goal "
                 "(benchmarks/results/crafter_run.json)")
    return (f"{speed}. The first Step also builds the 8 maps (20-30 s here). The preset's budget is a first "
            f"look, a tenth of that run; for the whole of it pick the recorded {CRAFTER_RECORDED_RUN} under "
            "Recorded runs.")


PRESETS[CRAFTER] = Preset(30_000, {"crafter_goal": DEFAULT_GOAL_CRAFTER}, _crafter_note())


def preset_for(world: str) -> Preset:
    """The classroom preset of a sidebar world (unknown names get the uploaded-file preset)."""
    return PRESETS.get(world, PRESETS["Uploaded file"])


class UploadError(ValueError):
    """An uploaded world file is unusable; the message comes from hrc's loaders."""


def rule_names() -> tuple[str, ...]:
    """The ranking rules, hybrid first (the publication's HRC_h, the sidebar's default)."""
    return ("hybrid",) + tuple(r for r in RULES if r != "hybrid")


def minecraft_goals() -> tuple[str, ...]:
    try:
        from hrc.envs.recipes import builtin_book
        return tuple(builtin_book("mining").items)
    except Exception:  # envs not importable yet: the one published goal
        return (DEFAULT_GOAL_MINECRAFT,)


def crafter_goals() -> tuple[str, ...]:
    """Crafter's EVs (its achievements that the requirement table describes), the default first."""
    try:
        from hrc.envs.crafter_graph import ev_entries, requirement_table
        names = tuple(sorted(ev_entries(requirement_table())))
    except Exception:  # the package missing or unreadable: the one default goal
        return (DEFAULT_GOAL_CRAFTER,)
    return (DEFAULT_GOAL_CRAFTER,) + tuple(n for n in names if n != DEFAULT_GOAL_CRAFTER)


def env_spec(choice: str, *, goal: str | None = None, crafter_goal: str | None = None, tree_b: int = 2,
             tree_d: int = 4, er_n: int = 20, er_c: float = 0.5, noise: float = 0.1, seed: int = 0,
             upload_spec: str | None = None) -> str:
    """The env spec string (the contract's ``make_env`` grammar) for a sidebar choice."""
    if choice == "Mini-Craft":
        return "minicraft"
    if choice == "2D-Minecraft":
        return "minecraft"
    if choice == CRAFTER:
        return f"crafter:goal={crafter_goal or DEFAULT_GOAL_CRAFTER},{CRAFTER_OPTIONS}"
    if choice == "Synthetic tree":
        return f"tree:b={int(tree_b)},d={int(tree_d)},noise={float(noise):g},seed={int(seed)}"
    if choice == "Synthetic semi-ER":
        return f"semi-er:n={int(er_n)},c={float(er_c):g},noise={float(noise):g},seed={int(seed)}"
    if choice == "Uploaded file":
        if not upload_spec:
            raise UploadError("upload a graph or recipe file first (or choose another world)")
        return upload_spec
    raise UploadError(f"unknown world {choice!r}; choose one of {', '.join(ENV_CHOICES)}")


def with_hidden(spec: str, hidden: str | None) -> str:
    """The spec with the sidebar's "hidden subgoals" text (a fraction 0.2 or names stick+coal) appended."""
    text = (hidden or "").strip().replace(",", "+").replace(" + ", "+")
    if not text:
        return spec
    return f"{spec}{',' if ':' in spec else ':'}hidden={text}"


def validate_upload(name: str, raw: bytes, folder: str | None = None) -> tuple[str, str, str]:
    """Validate an uploaded world file with hrc's loaders and store it.

    Returns (env spec, kind "graph"|"recipes", a one-line description). Raises UploadError with the
    loader's message."""
    from hrc.graphs import GraphError, load_graph

    if len(raw) > MAX_UPLOAD_BYTES:
        raise UploadError(f"{name}: the file is too large ({len(raw):,} bytes; the limit is {MAX_UPLOAD_BYTES:,})")
    suffix = Path(name).suffix.lower()
    if suffix not in (".json", ".graphml"):
        raise UploadError(f"{name}: use a .json (graph or recipe book) or .graphml (graph) file")
    kind = "graph"
    if suffix == ".json":
        from hrc.limits import loads_json

        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise UploadError(f"{name} is not UTF-8 text") from None
        data = loads_json(text, name, UploadError)  # nesting depth bounded like every JSON reader
        if isinstance(data, dict) and ("recipes" in data or data.get("format") == "hrc-recipe-book"):
            kind = "recipes"
        _check_upload_nodes(name, data.get("nodes") if isinstance(data, dict) else None)
    out_dir = Path(folder or tempfile.mkdtemp(prefix="hrc-world-"))
    out_dir.mkdir(parents=True, exist_ok=True)
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in Path(name).name) or f"world{suffix}"
    path = out_dir / safe
    write_bytes_atomic(path, raw)   # a name in a reused folder is replaced, never written through
    try:
        if kind == "recipes":
            from hrc.envs.recipes import load_recipe_book
            book = load_recipe_book(path)
            desc = f"recipe book {getattr(book, 'name', safe)!r}: {len(book.items)} items, goal {book.goal!r}"
        else:
            g = load_graph(path)
            _check_upload_nodes(name, [None] * (g.n + 1))   # a .graphml file: counted once parsed
            desc = f"graph with {g.n} subgoals, {len(g.edges)} edges, goal {g.goal_name!r}"
    except (GraphError, ValueError) as e:
        path.unlink(missing_ok=True)
        raise UploadError(str(e)) from None
    return f"{kind}:{path}", kind, desc


def _check_upload_nodes(name: str, nodes) -> None:
    """The upload bound of worlds (hrc.limits.MAX_UPLOAD_SUBGOALS), from the file's node list before
    the graph is built: a 9,999-subgoal file is refused here, not when a run allocates for it."""
    from hrc.limits import MAX_UPLOAD_SUBGOALS

    if isinstance(nodes, list) and len(nodes) - 1 > MAX_UPLOAD_SUBGOALS:   # the action node A aside
        raise UploadError(f"{name} has {len(nodes) - 1:,} subgoals; uploaded worlds are limited to "
                          f"{MAX_UPLOAD_SUBGOALS} subgoals")


def settings_from_run_config(config: dict) -> dict:
    """Sidebar defaults that match a recorded run, so Step continues the same story live."""
    env = str(config.get("env") or "minicraft")
    out: dict = {"rule": config.get("rule") or "hybrid", "discovery": config.get("discovery") or "ssd",
                 "seed": int(config.get("seed") or 0)}
    if env.startswith("minecraft"):
        out["world"] = "2D-Minecraft"
        out["goal"] = config.get("goal") or DEFAULT_GOAL_MINECRAFT
    elif env.startswith("crafter"):
        out["world"] = CRAFTER
    elif env.startswith("tree"):
        out["world"] = "Synthetic tree"
    elif env.startswith("semi-er"):
        out["world"] = "Synthetic semi-ER"
    else:
        out["world"] = "Mini-Craft"
    params = dict(kv.split("=", 1) for kv in env.split(":", 1)[1].split(",") if "=" in kv) if ":" in env else {}
    if out["world"] == CRAFTER:
        out["crafter_goal"] = params.get("goal") or config.get("goal") or "collect_diamond"
    for key, field, cast in (("b", "tree_b", int), ("d", "tree_d", int), ("n", "er_n", int), ("c", "er_c", float),
                             ("noise", "noise", float)):
        if key in params:
            try:
                out[field] = cast(params[key])
            except ValueError:
                pass
    # Decision: the budget is the world's classroom preset, not the recorded run's (the shipped
    # 2D-Minecraft run was recorded at the benchmark's 2 M, far too long for a live lesson).
    out["budget"] = preset_for(out["world"]).budget
    return out
