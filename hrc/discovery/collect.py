"""Intervention sampling (HRC.md §3): the data HRC collects for discovery.

``collect_interventions(world, controllers, intervention_set, n_samples, delta, rng)``
runs, for every member x of the intervention set, ``n_samples`` trajectories in which x is
achieved by its controller (an intervention do(X_x = 1): under persistence it stays on)
and then up to ``delta`` random primitive actions are taken. The transitions of the random
steps are recorded.

Decision (what is kept): only the random-step transitions, and in crafting worlds only
those where the agent acted on an object (pickup/transform on an object cell, the
world's ``acted_on_object``) — moves never change a subgoal, so they carry no
information about the structure (the public reference code keeps the same rows). In
the synthetic world every action addresses a node and every step is kept.

Decision (samples per intervened variable, ``chain``): every member x gets ``n_samples``
trajectories. A trajectory achieves x (its controller achieves x's prerequisites on the
way), takes Δ random steps, then achieves ``chain − 1`` further members drawn at random
(seeded) from the intervention set, each followed by Δ random steps. Default chain = 2:
with one member per trajectory, an AND subgoal whose parents lie on different branches
(earrings = silver + diamond in 2D-Minecraft) is never made by random steps, because
no single member's prerequisites hold both parents — measured on 2D-Minecraft with all
18 recipes: SSD-L0 SHD against the discoverable graph 4–6 with chain 1, 0 with chain 2.
With ``random_play`` (default: only when the intervention set is empty, HRC's first
iteration), ``n_samples`` trajectories of pure random play (the action root A) are added.

Decision (episode limits): with chain = 1 a trajectory lives inside one episode of the
world (``world.max_steps``): an unfinished reach is abandoned (counted in ``failed``) and
random steps stop at the end of the episode. With chain > 1 the trajectory continues past
the episode limit (the batched worlds never auto-reset) and each reach gets at most
``world.max_steps`` steps.

Probes (system probes, HRC.md §2) are counted per phase: ``reach`` (steps spent achieving
the intervention) and ``exploration`` (the random steps, kept or not). The worlds are
stepped in batches of ``world.num_envs``; a world whose trajectory is over idles until the
batch ends and those idle steps are not probes.

Controllers follow a small protocol: ``controller.act(batch_idx, targets) -> actions``
(``batch_idx`` int array of world indices, ``targets`` the subgoal index each of those
worlds must achieve); the oracle controller and learned policies both fit it. Pass one
controller for all targets or a mapping {subgoal index: controller}.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol, Sequence

import numpy as np

from hrc.discovery.data import TransitionData

DEFAULT_DELTA = 50
"""Random steps after each achieved intervention (the public reference value)."""

DEFAULT_CHAIN = 2
"""Intervened subgoals achieved per trajectory (see the module docstring)."""

RANDOM_PLAY = -1
"""Target code of a random-play trajectory (the action root A)."""

MAX_RECORDED_TRAJECTORIES = 1000


class Controller(Protocol):
    def act(self, batch_idx: np.ndarray, targets: np.ndarray) -> np.ndarray: ...


@dataclass
class CollectedData:
    """Transitions plus the cost of collecting them."""

    data: TransitionData
    probes: dict[str, int]            # {"reach", "exploration", "total"}
    trajectories: int
    failed: int                       # trajectories whose target was not achieved in the episode
    kept: int                         # transitions kept (= len(data))
    per_target: dict[str, int] = field(default_factory=dict)   # kept transitions per target name ("A": random play)
    replay: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"trajectories": self.trajectories, "failed": self.failed, "transitions": self.kept,
                "probes": dict(self.probes), "per_target": dict(self.per_target)}


def _controller_for(controllers, target: int):
    if isinstance(controllers, Mapping):
        if target not in controllers:
            raise ValueError(f"no controller given for intervened subgoal index {target}")
        return controllers[target]
    return controllers


def collect_interventions(world, controllers: Controller | Mapping[int, Controller], intervention_set: Sequence[int],
                          n_samples: int, delta: int, rng: np.random.Generator, *,
                          random_play: bool | None = None, chain: int = DEFAULT_CHAIN, record: int = 0,
                          progress=None) -> CollectedData:
    """Collect intervention data (see the module docstring).

    ``chain`` > 1: each trajectory achieves its member and then up to ``chain - 1`` other
    members of the intervention set (seeded random order), each followed by ``delta``
    random steps. ``record`` > 0 keeps that many trajectories as replay dicts
    {"target", "layout", "steps": [{"agent", "items", "action", "phase"}]}.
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
    if not isinstance(chain, (int, np.integer)) or chain < 1:
        raise ValueError(f"chain must be a positive integer, got {chain!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy Generator (np.random.default_rng(seed))")
    if record > MAX_RECORDED_TRAJECTORIES:
        raise ValueError(f"record at most {MAX_RECORDED_TRAJECTORIES} trajectories")
    if random_play is None:
        random_play = not iv
    jobs = ([RANDOM_PLAY] if random_play else []) + iv
    first = np.repeat(np.array(jobs, dtype=np.int64), int(n_samples))
    # per trajectory the sequence of members it achieves (RANDOM_PLAY-padded)
    links = max(1, min(int(chain), len(iv)))
    plan = np.full((len(first), links), RANDOM_PLAY, dtype=np.int64)
    plan[:, 0] = first
    if links > 1:
        others = np.array(iv, dtype=np.int64)
        for r in np.flatnonzero(first >= 0):
            rest = rng.permutation(others[others != first[r]])[: links - 1]
            plan[r, 1:1 + len(rest)] = rest
    names = tuple(world.ev_names)
    B = world.num_envs
    xs, xn, acts, tgt_rows = [], [], [], []
    probes = {"reach": 0, "exploration": 0}
    failed = 0
    replay: list[dict] = []
    reach_limit = int(world.max_steps)
    for start in range(0, len(first), B):
        chunk = plan[start:start + B]
        k = len(chunk)
        world.reset(seed=int(rng.integers(2**31 - 1)))
        seq = np.full((B, links), RANDOM_PLAY, dtype=np.int64)
        seq[:k] = chunk
        link = np.zeros(B, dtype=np.int64)
        targets = seq[:, 0].copy()
        # phase 0 reach, 1 explore, 2 done
        phase = np.where(targets == RANDOM_PLAY, 1, 0)
        phase[k:] = 2
        explored = np.zeros(B, dtype=np.int64)
        reach_steps = np.zeros(B, dtype=np.int64)
        rec = [i for i in range(k) if len(replay) + i < record]
        traces = {i: {"target": names[targets[i]] if targets[i] >= 0 else "A",
                      "layout": world.describe_layout(i) if hasattr(world, "describe_layout") else None,
                      "steps": []} for i in rec}
        items = world.items
        while (phase < 2).any():
            reach = np.flatnonzero(phase == 0)
            # targets already held (e.g. made on the way) switch to exploration at once
            phase[reach[items[reach, targets[reach]]]] = 1
            reach = np.flatnonzero(phase == 0)
            explore = np.flatnonzero(phase == 1)
            if reach.size == 0 and explore.size == 0:
                break
            actions = rng.integers(world.n_actions, size=B).astype(np.int64)
            for tgt in np.unique(targets[reach]):
                sel = reach[targets[reach] == tgt]
                actions[sel] = np.asarray(_controller_for(controllers, int(tgt)).act(sel, targets[sel]),
                                          dtype=np.int64)
            before = items
            _, items, t = world.step(actions)
            probes["reach"] += int(reach.size)
            probes["exploration"] += int(explore.size)
            acted = np.asarray(world.acted_on_object, dtype=bool)
            keep = explore[acted[explore]]
            if keep.size:
                xs.append(before[keep])
                xn.append(items[keep])
                acts.append(actions[keep])
                tgt_rows.append(seq[keep, 0])
            for i in rec:
                if phase[i] < 2:
                    step = {"action": int(actions[i]), "items": [names[j] for j in np.flatnonzero(items[i])],
                            "phase": "reach" if phase[i] == 0 else "explore"}
                    if hasattr(world, "agent_pos"):
                        step["agent"] = [int(v) for v in world.agent_pos[i]]
                    traces[i]["steps"].append(step)
            explored[explore] += 1
            reach_steps[reach] += 1
            # an exploration segment ends after delta steps (or at the episode limit when not chaining):
            # move on to the next member of the chain, or finish
            seg_end = explore[(explored[explore] >= delta) | ((links == 1) & (t[explore] >= reach_limit))]
            link[seg_end] += 1
            nxt_ok = seg_end[link[seg_end] < links]
            nxt_ok = nxt_ok[seq[nxt_ok, np.minimum(link[nxt_ok], links - 1)] >= 0]
            phase[seg_end] = 2
            if nxt_ok.size:
                targets[nxt_ok] = seq[nxt_ok, link[nxt_ok]]
                phase[nxt_ok] = 0
                explored[nxt_ok] = 0
                reach_steps[nxt_ok] = 0
            reached = reach[items[reach, targets[reach]]]
            phase[reached] = 1
            give_up = np.flatnonzero((phase == 0) & ((reach_steps >= reach_limit) | ((links == 1) & (t >= reach_limit))))
            failed += int(give_up.size)
            phase[give_up] = 2
        replay.extend(traces[i] for i in rec)
        if progress is not None:
            progress.update(k)
    if xs:
        x_t = np.concatenate(xs).astype(np.uint8)
        x_next = np.concatenate(xn).astype(np.uint8)
        action = np.concatenate(acts)
        tg = np.concatenate(tgt_rows)
    else:
        raise ValueError("intervention sampling kept no transitions (every trajectory failed or never acted "
                         "on an object); raise n_samples or delta")
    data = TransitionData(x_t, x_next, action, frozenset(iv), names)
    per_target = {("A" if j == RANDOM_PLAY else names[j]): int(np.count_nonzero(tg == j)) for j in jobs}
    probes["total"] = probes["reach"] + probes["exploration"]
    return CollectedData(data, probes, int(len(first)), failed, len(data), per_target, replay)
