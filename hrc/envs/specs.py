"""Environment spec strings (every CLI ``--env``) and the batched-world factory.

Grammar: ``KIND`` or ``KIND:key=value,key=value`` (``KIND,key=value`` is read the same) and,
for the file kinds, ``KIND:PATH`` or ``KIND:PATH,key=value``. Kinds:

========== ============================================================================
minecraft  2D-Minecraft (Mining book) — goal=, layout=full|task|reference, max_steps=
minicraft  Mini-Craft — goal=, layout=, max_steps=
recipes    any recipe book JSON: ``recipes:PATH`` — goal=, layout=, max_steps=
tree       synthetic world over a full b-ary tree: b=, d= (types=, seed=, noise=, false=, goal=, max_steps=)
semi-er    synthetic world over semi-Erdős–Rényi G(n, p): n=, c= (same options)
graph      synthetic world over a graph file: ``graph:PATH`` (noise=, false=, goal=, max_steps=)
generated  a crafting world drawn from a seed: ``generated:seed=K`` (depth=, roots=, distractors=,
           shared=, or_frac=, fanin=, twins=, stations=, grid=; see :mod:`hrc.envs.generated`)
crafter    Crafter on the ``crafter`` package (extra ``hrc[crafter]``): goal=, max_steps=, size=,
           world_seed=, creatures=on|off, worlds= (see :mod:`hrc.envs.crafter_world`)
========== ============================================================================

Every kind but ``crafter`` also takes ``hidden=`` (a fraction of the non-goal subgoals, e.g. ``hidden=0.2``, or
names joined by ``+``, e.g. ``hidden=stick+coal``) and ``hidden_seed=`` (default: the factory's
``seed``, else 0): :func:`make_batched` then returns a :class:`~hrc.envs.hidden_world.HiddenEVWorld`.

Keyword options given to :func:`make_batched` / ``make_env`` override the spec's values
(``counts={"workspace": 3}`` for crafting worlds is accepted as an option only), except a
goal: a spec's ``goal=`` and a different goal option are refused. Sizes are bounded by
:mod:`hrc.limits` (spec length, ``max_steps``, ``num_envs``; graph sizes in the generators).
In a synthetic spec ``seed=`` seeds the graph generator (default 0; as a keyword option
``graph_seed=``); the world's own seed is the ``seed`` argument of the factory.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from hrc.graphs import GraphError, SubgoalGraph, load_graph, semi_er_graph, tree_graph
from hrc.envs import crafter_world
from hrc.envs.generated import KEYS as GENERATED_KEYS, generated_book, resolve_params as generated_params
from hrc.envs.recipes import RecipeBook, builtin_book, load_recipe_book
from hrc.limits import (MAX_EPISODE_STEPS, MAX_JSON_DEPTH, MAX_NUM_ENVS, MAX_SEED, MAX_SPEC_CHARS, check_count,
                        is_finite_number, json_depth)

CRAFTING_KINDS = ("minecraft", "minicraft", "recipes", "generated")
SYNTHETIC_KINDS = ("tree", "semi-er", "graph")
CRAFTER_KIND = "crafter"
KINDS = CRAFTING_KINDS[:-1] + SYNTHETIC_KINDS + ("generated", CRAFTER_KIND)  # listed last, after the older kinds
PATH_KINDS = ("recipes", "graph")
_HIDDEN_KEYS = ("hidden", "hidden_seed")  # see hrc.graphs.hidden.choose_hidden
_CRAFT_KEYS = ("goal", "layout", "max_steps", "counts") + _HIDDEN_KEYS
_SYN_KEYS = ("goal", "noise", "false", "false_rate", "max_steps", "graph_seed") + _HIDDEN_KEYS
VALID_KEYS = {
    "minecraft": _CRAFT_KEYS, "minicraft": _CRAFT_KEYS, "recipes": ("path",) + _CRAFT_KEYS,
    "tree": ("b", "d", "types", "seed") + _SYN_KEYS,
    "semi-er": ("n", "c", "types", "seed") + _SYN_KEYS,
    "graph": ("path",) + _SYN_KEYS,
    "generated": GENERATED_KEYS + _CRAFT_KEYS,
    # Decision: no hidden= for Crafter: its observation shows the inventory counts, which would give a hidden
    # achievement away (docs/crafter.md)
    CRAFTER_KIND: crafter_world.KEYS,
}
REQUIRED_KEYS = {"tree": ("b", "d"), "semi-er": ("n", "c"), "recipes": ("path",), "graph": ("path",),
                 "generated": ("seed",)}
DEFAULT_GRAPH_SEED = 0

ENV_SPECS: list[tuple[str, str, tuple[str, ...]]] = [
    ("minecraft", "2D-Minecraft (hrc/Minecraft2D-v0): 10x10 Mining world, 18 items, 100 steps; "
                  "layout=full (default), task or reference", tuple(builtin_book("mining").items)),
    ("minicraft", "Mini-Craft (hrc/MiniCraft-v0): 6x6 teaching world, wood + stone -> pickaxe -> gold ore, "
                  "60 steps", tuple(builtin_book("minicraft").items)),
    ("recipes:PATH", "a crafting world from any recipe book JSON (hrc/CraftingWorld-v0)",
     ("any item of the book (default: the book's goal)",)),
    ("tree:b=3,d=4", "synthetic A-SCM world (hrc/SubgoalGraph-v0) over a full b-ary tree of depth d; "
                     "options seed=, types=mixed|and|or, noise=0.1, false=0.0", ("any node (default: the last node)",)),
    ("semi-er:n=50,c=0.5", "synthetic A-SCM world over a semi-Erdos-Renyi graph, p = c*log(n)/(n-1); "
                           "same options", ("any node (default: node n-1)",)),
    ("graph:PATH", "synthetic A-SCM world over a subgoal-graph file (.json node-link or .graphml)",
     ("any node (default: the file's goal)",)),
    ("generated:seed=0", "a crafting world (hrc/CraftingWorld-v0) drawn from a seed: a 4-deep goal, 6 roots, "
                         "6 distractors; options depth=, roots=, distractors=, shared=, or_frac=, fanin=, twins=, "
                         "stations=, grid=; seeds 0-999 develop, 1000+ evaluate", ("any item (default: the drawn goal)",)),
    ("crafter", "Crafter (crafter==1.8.3, extra hrc[crafter]): 17 achievements from its requirement table, "
                "local semantic view; options max_steps=250, size=64, world_seed=, creatures=on|off, worlds=16",
     ("any achievement of the requirement table, e.g. collect_stone (default: collect_diamond)",)),
]


@dataclass(frozen=True)
class EnvSpec:
    kind: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def is_crafting(self) -> bool:
        return self.kind in CRAFTING_KINDS

    def __str__(self) -> str:
        parts = []
        if "path" in self.params:
            parts.append(str(self.params["path"]))
        parts += [f"{k}={v}" for k, v in self.params.items() if k not in ("path", "counts")]
        return self.kind + (":" + ",".join(parts) if parts else "")


def _value(text: str) -> Any:
    if re.fullmatch(r"[+-]?\d+", text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def parse_env_spec(spec: str | EnvSpec) -> EnvSpec:
    """Parse a spec string; ValueError naming the problem (and listing valid kinds/keys)."""
    if isinstance(spec, EnvSpec):
        return spec
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"environment spec must be a non-empty string, got {spec!r}; kinds: {', '.join(KINDS)}")
    if len(spec) > MAX_SPEC_CHARS:
        raise ValueError(f"environment spec is {len(spec):,} characters long; the limit is {MAX_SPEC_CHARS:,}")
    kind, _, rest = spec.strip().partition(":")
    if "," in kind and kind.partition(",")[0].strip().lower() in KINDS:
        # ``minecraft,goal=diamond`` (what "add ,goal=NAME" suggests) means ``minecraft:goal=diamond``
        kind, _, head = kind.partition(",")
        rest = head + (":" + rest if rest else "")
        if kind.strip().lower() in PATH_KINDS:
            raise ValueError(f"spec {spec!r}: {kind.strip()} needs a file path first, "
                             f"e.g. {kind.strip()}:my_file.json,goal=NAME")
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise ValueError(f"unknown environment kind {kind!r} in spec {spec!r}; valid kinds: {', '.join(KINDS)} "
                         f"(e.g. minecraft, tree:b=3,d=4, semi-er:n=50,c=0.5, graph:PATH, recipes:PATH)")
    params: dict[str, Any] = {}
    tokens = [t for t in rest.split(",")] if rest else []
    if kind in PATH_KINDS:
        if not tokens or not tokens[0].strip():
            raise ValueError(f"spec {spec!r}: {kind} needs a file path, e.g. {kind}:my_file.json")
        params["path"] = tokens.pop(0).strip()
    for tok in tokens:
        key, eq, val = tok.partition("=")
        key = key.strip().lower()
        if not eq or not key or not val.strip():
            raise ValueError(f"spec {spec!r}: expected key=value, got {tok!r}")
        if key not in VALID_KEYS[kind] or key in ("path", "counts"):
            valid = [k for k in VALID_KEYS[kind] if k not in ("path", "counts", "false_rate", "graph_seed")]
            raise ValueError(f"spec {spec!r}: unknown option {key!r} for {kind}; valid: {', '.join(valid)}")
        if key in params:
            raise ValueError(f"spec {spec!r}: option {key!r} given twice")
        params[key] = _value(val.strip())
    return EnvSpec(kind, params)


def _merged(spec: str | EnvSpec, options: dict[str, Any]) -> EnvSpec:
    es = parse_env_spec(spec)
    params = dict(es.params)
    for key, val in options.items():
        if val is None:
            continue
        if key not in VALID_KEYS[es.kind]:
            valid = [k for k in VALID_KEYS[es.kind] if k != "path"]
            raise ValueError(f"unknown option {key!r} for environment {es.kind}; valid: {', '.join(valid)}")
        if key == "goal" and key in params and params[key] != val:
            # Decision: two different goals (``recipes:K,goal=pizza`` with ``--goal lunch``) are refused,
            # not silently resolved: the run would print one goal and pursue the other.
            raise ValueError(f"environment {spec}: the spec says goal={params[key]} but the goal option says "
                             f"{val}; give the goal once")
        params[key] = val
    if "false" in params:
        params["false_rate"] = params.pop("false")
    if "graph_seed" in params:  # keyword form of the spec's seed= (the factory's seed is the world's)
        params["seed"] = params.pop("graph_seed")
    missing = [k for k in REQUIRED_KEYS.get(es.kind, ()) if k not in params]
    if missing:
        raise ValueError(f"environment {es.kind} needs {', '.join(missing)} (e.g. "
                         f"{dict(tree='tree:b=3,d=4', generated='generated:seed=0', **{'semi-er': 'semi-er:n=50,c=0.5'}).get(es.kind, es.kind + ':PATH')})")
    if es.kind == "generated":  # the generator's values are refused here, before anything is drawn
        generated_params(params)
    check_world_params(es.kind, params)
    return EnvSpec(es.kind, params)


def check_world_params(kind: str, params: dict[str, Any]) -> None:
    """The value checks of a world's options, made before anything is built or read.

    Every command that resolves a spec (``hrc graph``, ``run``, ``sweep``, ``discover``, the app)
    goes through :func:`_merged` and so refuses the same values with the same messages as the
    world constructors would (``noise=nan`` is refused by ``hrc graph`` too, not only by a run)."""
    for label in ("noise", "false_rate"):
        if label in params:
            v = params[label]
            if not is_finite_number(v) or not 0.0 <= v < 0.5:
                raise ValueError(f"{label} must be a probability in [0, 0.5), got {v!r}")
    if "layout" in params:
        from hrc.envs.crafting import LAYOUTS
        if params["layout"] not in LAYOUTS:
            raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {params['layout']!r}")
    if "max_steps" in params:
        check_count(params["max_steps"], "max_steps", MAX_EPISODE_STEPS)
    if "hidden_seed" in params:
        _check_hidden_seed(params["hidden_seed"])
    if "hidden" in params:
        h = params["hidden"]
        if isinstance(h, bool) or not isinstance(h, (int, float, str, list, tuple)) and h is not None:
            raise ValueError(f"hidden={h!r}: give a fraction (hidden=0.2) or names (hidden=a+b)")
        if isinstance(h, (int, float)) and not (is_finite_number(h) and 0.0 <= h <= 1.0):
            raise ValueError(f"hidden={h!r}: a fraction must lie in [0, 1] (or give names: hidden=a+b)")
        if isinstance(h, (list, tuple)) and not all(isinstance(x, str) for x in h):
            raise ValueError(f"hidden={h!r}: names must be strings (or give a fraction: hidden=0.2)")
    if "goal" in params and params["goal"] is not None:
        g = params["goal"]
        if isinstance(g, bool) or not isinstance(g, (str, int)):
            raise ValueError(f"goal must be a subgoal name, got {g!r}")
    if "counts" in params and not isinstance(params["counts"], dict):
        raise ValueError(f"counts must map object names to integers, got {params['counts']!r}")
    if kind == CRAFTER_KIND:
        crafter_world.check_params(params)


def _check_hidden_seed(hseed: Any) -> None:
    if not isinstance(hseed, int) or isinstance(hseed, bool) or hseed < 0:
        raise ValueError(f"hidden_seed must be a non-negative integer, got {hseed!r}")
    check_count(hseed, "hidden_seed", MAX_SEED, minimum=0)


def check_env_options(env: Any, options: Any) -> None:
    """A configuration's ``env_options`` against its ``env`` spec: known options of that world
    kind only, values checked as a spec's are (so ``{"rng": 5}`` or ``{"layout": "../x"}`` is one
    line, not a failure inside the engine)."""
    if not isinstance(options, dict):
        raise ValueError(f"env_options must be an object of world options, got {options!r}")
    if json_depth(options) > MAX_JSON_DEPTH:
        raise ValueError(f"env_options is nested more than {MAX_JSON_DEPTH} levels deep (the limit)")
    for key in options:
        if not isinstance(key, str) or key == "path":
            raise ValueError(f"env_options: unknown option {key!r}")
    _merged(env, options)


def book_for(spec: EnvSpec) -> RecipeBook:
    if spec.kind == "minecraft":
        return builtin_book("mining")
    if spec.kind == "minicraft":
        return builtin_book("minicraft")
    if spec.kind == "generated":
        return generated_book(spec.params, spec.params.get("max_steps"))
    return load_recipe_book(spec.params["path"])


def graph_for(spec: EnvSpec) -> SubgoalGraph:
    """The synthetic world's graph (goal not yet applied)."""
    p = spec.params
    types = p.get("types", "mixed")
    seed = p.get("seed", DEFAULT_GRAPH_SEED)
    if spec.kind == "tree":
        return tree_graph(p["b"], p["d"], node_types=types, seed=seed)
    if spec.kind == "semi-er":
        c = p["c"]
        return semi_er_graph(p["n"], float(c) if isinstance(c, int) else c, node_types=types, seed=seed)
    return load_graph(p["path"])


def _goal(goal: Any, names: tuple[str, ...]) -> str | int | None:
    if goal is None:
        return None
    if isinstance(goal, int) and not isinstance(goal, bool):
        if not 0 <= goal < len(names):
            raise ValueError(f"goal index {goal} is out of range (0..{len(names) - 1})")
        return goal
    if not isinstance(goal, str) or goal not in names:
        shown = ", ".join(names[:20]) + (", ..." if len(names) > 20 else "")
        raise ValueError(f"unknown goal {goal!r}; valid goals: {shown}")
    return goal


def world_args(spec: str | EnvSpec, **options) -> tuple[str, Any, dict[str, Any]]:
    """Resolve a spec + options to ("crafting", book, kwargs), ("synthetic", graph, kwargs) or
    ("crafter", graph, kwargs)."""
    es = _merged(spec, options)
    p = {k: v for k, v in es.params.items() if k not in _HIDDEN_KEYS}  # hidden: see hidden_request
    if es.kind == CRAFTER_KIND:
        graph = crafter_world.crafter_graph()
        # every option resolved (the world's defaults written out): what a run records is the whole world
        kw = {**crafter_world.DEFAULT_OPTIONS, **{k: p[k] for k in crafter_world.KEYS if k in p}}
        kw["goal"] = _goal(kw["goal"], graph.names)
        _check_max_steps(kw)
        return CRAFTER_KIND, graph, kw
    if es.is_crafting:
        book = book_for(es)
        kw = {k: p[k] for k in ("layout", "counts", "max_steps") if k in p}
        kw["goal"] = _goal(p.get("goal"), book.items)
        _check_max_steps(kw)
        return "crafting", book, kw
    graph = graph_for(es)
    kw = {k: p[k] for k in ("noise", "false_rate", "max_steps") if k in p}
    for k in ("noise", "false_rate"):
        if k in kw and isinstance(kw[k], int):
            kw[k] = float(kw[k])
    kw["goal"] = _goal(p.get("goal"), graph.names)
    _check_max_steps(kw)
    return "synthetic", graph, kw


def _check_max_steps(kw: dict[str, Any]) -> None:
    if "max_steps" in kw:
        check_count(kw["max_steps"], "max_steps", MAX_EPISODE_STEPS)


def ground_truth_graph(spec: str | EnvSpec, **options) -> SubgoalGraph:
    """The environment's true subgoal graph (goal applied) without building a world."""
    from hrc.graphs.hidden import choose_hidden

    family, source, kw = world_args(spec, **options)
    if family == "crafting":
        graph = source.subgoal_graph(kw.get("goal"))
    else:
        graph = source.with_goal(kw["goal"]) if kw.get("goal") is not None else source
    # a hidden= request is checked against the graph here too (names, the goal), as a world checks it
    request, hseed = hidden_request(spec, **options)
    choose_hidden(graph, request, hseed)
    return graph


def make_batched(spec: str | EnvSpec, num_envs: int = 1, seed: int | None = None, **options):
    """A batched world (:class:`BatchedCraftingWorld` or :class:`BatchedSyntheticWorld`) for a spec."""
    from hrc.envs.crafting import BatchedCraftingWorld
    from hrc.envs.synthetic import BatchedSyntheticWorld

    rng = options.pop("rng", None)
    check_count(num_envs, "num_envs", MAX_NUM_ENVS)
    family, source, kw = world_args(spec, **options)
    try:
        if family == "crafting":
            world = BatchedCraftingWorld(source, num_envs, seed, rng=rng, **kw)
        elif family == CRAFTER_KIND:
            world = crafter_world.CrafterWorld(num_envs, seed, rng=rng, **kw)
        else:
            world = BatchedSyntheticWorld(source, num_envs, seed, rng=rng, **kw)
    except TypeError as e:  # e.g. a string where a number belongs
        raise ValueError(f"environment {spec}: {e}") from None
    return _with_hidden(world, spec, seed, options)


def hidden_request(spec: str | EnvSpec, seed: int | None = None, **options) -> tuple[Any, int]:
    """The ``hidden=`` request of a spec + options and the seed of its draw (``hidden_seed=``, else ``seed``, else 0)."""
    p = _merged(spec, options).params
    hseed = p.get("hidden_seed", seed if seed is not None else 0)
    _check_hidden_seed(hseed)
    return p.get("hidden"), hseed


def _with_hidden(world, spec, seed, options):
    from hrc.graphs.hidden import choose_hidden

    request, hseed = hidden_request(spec, seed, **options)
    hidden = choose_hidden(world.subgoal_graph, request, hseed)
    if not hidden:
        return world
    from hrc.envs.hidden_world import HiddenEVWorld
    return HiddenEVWorld(world, hidden)


def hidden_truth(spec: str | EnvSpec, seed: int | None = None, **options):
    """The :class:`~hrc.graphs.hidden.Marginalised` truth of a spec (nothing hidden: an identity one)."""
    from hrc.graphs.hidden import choose_hidden, marginalise

    full = ground_truth_graph(spec, **options)
    request, hseed = hidden_request(spec, seed, **options)
    return marginalise(full, choose_hidden(full, request, hseed))


__all__ = ["EnvSpec", "ENV_SPECS", "KINDS", "parse_env_spec", "make_batched", "world_args",
           "ground_truth_graph", "book_for", "graph_for", "GraphError", "hidden_request", "hidden_truth"]
