"""The ranking rules of docs/method.md §4: which controllable subgoal to intervene on next.

The engine calls :func:`rank` once per iteration (line "RANK" of Algorithm 1)::

    result = rank("hybrid", controllable=CS, intervened=IS, model=model, goal=goal,
                  g_costs=g, rng=rng, n_rollouts=256, horizon=50)
    result.chosen        # subgoal index to add to IS now
    result.plan          # hybrid: every member of the chosen subset, in the order to intervene
    result.candidates    # one CandidateScore per controllable subgoal, for the event / the app
    result.tie_break     # a sentence saying how the choice was made when scores tie

Rules: ``random`` (HRC_b), ``ece``, ``shortest-path``, ``hybrid`` (HRC_h), and
``oracle-<rule>``: the same rule, to be given a model built from the *true* graph (e.g.
:class:`~hrc.ranking.models.TrueModel`); the rule code itself is identical. This module holds
:func:`rank` and the single-subgoal rules; the hybrid rule is :mod:`hrc.ranking.hybrid`, the
options and result types :mod:`hrc.ranking.result`, the state a ranking shares with its rule and
the tie-break chains :mod:`hrc.ranking.context`.

Decision: g is read from ``g_costs`` as given by the engine (the cost accumulated up to the
iteration at which the subgoal became controllable). f = g + h adds it to a path length, so
the engine should pass it in the units of docs/method.md §5 (a subgoal made controllable when |IS| = k
costs k + 1, accumulated), not in raw probes, or g would swamp h.

Decision: g(S) of a subset is the *maximum* of its members' g. g is a cumulative cost up to
the iteration at which a member became controllable, so the cost accumulated by the time
every member of S is controllable is that of the latest one; a sum would count the shared
history several times.

Decision (ties and the unknown): every rule ends with a stated, seeded chain:

* ``ece``: highest ECE; ties (or every ECE ≤ ``min_effect``, i.e. the goal is not yet
  connected in the model) → lowest f = g + h (shortest-path) → lowest g (the subgoal that
  became controllable earliest, the cheapest to reach while sampling) → seeded random.
* ``shortest-path``: lowest f = g + h → lowest g → seeded random (h = inf for every
  candidate when the goal is not connected: then g decides).
* ``hybrid``: lowest g(S) + h(S) among subsets with ECE(S, CS∖S) > ``min_effect`` → larger
  ECE(S, CS∖S) → fewer members → seeded random. When no subset has an effect, the
  shortest-path chain over single subgoals decides and the plan has one member.
* ``random``: one seeded uniform draw.

Decision (tie_break option): ``lowest-g`` (default) is the chain above; ``first-accepted``
is the published order (a stable sort of CS in the order its members were accepted, top-1):
once the rule's own score (highest ECE; f for shortest-path; g(S) + h(S), larger ECE and
fewer members for hybrid) cannot decide, the candidate accepted first wins. Pass CS as a
list in acceptance order for it. In the engine g strictly increases in acceptance order,
so "lowest g" *is* "first accepted"; the two differ only in that ``lowest-g`` consults
f = g + h (the estimated path to the goal) before the acceptance order. It is the default
because it uses the estimated graph where the published order ignores it, and it is
identical to the published order whenever no candidate has an estimated path.

Decision (ECE undefined): when the goal has never turned on in the data
(``goal_in_data=False``), ECE toward it is undefined (docs/method.md §4): no rollouts are run, every
candidate's ``ece`` is None, :attr:`RankResult.ece_defined` is False, the tie-break sentence
starts with "the goal has not appeared in the data yet" and the stated fallback decides.
The rollouts' uniform block is still drawn, so the amount of randomness a ranking consumes
does not depend on the data.

Decision: "non-zero ECE" means an estimate strictly above ``min_effect`` (default 0). With the
common random numbers of :mod:`hrc.ranking.ece`, a treatment that cannot reach the goal in the
model scores exactly 0, so the default separates "no effect" from "some effect" without a
noise threshold.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from hrc.graphs import SubgoalGraph
from hrc.ranking.context import RankContext, fallback_name, sentence
from hrc.ranking.hybrid import rank_hybrid
from hrc.ranking.models import check_model
from hrc.ranking.paths import weighted_distance_to_goal
# the options, the result types and their constants (hrc.ranking.result) stay importable from here
from hrc.ranking.result import (DEFAULT_MAX_ENUMERATE, H_NODES_ON_PATHS, H_WEIGHTED_PATH,  # noqa: F401
                                TIE_BREAKS, UNDEFINED_ECE, CandidateScore, RankOptions, RankResult)
from hrc.ranking.ties import Criterion, break_ties

BASE_RULES = ("random", "ece", "shortest-path", "hybrid")
ORACLE_PREFIX = "oracle-"
RULES = BASE_RULES + tuple(ORACLE_PREFIX + r for r in BASE_RULES)
"""Every rule name :func:`rank` accepts (the engine's config validates against this)."""

RULES_NEEDING_MECHANISMS = ("ece", "hybrid")


# --------------------------------------------------------------------------- entry point
def rank(rule: str, controllable: Iterable[int | str], intervened: Iterable[int | str], model: Any,
         goal: int | str, g_costs: Mapping[int | str, float] | Sequence[float] | None,
         rng: np.random.Generator, **options: Any) -> RankResult:
    """Rank the controllable set CS and choose the next intervention (docs/method.md §4).

    Args:
        rule: one of :data:`RULES`.
        controllable: CS, subgoal indices or names (trained, not yet intervened on), in the order
            they were accepted (the ``first-accepted`` tie-break reads that order).
        intervened: IS, indices or names (clamped on in every ECE rollout).
        model: ``.graph`` + ``.prob_on(x)`` (see :mod:`hrc.ranking.models`); a bare
            SubgoalGraph is enough for ``random`` and ``shortest-path``.
        goal: the final goal, index or name.
        g_costs: g per controllable subgoal (mapping by index or name, or one value per node);
            may be None only for ``random``.
        rng: the run's seeded numpy Generator (the only source of randomness).
        **options: fields of :class:`RankOptions`.
    """
    if rule not in RULES:
        raise ValueError(f"unknown ranking rule {rule!r}; valid: {', '.join(RULES)}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy Generator (np.random.default_rng(seed))")
    opts = RankOptions.from_kwargs(options)
    base = rule[len(ORACLE_PREFIX):] if rule.startswith(ORACLE_PREFIX) else rule
    graph = check_model(model, base in RULES_NEEDING_MECHANISMS, rule)
    goal_i = _resolve(graph, goal, "goal")
    accepted = list(dict.fromkeys(_resolve(graph, x, "controllable subgoal") for x in controllable))
    cs = sorted(accepted)
    is_ = frozenset(_resolve(graph, x, "intervened subgoal") for x in intervened)
    if not cs:
        raise ValueError("the controllable set is empty: there is nothing to rank "
                         "(the loop ends when CS is empty, docs/method.md §3)")
    overlap = sorted(is_.intersection(cs))
    if overlap:
        raise ValueError("subgoal(s) both intervened on and controllable: "
                         f"{', '.join(graph.names[i] for i in overlap)} (CS and IS are disjoint)")
    g = _resolve_costs(graph, cs, g_costs, rule, required=base != "random")
    ctx = RankContext(rule, graph, model, goal_i, cs, is_, g, rng, opts, {x: k for k, x in enumerate(accepted)})
    return {"random": _rank_random, "ece": _rank_ece, "shortest-path": _rank_shortest_path,
            "hybrid": rank_hybrid}[base](ctx)


# --------------------------------------------------------------------------- rules
def _rank_random(ctx: RankContext) -> RankResult:
    h = weighted_distance_to_goal(ctx.graph, ctx.goal)
    chosen = ctx.cs[int(ctx.rng.integers(len(ctx.cs)))]
    cands = [CandidateScore(x, None, None, ctx.g[x] if ctx.g else None, h[x], (x,), None,
                            ctx.g[x] + h[x] if ctx.g else None) for x in ctx.cs]
    why = (f"random rule: uniform seeded draw among the {len(ctx.cs)} controllable subgoal(s) "
           f"→ chose {ctx.name(chosen)}")
    return RankResult(ctx.rule, chosen, cands, why, [chosen], ece_defined=ctx.opts.goal_in_data)


def _rank_shortest_path(ctx: RankContext) -> RankResult:
    dist = weighted_distance_to_goal(ctx.graph, ctx.goal)
    h = {x: dist[x] for x in ctx.cs}
    cands = [CandidateScore(x, None, None, ctx.g[x], h[x], (x,), ctx.g[x] + h[x], ctx.g[x] + h[x]) for x in ctx.cs]
    chosen, steps = break_ties(ctx.cs, ctx.shortest_path_chain(h), ctx.rng, ctx.name)
    why = sentence("shortest-path (h = weighted path to the goal, edge weight = out-degree of its source)",
                    steps, ctx.name(chosen))
    return RankResult(ctx.rule, chosen, cands, why, [chosen], ece_defined=ctx.opts.goal_in_data)


def _rank_ece(ctx: RankContext) -> RankResult:
    dist = weighted_distance_to_goal(ctx.graph, ctx.goal)
    h = {x: dist[x] for x in ctx.cs}
    if ctx.skip_rollouts():
        cands = [CandidateScore(x, None, None, ctx.g[x], h[x], (x,), None, ctx.g[x] + h[x]) for x in ctx.cs]
        chosen, steps = break_ties(ctx.cs, ctx.fallback_chain(h), ctx.rng, ctx.name)
        prefix = f"ECE toward the goal is undefined: {UNDEFINED_ECE}; fell back to {fallback_name(ctx)}"
        return RankResult(ctx.rule, chosen, cands, sentence(prefix, steps, ctx.name(chosen)), [chosen],
                          ece_defined=False)
    est = ctx.effects([(frozenset([x]), frozenset()) for x in ctx.cs])
    ece = {x: float(est.ece[k]) for k, x in enumerate(ctx.cs)}
    cands = [CandidateScore(x, ece[x], float(est.se[k]), ctx.g[x], h[x], (x,), ece[x], ctx.g[x] + h[x])
             for k, x in enumerate(ctx.cs)]
    top = max(ece.values())
    if top > ctx.opts.min_effect:
        chain = [Criterion("highest ECE", lambda x: ece[x], maximize=True)] + ctx.fallback_chain(h)
        prefix = "ECE({x}, {}) from Monte-Carlo rollouts of the model"
    else:
        chain = ctx.fallback_chain(h)
        prefix = (f"all ECE = 0 (no controllable subgoal changes the goal within Δ = {ctx.opts.horizon} "
                  "model steps: the goal is not connected in the model yet, or farther than Δ); "
                  f"fell back to {fallback_name(ctx)}")
    chosen, steps = break_ties(ctx.cs, chain, ctx.rng, ctx.name)
    return RankResult(ctx.rule, chosen, cands, sentence(prefix, steps, ctx.name(chosen)), [chosen])


# --------------------------------------------------------------------------- helpers
def _resolve(graph: SubgoalGraph, x: Any, what: str) -> int:
    if isinstance(x, str):
        return graph.index(x)
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool) and 0 <= int(x) < graph.n:
        return int(x)
    raise ValueError(f"{what} {x!r} is neither a node name nor an index in 0..{graph.n - 1}")


def _resolve_costs(graph: SubgoalGraph, cs: list[int], g_costs: Any, rule: str,
                   required: bool) -> dict[int, float] | None:
    if g_costs is None:
        if required:
            raise ValueError(f"rule {rule!r} needs g_costs: the cost accumulated up to the iteration at which "
                             "each controllable subgoal became controllable")
        return None
    if isinstance(g_costs, Mapping):
        by_index = {_resolve(graph, k, "g_costs key"): v for k, v in g_costs.items()}
    else:
        values = list(g_costs)
        if len(values) != graph.n:
            raise ValueError(f"g_costs as a sequence needs one value per node ({graph.n}), got {len(values)}")
        by_index = dict(enumerate(values))
    missing = [graph.names[x] for x in cs if x not in by_index]
    if missing:
        raise ValueError(f"g_costs has no value for controllable subgoal(s) {', '.join(missing)}")
    out = {}
    for x in cs:
        v = by_index[x]
        if not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(float(v)) or v < 0:
            raise ValueError(f"g cost of {graph.names[x]!r} must be a finite number ≥ 0, got {v!r}")
        out[x] = float(v)
    return out
