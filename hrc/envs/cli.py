"""``hrc envs`` (list the environments) and ``hrc graph`` (write a ground-truth subgoal graph)."""

from __future__ import annotations

import argparse
import json

from hrc.graphs import save_graph
from hrc.envs.gym_envs import ENV_IDS
from hrc.envs.reach import check_goal_reachable
from hrc.envs.specs import ENV_SPECS, ground_truth_graph, world_args

_SPEC_IDS = {"minecraft": ENV_IDS["minecraft"], "minicraft": ENV_IDS["minicraft"],
             "recipes": ENV_IDS["recipes"], "generated": ENV_IDS["recipes"]}


_NO_GYM = {"crafter"}   # batched only: make_env refuses it, so no Gymnasium id is listed beside it


def _env_id(spec: str) -> str | None:
    kind = spec.split(":")[0]
    if kind in _NO_GYM:
        return None
    return _SPEC_IDS.get(kind, ENV_IDS["synthetic"])


def cmd_envs(args: argparse.Namespace) -> int:
    rows = [{"spec": s, "id": _env_id(s), "description": d, "goals": list(g)} for s, d, g in ENV_SPECS]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print("Environments (use the spec with --env; add goal=NAME to pick the final goal: minecraft:goal=iron, "
          "minecraft,goal=iron and tree:b=3,d=4,goal=x5 all work, as does --goal NAME):\n")
    for r in rows:
        print(f"  {r['spec']:<22} {r['id'] or '(no Gymnasium id: batched only, as make_batched or --env)'}")
        print(f"  {'':<22} {r['description']}")
        print(f"  {'':<22} goals: {', '.join(r['goals'])}\n")
    print("Spec syntax: KIND[:key=value,...] or KIND:PATH[,key=value,...]; kinds: minecraft, minicraft, "
          "recipes, tree, semi-er, graph, generated, crafter.")
    return 0


def cmd_graph(args: argparse.Namespace) -> int:
    book = _book_to_write(args)  # checked before anything is written
    from hrc.envs.specs import hidden_request

    # a spec's own hidden= is honoured (and checked) as --hidden is: the file is the truth a run would see
    if getattr(args, "hidden", None) is not None or hidden_request(args.env, goal=args.goal)[0] is not None:
        return _hidden_graph(args)
    family, source, _ = world_args(args.env, goal=args.goal)
    graph = ground_truth_graph(args.env, goal=args.goal)
    if family == "crafting":  # the objects the world places (its default counts) decide what is obtainable
        check_goal_reachable(graph, args.env, source, source.default_counts)
    else:
        check_goal_reachable(graph, args.env)
    path = save_graph(graph, args.out)
    # Edges are counted as SHD counts them: between subgoals; the A -> root edges are the roots.
    print(f"wrote the ground-truth subgoal graph of {args.env!r} ({graph.n} subgoals, {len(graph.edges)} edges "
          f"between subgoals, {len(graph.roots)} root subgoal(s), goal {graph.goal_name!r}) to {path}")
    if args.env.strip().lower().startswith("generated"):  # which items are the goal's way and which distract
        print("  " + source.description)
    _write_book(book, args)
    return 0


def _book_to_write(args: argparse.Namespace):
    """The crafting world's recipe book when ``--recipes-out`` asks for it; a synthetic world has none."""
    if getattr(args, "recipes_out", None) is None:
        return None
    family, source, _ = world_args(args.env, goal=args.goal)
    if family != "crafting":
        raise ValueError(f"--recipes-out: {args.env!r} is a synthetic world, which has no recipe book "
                         "(crafting worlds: minecraft, minicraft, recipes:PATH, generated:seed=K)")
    return source


def _write_book(book, args: argparse.Namespace) -> None:
    """The book as a recipe-book JSON that ``recipes:PATH`` reads back (a generated world made readable)."""
    if book is None:
        return
    from hrc.graphs.io import write_output

    path = write_output(args.recipes_out, (json.dumps(book.to_dict(), indent=1) + "\n").encode("utf-8"))
    print(f"wrote the recipe book of {args.env!r} ({len(book.items)} items, {len(book.recipes)} recipes, "
          f"goal {book.goal!r}) to {path}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("envs", help="list the environments, their spec strings and goals",
                       description="List the environments, their Gymnasium ids, spec strings and goals.")
    p.add_argument("--json", action="store_true", help="print the list as JSON")
    p.set_defaults(func=cmd_envs)

    p = sub.add_parser("graph", help="write the ground-truth subgoal graph of an environment",
                       description="Write an environment's ground-truth subgoal graph as node-link JSON, "
                                   "GraphML or DOT (chosen by the extension of --out).")
    p.add_argument("--env", required=True, help="environment spec, e.g. minecraft, tree:b=3,d=4, recipes:PATH")
    p.add_argument("--goal", default=None, help="final goal (item or node name; default: the environment's)")
    p.add_argument("--out", required=True, help="output file: .json, .graphml or .dot")
    p.add_argument("--hidden", default=None, help="hide subgoals (a fraction 0.2 or names stick+coal): write the "
                                                  "truth with them marginalised out")
    p.add_argument("--seed", type=int, default=0, help="seed of a hidden fraction's draw (as a run's --seed)")
    p.add_argument("--recipes-out", default=None, metavar="FILE.json",
                   help="also write a crafting world's recipe book (e.g. of generated:seed=3) as JSON, "
                        "readable with --env recipes:FILE.json")
    p.set_defaults(func=cmd_graph)


def _hidden_graph(args: argparse.Namespace) -> int:
    from hrc.envs.specs import hidden_truth
    from hrc.graphs.hidden import parse_hidden_arg

    m = hidden_truth(args.env, args.seed, goal=args.goal, hidden=parse_hidden_arg(args.hidden))
    path = save_graph(m.graph, args.out)
    print(f"wrote the marginalised subgoal graph of {args.env!r} ({m.graph.n} visible subgoals, hidden: "
          f"{', '.join(m.hidden) or 'none'}; {len(m.marginal_edges)} marginalised edge(s), {len(m.lost_edges)} "
          f"undiscoverable true edge(s)) to {path}")
    for note in m.notes()[1:]:
        print("  " + note)
    _write_book(_book_to_write(args), args)
    return 0
