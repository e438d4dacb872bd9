"""A small hand-made run (event dicts in the engine's format) over the iron chain of 2D-Minecraft.

Its only use is the last fallback of the default page (``app.runs.load_default_run``) when no
recorded run ships; tests use recorded runs and ``tests/run_fixtures.py`` instead. The numbers
are illustrative, not measured; the shipped recorded runs (``assets/runs/``) are made by the
real engine.
"""

from __future__ import annotations

import numpy as np

from hrc.graphs import SubgoalGraph

SAMPLE_NAMES = ("wood", "stone", "stick", "stone pickaxe", "coal", "iron ore", "iron", "silver ore")
SAMPLE_PARENTS = {"stick": ["wood"], "stone pickaxe": ["stick", "stone"], "coal": ["stone pickaxe"],
                  "iron ore": ["stone pickaxe"], "silver ore": ["stone pickaxe"], "iron": ["coal", "iron ore"]}
SAMPLE_GOAL = "iron"


def sample_graph() -> SubgoalGraph:
    edges = [(p, c) for c, ps in SAMPLE_PARENTS.items() for p in ps]
    return SubgoalGraph.from_edges(SAMPLE_NAMES, edges, SAMPLE_GOAL, "and")


def _replay(rng: np.random.Generator, items: list[str], n: int = 3) -> list[dict]:
    out = []
    for _ in range(n):
        r, c = int(rng.integers(1, 9)), int(rng.integers(1, 9))
        steps = []
        for _ in range(8):
            r = int(np.clip(r + rng.integers(-1, 2), 1, 8))
            c = int(np.clip(c + rng.integers(-1, 2), 1, 8))
            steps.append({"agent": [r, c], "items": list(items), "action": int(rng.integers(0, 6))})
        out.append({"layout": None, "steps": steps})
    return out


def sample_events(seed: int = 0) -> list[dict]:
    """Events of one complete run with rule 'hybrid' (deterministic for a seed)."""
    rng = np.random.default_rng(seed)
    g = sample_graph()
    events: list[dict] = []
    probes = {"sampling": 0, "exploration": 0, "training": 0, "evaluation": 0}
    wall = [0.0]

    def emit(kind: str, iteration: int, **payload) -> None:
        wall[0] += 0.7
        total = sum(probes.values())
        events.append({"kind": kind, "iteration": iteration, "probes": total, "probes_by_phase": dict(probes),
                       "reference_probes": total - probes["sampling"] // 3, "wall": round(wall[0], 2), **payload})

    # The order of interventions a targeted rule would pick on this graph.
    plan = [None, "wood", "stone", "stick", "stone pickaxe", "coal", "iron ore"]
    intervened: list[str] = []
    controllable: set[str] = set()
    est_edges = set()
    for it, choice in enumerate(plan):
        if choice is not None:
            cands = sorted(controllable)
            scores = []
            for c in cands:
                on_path = c in g.ancestors(g.goal) or c == g.goal_name
                ece = round(float(0.1 + 0.2 * on_path + 0.05 * rng.random()), 3) if it > 2 else 0.0
                scores.append({"subgoal": c, "ece": ece, "ece_se": round(float(0.02 + 0.02 * rng.random()), 3),
                               "g": it, "h": 1 + int(rng.integers(0, 4)), "subset": [c],
                               "score": ece if it > 2 else -it})
            tie = ("every candidate has ECE 0 (the goal is not yet connected): the tie is broken by the "
                   "seeded generator, uniformly") if it <= 2 else "no tie"
            emit("InterventionChosen", it, rule="hybrid", candidates=scores, tie_break=tie, chosen=choice)
            intervened.append(choice)
            controllable.discard(choice)
        spent = int(2000 + 1500 * len(intervened) + rng.integers(0, 500))
        probes["sampling"] += spent // 2
        probes["exploration"] += spent - spent // 2
        emit("InterventionSampled", it, intervention_set=list(intervened), trajectories=128,
             transitions=int(spent * 0.3), probes_spent=spent, replay=_replay(rng, intervened))
        # Discovery finds the children whose parents are all intervened on (plus noise early).
        known = set(intervened)
        added = []
        for i, name in enumerate(g.names):
            ps = [g.names[p] for p in g.parents[i]] or ["A"]
            if all(p == "A" or p in known for p in ps):
                for p in ps:
                    if (p, name) not in est_edges:
                        est_edges.add((p, name))
                        added.append([p, name])
        extra = [["wood", "stone"]] if it == 1 else []
        removed = [["wood", "stone"]] if it == 2 else []
        edges = sorted(est_edges | {tuple(e) for e in extra})
        true = set(g.edge_names(include_action=True))
        est = {tuple(e) for e in edges}
        shd = {"shd": len(true - est) + len(est - true), "missing": len(true - est), "extra": len(est - true)}
        reachable = sorted(n for n in g.names if n not in known and n not in controllable
                           and all(p == "A" or p in known for p, c in edges if c == n)
                           and any(c == n for _, c in edges))
        levels = {n: lv for n, lv in zip(g.names, g.levels()) if n in known | controllable | set(reachable)}
        emit("GraphUpdated", it, edges=[list(e) for e in edges], added=added + extra, removed=removed,
             edge_scores={f"{s}->{t}": round(float(0.6 + 0.4 * rng.random()), 3) for s, t in edges},
             shd_true=shd, shd_discoverable=dict(shd), reachable=reachable, levels=levels)
        results = []
        for r in reachable:
            tr = int(3000 + rng.integers(0, 4000))
            probes["training"] += tr
            succ = round(float(0.55 + 0.4 * rng.random()), 3)
            results.append({"subgoal": r, "attempts": int(tr // 15), "success": succ, "probes": tr,
                            "accepted": succ > 0.4})
            controllable.add(r)
        emit("SubgoalsTrained", it, results=results, controllable=sorted(controllable | set(intervened)))
        probes["evaluation"] += 500
        success = 0.0 if SAMPLE_GOAL not in controllable else round(float(0.6 + 0.3 * rng.random()), 3)
        emit("Evaluated", it, goal=SAMPLE_GOAL, episodes=50, success=success, eval_probes=500,
             training_probes=probes["training"])
        if SAMPLE_GOAL in controllable:
            break
    emit("Finished", events[-1]["iteration"], reason="goal controllable")
    return events


def sample_summary() -> dict:
    return {"name": "sample (hand-made)", "config": {"env": "sample", "rule": "hybrid", "discovery": "ssd",
                                                     "seed": 0, "goal": SAMPLE_GOAL},
            "true_graph": sample_graph().to_dict(), "hand_made": True}
