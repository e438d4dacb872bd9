"""Shared test fixtures for the app's tests: a small hand-made world, and the events of runs
the real engine recorded (``assets/runs/``), so no test depends on fabricated events."""

from __future__ import annotations

import json
from pathlib import Path

from hrc.graphs import SubgoalGraph

REPO_ROOT = Path(__file__).resolve().parent.parent
RECORDED_RUNS = REPO_ROOT / "assets" / "runs"

# The iron chain of 2D-Minecraft (8 subgoals, all AND): a small valid world to upload.
IRON_NAMES = ("wood", "stone", "stick", "stone pickaxe", "coal", "iron ore", "iron", "silver ore")
IRON_PARENTS = {"stick": ["wood"], "stone pickaxe": ["stick", "stone"], "coal": ["stone pickaxe"],
                "iron ore": ["stone pickaxe"], "silver ore": ["stone pickaxe"], "iron": ["coal", "iron ore"]}
IRON_GOAL = "iron"


def iron_chain_graph() -> SubgoalGraph:
    edges = [(p, c) for c, ps in IRON_PARENTS.items() for p in ps]
    return SubgoalGraph.from_edges(IRON_NAMES, edges, IRON_GOAL, "and")


def recorded_events(name: str = "tree-hybrid") -> list[dict]:
    """The events.jsonl of a shipped run the engine recorded (real, not hand-made)."""
    path = RECORDED_RUNS / name / "events.jsonl"
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def recorded_run_names() -> list[str]:
    return sorted(p.name for p in RECORDED_RUNS.iterdir() if (p / "events.jsonl").is_file())
