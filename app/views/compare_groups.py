"""Compare groups by world and method: runs of different worlds are never pooled.

The engine's :func:`hrc.engine.compare.describe_run` names a run's method (``hybrid+ssd``, ``ppo``);
the app adds the world (environment spec and goal, from the run's summary) and, for a branch made
in Explore, the choice it changed. Runs are then pooled only within one (world, method, branch).

Decision: the page draws one figure and one table per world, never one figure across worlds:
probe counts of different worlds are not comparable, and the legend would not say which is which.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

UNKNOWN_WORLD = "unknown world"


def world_of(summary: dict) -> str:
    """The world a run was made on: its environment spec, plus the goal where one was chosen."""
    cfg = summary.get("config") if isinstance(summary.get("config"), dict) else {}
    env = cfg.get("env", summary.get("env"))
    goal = cfg.get("goal", summary.get("goal"))
    if not isinstance(env, str) or not env:
        return UNKNOWN_WORLD
    return f"{env} · goal {goal}" if isinstance(goal, str) and goal else env


def branch_label(summary: dict) -> str | None:
    """"branch at iteration k: X" for a run branched in Explore (``summary["branch"]``), else None."""
    b = summary.get("branch")
    if not isinstance(b, dict):
        return None
    return f"branch at it {b.get('iteration')}: {b.get('choice')}"


def with_world_groups(infos: Sequence) -> dict[str, list]:
    """{world: [RunInfo with group = method (+ branch)]}, worlds in first-seen order.

    Two runs share a group only when they share world, method and branch, so a group's mean
    is over seeds of one configuration."""
    out: dict[str, list] = {}
    for info in infos:
        summary = info.run.summary if isinstance(info.run.summary, dict) else {}
        label = branch_label(summary)
        group = f"{info.group} · {label}" if label else info.group
        out.setdefault(world_of(summary), []).append(replace(info, group=group))
    return out
