"""``hrc discover``'s data: intervention sampling with controllers (the oracle, or any object of the
``act(batch_idx, targets) -> actions`` protocol) through the project's one sampler
(:func:`hrc.sampling.sampler.sample_plans`), on the growing-chain plans of
:func:`hrc.sampling.plans.chain_plans`, returned as :class:`~hrc.discovery.data.TransitionData`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from hrc.discovery.data import TransitionData
from hrc.sampling.plans import DEFAULT_CHAIN, chain_plans
from hrc.sampling.sampler import MAX_RECORDED_TRAJECTORIES, RANDOM_PLAY, Controller, ControllerReacher, sample_plans


@dataclass
class CollectedData:
    """Transitions plus the cost of collecting them."""

    data: TransitionData
    probes: dict[str, int]            # {"reach", "exploration", "total"}
    trajectories: int
    failed: int                       # trajectories where some reach hit its limit (see the module docstring)
    kept: int                         # transitions kept (= len(data))
    per_target: dict[str, int] = field(default_factory=dict)   # kept transitions per first target ("A": random play)
    replay: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"trajectories": self.trajectories, "failed": self.failed, "transitions": self.kept,
                "probes": dict(self.probes), "per_target": dict(self.per_target)}


def collect_interventions(world, controllers: Controller | Mapping[int, Controller], intervention_set: Sequence[int],
                          n_samples: int, delta: int, rng: np.random.Generator, *,
                          random_play: bool | None = None, chain: int | None = DEFAULT_CHAIN, record: int = 0,
                          progress=None) -> CollectedData:
    """Collect intervention data with controllers (see the module docstring).

    Each member x gets ``n_samples`` trajectories following the growing chain of :func:`chain_plans` (``chain``
    segments at most; None: all members). The world is reseeded from ``rng`` first, so the same ``rng`` state gives
    the same data. ``record`` > 0 keeps that many trajectories as replay dicts
    {"target", "layout", "steps": [{"agent", "items", "action", "phase"}]} (names, not indices).
    """
    n = world.n_subgoals
    iv = sorted({int(x) for x in intervention_set})
    for x in iv:
        if not 0 <= x < n:
            raise ValueError(f"intervened subgoal index {x} is out of range for {n} subgoals")
    if not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    if not isinstance(delta, (int, np.integer)) or delta < 1:
        raise ValueError(f"delta must be a positive integer, got {delta!r}")
    if chain is not None and (not isinstance(chain, (int, np.integer)) or chain < 1):
        raise ValueError(f"chain must be a positive integer (or None: every member), got {chain!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy Generator (np.random.default_rng(seed))")
    if record > MAX_RECORDED_TRAJECTORIES:
        raise ValueError(f"record at most {MAX_RECORDED_TRAJECTORIES} trajectories")
    if random_play is None:
        random_play = not iv
    plans = chain_plans(iv, int(n_samples), rng, random_play=random_play, chain=chain)
    world.reset(seed=int(rng.integers(2**31 - 1)))
    describe = world.describe_layout
    out = sample_plans(world, ControllerReacher(world, controllers, rng), plans, int(delta),
                       n_replay=int(record), describe=describe, progress=progress)
    if len(out.action) == 0:
        raise ValueError("intervention sampling kept no transitions (every trajectory failed or never acted "
                         "on an object); raise n_samples or delta")
    names = tuple(world.ev_names)
    data = TransitionData(out.x_t, out.x_next, out.action, frozenset(iv), names)
    jobs = ([RANDOM_PLAY] if random_play else []) + iv
    per_target = {("A" if j == RANDOM_PLAY else names[j]): int(np.count_nonzero(out.tags == j)) for j in jobs}
    probes = {"reach": out.reach_probes, "exploration": out.explore_probes,
              "total": out.reach_probes + out.explore_probes}
    replay = [{"target": "A" if r["target"] == RANDOM_PLAY else names[r["target"]], "layout": r["layout"],
               "steps": [dict(s, items=[names[j] for j in s["items"]]) for s in r["steps"]]} for r in out.replay]
    return CollectedData(data, probes, out.trajectories, out.failed, len(data), per_target, replay)
