"""``hrc discover``: run a discovery method on an environment or on a transition file.

    hrc discover --env minecraft --method ssd --interventions all --samples 128 --seed 0 --out est.json
    hrc discover --data log.npz [--truth graph.json] --method ssd-l0 --out est.json

Output JSON: the estimated edges with scores, types and mechanisms; SHD / missing / extra
against the true graph and against its discoverable-parent graph (when a truth is
known); fit time; number of transitions (and, for ``--env``, the probes spent).

``--interventions all`` intervenes on every subgoal the oracle can reach (the published
Table-2 setting), plus random play for the roots. ``frontier`` follows HRC's growth order
with the oracle rule: random play first, then, round by round, every subgoal discovery
found reachable joins the intervention set, new data is collected for the whole set and
discovery is refit on all data so far, until nothing new is reachable.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from hrc.sampling.plans import DEFAULT_CHAIN
from hrc.sampling.sampler import DEFAULT_DELTA
from hrc.discovery.data import load_npz
from hrc.discovery.methods import METHOD_NAMES, get_method
from hrc.envs.hidden_world import HiddenEVWorld, world_twin_groups

DEFAULT_SAMPLES = 128
DEFAULT_NUM_ENVS = 64
INTERVENTION_MODES = ("all", "frontier")
MAX_FRONTIER_ROUNDS = 200


def register(sub) -> None:
    p = sub.add_parser("discover", help="causal discovery of the subgoal structure (SSD, SSD-L0, SDI)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--env", help="environment spec (e.g. minecraft, minicraft, tree:b=3,d=4)")
    src.add_argument("--data", help="transition file .npz (arrays X_t, X_next, action, intervened, names)")
    p.add_argument("--truth", help="true graph file (.json/.graphml) to score a --data run against")
    p.add_argument("--method", default="ssd", choices=METHOD_NAMES)
    p.add_argument("--interventions", default="all", choices=INTERVENTION_MODES)
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, help="trajectories per intervened subgoal")
    p.add_argument("--delta", type=int, default=DEFAULT_DELTA, help="random steps after each achieved intervention")
    p.add_argument("--chain", type=int, default=DEFAULT_CHAIN,
                   help="intervened subgoals achieved per trajectory, each followed by --delta random steps "
                        "(default: every member, a growing chain)")
    p.add_argument("--num-envs", type=int, default=DEFAULT_NUM_ENVS, help="worlds stepped in parallel")
    p.add_argument("--goal", help="final goal (default: the environment's)")
    p.add_argument("--hidden", help="subgoals hidden from the agent: a fraction (0.2) or names (stick+coal)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--save-data", help="also write the collected transitions to this .npz")
    p.add_argument("--out", help="output JSON file (default: print to stdout)")
    p.set_defaults(func=handler)


def _check_positive(args) -> None:
    from hrc.limits import MAX_DELTA, MAX_GRAPH_NODES, MAX_NUM_ENVS, MAX_SAMPLES, check_count

    maxima = {"samples": MAX_SAMPLES, "delta": MAX_DELTA, "chain": MAX_GRAPH_NODES, "num_envs": MAX_NUM_ENVS}
    for label, limit in maxima.items():
        if getattr(args, label) is not None:  # --chain None: every intervened member, a growing chain
            check_count(getattr(args, label), f"--{label.replace('_', '-')}", limit)


def _method(args):
    return get_method(args.method, seed=args.seed) if args.method == "sdi" else get_method(args.method)


def run_env(args) -> dict:
    from tqdm import tqdm

    from hrc.discovery.collect import collect_interventions
    from hrc.envs import make_batched, oracle_controller
    from hrc.envs.reach import check_world_goal

    from hrc.graphs.hidden import parse_hidden_arg

    options = {"goal": args.goal} if args.goal else {}
    if getattr(args, "hidden", None) is not None:
        options["hidden"] = parse_hidden_arg(args.hidden)
    world = make_batched(args.env, num_envs=args.num_envs, seed=args.seed, **options)
    check_world_goal(world, args.env)  # before any sampling, as hrc run does
    truth = world.subgoal_graph  # with hidden subgoals: the marginalised truth (world.full_graph: the full one)
    oracle = oracle_controller(world, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    method = _method(args)
    probes = {"reach": 0, "exploration": 0, "total": 0}
    rounds = []

    def collect(iv, random_play, bar):
        c = collect_interventions(world, oracle, sorted(iv), args.samples, args.delta, rng,
                                  random_play=random_play, chain=args.chain, progress=bar)
        for k in probes:
            probes[k] += c.probes[k]
        return c.data

    show = sys.stderr.isatty()
    if args.interventions == "all":
        reachable = [i for i in range(truth.n) if truth.achievable()[i]]
        with tqdm(total=args.samples * (1 + len(reachable)), desc="intervention sampling", disable=not show) as bar:
            data = collect([], True, bar).concat(collect(reachable, False, bar))
        result = method.fit(data, goal=truth.goal)
    else:
        with tqdm(desc="frontier rounds", disable=not show) as bar:
            data = collect([], True, None)
            result = method.fit(data, goal=truth.goal)
            iv: set[int] = set()
            for _ in range(MAX_FRONTIER_ROUNDS):
                new = result.reachable(iv)
                rounds.append({"intervened": [truth.names[i] for i in sorted(iv)],
                               "reachable": [truth.names[i] for i in sorted(new)]})
                if not new:
                    break
                iv |= new
                data = data.concat(collect(iv, False, None))
                result = method.fit(data, goal=truth.goal)
                bar.update(1)
    out = report(result, truth, world_twin_groups(world), world.full_graph)
    if isinstance(world, HiddenEVWorld):
        out["hidden"] = world.marginalised.to_dict()
    out["env"] = args.env
    out["probes"] = probes
    out["settings"] = {"interventions": args.interventions, "samples": args.samples, "delta": args.delta,
                       "chain": args.chain, "seed": args.seed, "num_envs": args.num_envs}
    if rounds:
        out["frontier_rounds"] = rounds
    if args.save_data:
        data.save_npz(args.save_data)
    return out


def run_data(args) -> dict:
    from hrc.graphs import load_graph

    data = load_npz(args.data)
    truth = None
    if args.truth:
        truth = load_graph(args.truth)
        if tuple(truth.names) != data.names:
            raise ValueError(f"the truth graph's nodes {list(truth.names)} differ from the data's names "
                             f"{list(data.names)} (same names in the same order are required)")
    goal = args.goal if args.goal else (truth.goal_name if truth is not None else None)
    result = _method(args).fit(data, goal=goal)
    out = report(result, truth)
    out["data"] = args.data
    out["persistence_violations"] = data.persistence_violations
    return out


def report(result, truth, twins=(), full=None) -> dict:
    """The result's dict; with a truth, its comparison (twins: the truth's indistinguishable groups, indices;
    full: the full truth of a world with hidden subgoals)."""
    out = result.to_dict()
    if truth is not None:
        out["comparison"] = result.compare(truth, twins, full)
        out["truth_edges"] = [list(e) for e in truth.edge_names(include_action=True)]
    return out


def handler(args) -> int:
    _check_positive(args)
    if args.truth and not args.data:
        raise ValueError("--truth goes with --data (an --env run knows its true graph)")
    out = run_env(args) if args.env else run_data(args)
    text = json.dumps(out, indent=1)
    if args.out:
        from hrc.graphs.io import write_output

        write_output(args.out, text.encode("utf-8"))
        c = out.get("comparison")
        n_sub = sum(1 for e in out["edges"] if e["source"] != "A")
        # Counted as SHD counts: edges between subgoals; the A -> root edges are reported apart.
        line = f"{out['method']}: {n_sub} edges between subgoals (+{len(out['edges']) - n_sub} from A), fit {out['fit_seconds']:.2f} s on {out['n_transitions']:,} transitions"
        if c:
            line += (f"; SHD vs true {c['true']['shd']} (missing {c['true']['missing']}, extra {c['true']['extra']}),"
                     f" vs discoverable {c['discoverable']['shd']}")
            if "hidden" in out:
                line += f", vs marginalised {c['marginalised']['shd']} ({len(out['hidden']['hidden'])} hidden)"
        print(line)
        print(f"wrote {args.out}")
    else:
        print(text)
    return 0
