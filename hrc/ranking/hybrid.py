"""The hybrid rule (HRC_h, docs/method.md §4): among the subsets S of CS with a non-zero ECE(S, CS∖S), the
one with the smallest g(S) + h(S); its members are then intervened on one per iteration (the plan)."""

from __future__ import annotations

import itertools
import math
from typing import Mapping

from hrc.ranking.context import RankContext, fallback_name, sentence
from hrc.ranking.ece import draw_uniforms, estimate_effects
from hrc.ranking.paths import PathCounter, weighted_distance_to_goal
from hrc.ranking.result import H_NODES_ON_PATHS, UNDEFINED_ECE, CandidateScore, RankResult
from hrc.ranking.ties import Criterion, break_ties

HYBRID_BATCH = 32
"""Subsets estimated per batch while searching in increasing g(S) + h(S)."""


def rank_hybrid(ctx: RankContext) -> RankResult:
    """HRC_h. The score g(S) + h(S) needs no rollouts, so subsets are estimated lazily in
    increasing score, in batches, until the best one with a non-zero effect is certain (every
    subset scoring no more than it has been estimated) and each member's best subset is known.

    Decision: the subset of *all* relevant members is estimated first; if even it has no
    effect, no other subset is searched. In a monotone model (AND/OR mechanisms with
    persistence, as the true and the SSD models are) switching more subgoals on can only
    raise the goal's probability, so then no subset can have an effect.
    """
    counter = PathCounter(ctx.graph, ctx.goal)
    if ctx.skip_rollouts():
        return _hybrid_fallback(ctx, f"ECE toward the goal is undefined: {UNDEFINED_ECE}", False, [], None, counter)
    relevant = [x for x in ctx.cs if counter.reaches_goal(x)]
    notes: list[str] = []
    if len(relevant) <= ctx.opts.max_enumerate:
        subsets = [c for k in range(1, len(relevant) + 1) for c in itertools.combinations(relevant, k)]
        greedy = False
        notes.append(f"{len(subsets)} non-empty subsets of the {len(relevant)} controllable subgoal(s) with an "
                     "estimated path to the goal")
    else:
        subsets = greedy_chain(relevant, counter, ctx.g)
        greedy = True
        notes.append(f"greedy search: {len(relevant)} controllable subgoals with a path to the goal exceed the "
                     f"enumeration bound {ctx.opts.max_enumerate}; searched every singleton and a chain of "
                     f"{len(subsets)} nested subsets, each adding the member that raises g(S) + h(S) least, "
                     f"instead of all {2 ** len(relevant) - 1}")
    if len(relevant) < len(ctx.cs):
        notes.append("controllable subgoals without an estimated path to the goal enter subsets only as "
                     "singletons: in the model's graph they cannot change ECE and would only enlarge h(S)")
    seen = set(subsets)
    subsets += [(x,) for x in ctx.cs if (x,) not in seen]     # singletons of every member, for the table
    base = {s: (max(ctx.g[x] for x in s) + counter.h(s)) for s in subsets}
    order = sorted(subsets, key=lambda s: (base[s], len(s), s))
    cs_set = frozenset(ctx.cs)
    uniforms = draw_uniforms(ctx.rng, ctx.opts.horizon, ctx.opts.n_rollouts, ctx.graph.n)
    info: dict[tuple[int, ...], tuple[float, float, float, int, float]] = {}

    def estimate(batch):
        est = estimate_effects(ctx.model, ctx.goal, ctx.intervened, [(frozenset(s), cs_set - frozenset(s)) for s in batch],
                               ctx.opts.n_rollouts, ctx.opts.horizon, None, ctx.opts.max_batch_elements, uniforms)
        for k, s in enumerate(batch):
            valid = est.ece[k] > ctx.opts.min_effect
            info[s] = (float(est.ece[k]), float(est.se[k]), max(ctx.g[x] for x in s), counter.h(s),
                       base[s] if valid else math.inf)

    full = tuple(relevant)
    estimate(([full] if relevant else []) + [(x,) for x in ctx.cs if (x,) != full])
    if relevant and not math.isfinite(info[full][4]):
        notes.append(f"switching on all {len(relevant)} relevant member(s) together has no effect on the goal "
                     f"within Δ = {ctx.opts.horizon} model steps, so no subset was searched further")
    else:
        while True:
            pending = [s for s in order if s not in info]
            if not pending:
                break
            frontier = base[pending[0]]
            best = min((v[4] for v in info.values()), default=math.inf)
            members_known = all(
                min((v[4] for s, v in info.items() if x in s), default=math.inf) < frontier
                or not any(x in s for s in pending) for x in ctx.cs)
            if best < frontier and members_known:
                break
            estimate(pending[:HYBRID_BATCH])
    notes.append(f"estimated ECE(S, CS∖S) for {len(info)} of the {len(subsets)} subsets, in increasing "
                 "g(S) + h(S), until the best one with a non-zero effect was certain")
    valid_sets = [s for s in info if math.isfinite(info[s][4])]

    def preference(s):     # deterministic preference among subsets containing a member, for the table
        return (info[s][4], -info[s][0], len(s), s)

    if valid_sets:
        cands = []
        for x in ctx.cs:
            s = min((s for s in valid_sets if x in s), key=preference, default=(x,))
            e, se, g_s, h_s, score = info[s]
            cands.append(CandidateScore(x, e, se, g_s, float(h_s), s, score, g_s + h_s, H_NODES_ON_PATHS))
        chain = [Criterion("lowest g(S) + h(S)", lambda s: info[s][4]),
                 Criterion("larger ECE(S, CS∖S)", lambda s: info[s][0], maximize=True),
                 Criterion("fewer members", lambda s: len(s))]
        if ctx.opts.tie_break == "first-accepted":   # stable sort: the subset of the earliest accepted members
            by_order = sorted(valid_sets, key=lambda s: sorted(ctx.accepted[x] for x in s))
            position = {s: k for k, s in enumerate(by_order)}
            chain.append(Criterion("first accepted", lambda s: position[s]))
        best, steps = break_ties(sorted(valid_sets, key=lambda s: (len(s), s)), chain, ctx.rng, ctx.set_name)
        plan = [i for i in ctx.graph.topological_order if i in best]
        prefix = (f"hybrid over the subsets S with non-zero ECE(S, CS∖S) ({len(valid_sets)} found); "
                  "g(S) = max member g, h(S) = nodes on the estimated paths from S to the goal")
        if greedy:
            prefix += " (greedy subset search, see notes)"
        return RankResult(ctx.rule, plan[0], cands, sentence(prefix, steps, ctx.set_name(best)), plan, notes)

    prefix = (f"no subset S of CS has a non-zero ECE(S, CS∖S) within Δ = {ctx.opts.horizon} model steps "
              "(the goal is not connected in the model, or farther than Δ)")
    return _hybrid_fallback(ctx, prefix, greedy, notes, info, counter)


def _hybrid_fallback(ctx: RankContext, reason: str, greedy: bool, notes: list[str],
                     info: dict | None, counter: PathCounter) -> RankResult:
    """No subset is eligible (or ECE is undefined): the fallback chain over single subgoals decides.

    The table then shows the h that decided: the weighted shortest path (inf = no path), and
    f = g + h; ECE is that of the singleton ({x}, CS∖{x}) where it was estimated.
    """
    dist = weighted_distance_to_goal(ctx.graph, ctx.goal)
    h = {x: dist[x] for x in ctx.cs}
    cands = []
    for x in ctx.cs:
        e, se = (info[(x,)][0], info[(x,)][1]) if info is not None and (x,) in info else (None, None)
        cands.append(CandidateScore(x, e, se, ctx.g[x], h[x], (x,), ctx.g[x] + h[x], ctx.g[x] + h[x]))
    chosen, steps = break_ties(ctx.cs, ctx.fallback_chain(h), ctx.rng, ctx.name)
    over = "" if ctx.opts.tie_break == "first-accepted" else " over single subgoals"
    prefix = f"{reason}; fell back to {fallback_name(ctx)}{over}"
    if greedy:
        prefix += " (greedy subset search, see notes)"
    return RankResult(ctx.rule, chosen, cands, sentence(prefix, steps, ctx.name(chosen)), [chosen], notes,
                      ece_defined=info is not None)


def greedy_chain(relevant: list[int], counter: PathCounter, g: Mapping[int, float]) -> list[tuple[int, ...]]:
    """Nested subsets S_1 ⊂ S_2 ⊂ … ⊂ relevant: S_{k+1} adds the member raising g(S) + h(S) least.

    Ties: lower own g, then lower index. Together with every singleton this is |CS|·2 subsets
    instead of 2^|CS|; it finds the optimum whenever the best subset is a singleton or is
    built of the members closest to the goal, and is otherwise an approximation.
    """
    chain: list[tuple[int, ...]] = []
    current: list[int] = []
    left = list(relevant)
    while left:
        def cost(x):
            s = current + [x]
            return (max(g[m] for m in s) + counter.h(s), g[x], x)
        nxt = min(left, key=cost)
        left.remove(nxt)
        current.append(nxt)
        chain.append(tuple(sorted(current)))
    return chain
