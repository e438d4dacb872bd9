"""The sampling plans of the project, built in one place: what each trajectory of an intervention
sampling achieves before its Δ random steps (:func:`hrc.sampling.sampler.sample_plans` runs them).

A trajectory follows a **plan**: a sequence of *segments*; a segment is a tuple of intervened
subgoals achieved in turn (under persistence each stays on: do(X = 1)), followed by Δ random
primitive actions whose transitions are recorded.

* The engine's plan for intervention set IS is one segment, IS in level order (docs/method.md §3:
  "achieve the members of IS in turn, then explore Δ steps").
* ``hrc discover`` intervenes on many subgoals at once (``--interventions all``); its plan
  for a member x is the **growing chain** (x), (y1), (y2), ...: achieve x, explore Δ,
  achieve y1 (x stays held), explore Δ, ... over the other members in seeded random order.
  Each exploration segment then holds a growing set of interventions, so an AND subgoal
  with k parents on k separate branches is made by random steps once all k are held.

* A recovery (:mod:`hrc.engine.recovery`) serves its queued candidates with
  :func:`targeted_plans`; a recovery with nothing reachable uses :func:`empty_plans`; a sampling
  before a blind choice (``ranking.blind_samplings``) uses :func:`factorial_plans`.

Decision (``chain``, how many segments a discover trajectory has): default ``None`` = every
member of the intervention set. A later segment whose targets are all held already (made
on the way, as prerequisites of earlier members) is skipped: it would intervene on nothing
new. The cost grows with |IS|² per discover call (|IS| members × |IS| segments × Δ);
``chain`` caps it. Two members held together at most is not enough: an AND with 3 parents on
separate branches is never discovered (on ``recipes:hrc/data/hard/and3_branches.json`` SSD
misses all 3 of lantern's parents with chain 2 and finds all 3 with the full chain).

With ``random_play`` (``hrc discover``'s default: only when the intervention set is empty, HRC's
first iteration), ``n_samples`` trajectories of pure random play (the action root A) are added.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

Plan = list[tuple[int, ...]]
"""One trajectory's plan: the segments of held subgoals achieved in turn before Δ random steps."""

DEFAULT_CHAIN = None
"""Segments per discover trajectory: None = every member of the intervention set (see the module docstring)."""



def intervention_plans(targets: Sequence[int], newest: int, n: int, new_only: int) -> list[Plan]:
    """The engine's plans for intervention set IS (``targets``, in level order): every member in turn,
    then Δ random steps; the last ``new_only`` of the ``n`` trajectories hold the newest member alone
    (HRCConfig.new_only_fraction). The full plans come first, so replayed trajectories show the whole
    intervention set."""
    plans = [[tuple(targets)]] * (n - new_only)
    if new_only:
        plans += [[(newest,)]] * new_only
    return plans


def chain_plans(intervention_set: Sequence[int], n_samples: int, rng: np.random.Generator, *,
                random_play: bool, chain: int | None = DEFAULT_CHAIN) -> list[list[tuple[int, ...]]]:
    """Plans of ``hrc discover``: per member x, ``n_samples`` growing chains (x), (y1), ... (see the module docstring).

    ``chain`` caps the segments per trajectory (None: every member). Random-play plans are one empty segment.
    """
    iv = list(intervention_set)
    links = len(iv) if chain is None else max(1, min(int(chain), len(iv)))
    plans: list[list[tuple[int, ...]]] = [[()] for _ in range(n_samples)] if random_play else []
    others = np.array(iv, dtype=np.int64)
    for x in iv:
        for _ in range(n_samples):
            rest = rng.permutation(others[others != x])[: links - 1]
            plans.append([(int(x),)] + [(int(y),) for y in rest])
    return plans



def targeted_plans(queue: Sequence[int], hierarchy, held: list[int], count: int,
                   rng: np.random.Generator) -> list[Plan]:
    """A recovery due to failing candidates (``queue``), serving them in turn: every held member outside
    the candidate's estimated parents (``hierarchy``) with probability 1/2; the parents all held in
    two trajectories of three, and in the third all but one of them (each left out in turn); in the
    held set's level order."""
    coin = rng.random((count, len(held))) < 0.5
    plans = []
    for k in range(count):
        estimated = set(hierarchy.get(queue[k % len(queue)], ()))
        parents = [i for i in held if i in estimated]
        left_out = parents[(k // 3) % len(parents)] if parents and k % 3 == 2 else None
        plans.append([tuple(i for i, c in zip(held, coin[k]) if i != left_out and (c or i in parents))])
    return plans


def empty_plans(held: list[int], n: int) -> list[Plan]:
    """An empty recovery's 3n plans: a third holds all of IS ∪ CS; a third one member alone (with what
    its policy makes on the way); a third all but one member, so an AND parent confounded with the
    others is seen off while they are on."""
    plans = [[tuple(held)]] * n
    plans += [[(held[k % len(held)],)] for k in range(n)]
    plans += [[tuple(i for i in held if i != held[k % len(held)])] for k in range(n)]
    return plans


def factorial_plans(held: Sequence[int], controllable: Sequence[int], n: int, rng: np.random.Generator) -> list[Plan]:
    """A blind-phase sampling's n plans: every member of IS, and each member of CS with probability 1/2
    (from the run's generator), in the held set's order. Each pair of CS members is then held together
    in a quarter of the trajectories and apart in the rest, so a goal that needs several of them shows
    up, and the all-data model can tell which of them it needed."""
    cs = set(controllable)
    keep = rng.random((n, len(held))) < 0.5
    return [[tuple(i for i, k in zip(held, row) if i not in cs or k)] for row in keep]
