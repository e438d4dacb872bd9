"""Helpers shared by the engine and ranking tests: the small test configurations, event streams
without their timings, hand-made transitions, the exact-resume check."""

from __future__ import annotations

import copy

import numpy as np

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.config import RankingConfig
from hrc.policies import PolicyConfig

VOLATILE = ("wall", "fit_seconds")  # timings: the only fields allowed to differ between identical runs

SMALL = dict(env="tree:b=2,d=3", discovery="oracle", rule="hybrid", seed=3, budget=40_000, num_envs=16,
             samples_per_iteration=16, delta=10, attempts_per_iteration=200, train_chunk_attempts=100,
             eval_episodes=16, ranking=RankingConfig(rollouts=32), goal_extra_attempts=200,
             policy=PolicyConfig(replay_capacity=20_000, replay_capacity_high=5_000))
"""A configuration small enough for a test: a 7-node tree on the true graph, short phases."""

WIDE = dict(env="tree:b=3,d=2", rule="random", seed=1, budget=60_000, attempts_per_iteration=60,
            train_chunk_attempts=30, ranking=RankingConfig(rollouts=16), goal_extra_attempts=60)
"""What :func:`small_wide` changes: a tree b=3, d=2 (9 leaves, 3 middle nodes, 1 goal) and rounds of
60 attempts, few enough that a round can end with its subgoal not yet controllable."""


def small(**kw) -> HRCConfig:
    """:data:`SMALL`, with ``kw`` changed (its groups copied: no two configurations share one)."""
    return HRCConfig(**copy.deepcopy({**SMALL, **kw}))


def small_wide(**kw) -> HRCConfig:
    """:data:`SMALL` with :data:`WIDE`, with ``kw`` changed."""
    return small(**{**WIDE, **kw})


def stream(events) -> list[dict]:
    """Events as dicts without their timings: equal for identical runs."""
    out = []
    for ev in events:
        d = ev.to_dict() if hasattr(ev, "to_dict") else dict(ev)
        for k in VOLATILE:
            d.pop(k, None)
        out.append(d)
    return out


def transitions_from_rows(rows, names, actions=None):
    """(X_t, X_{t+1}, actions) of a hand-made transition table.

    ``rows`` are ``(items before, items after, count)``: ``count`` copies of one transition, the
    items named by ``names``; the actions are all 0 unless given."""
    x, xn = [], []
    for before, after, count in rows:
        for _ in range(count):
            x.append([n in before for n in names])
            xn.append([n in after for n in names])
    x, xn = np.array(x, dtype=np.uint8), np.array(xn, dtype=np.uint8)
    a = np.zeros(len(x), dtype=np.int64) if actions is None else actions
    return x, xn, a


def assert_resume_is_exact(cfg, tmp_path, whole: HRCEngine | None = None) -> HRCEngine:
    """A run stopped after two interventions, saved and loaded, ends exactly as the run made in one
    go (same config, same state at the stop, same event stream); returns the whole run. ``whole``:
    that run, finished, where a test has made it already."""
    if whole is None:
        whole = HRCEngine(cfg)
        whole.run("end")
    assert whole.config == cfg and whole.finished
    part = HRCEngine(cfg)
    part.run("intervention")
    part.run("intervention")
    part.save(tmp_path / "ck")
    resumed = HRCEngine.load(tmp_path / "ck")
    assert resumed.config == cfg and resumed.state == part.state
    resumed.run("end")
    assert stream(resumed.events) == stream(whole.events)
    return whole
