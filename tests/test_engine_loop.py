"""The engine loop: event schema, determinism, checkpoint/resume, Mini-Craft end to end."""

import json

import pytest

from hrc.engine import (EVENT_TYPES, Evaluated, Finished, GraphUpdated, HRCConfig, HRCEngine, InterventionChosen)
from tests.engine_fixtures import small, stream

COMMON = {"kind", "iteration", "probes", "probes_by_phase", "reference_probes", "wall"}
SPECIFIC = {
    "InterventionChosen": {"rule", "candidates", "tie_break", "chosen"},
    "InterventionSampled": {"intervention_set", "trajectories", "transitions", "probes_spent", "replay"},
    "GraphUpdated": {"edges", "added", "removed", "edge_scores", "shd_true", "shd_discoverable", "reachable", "levels"},
    "SubgoalsTrained": {"results", "controllable"},
    "Evaluated": {"goal", "episodes", "success", "eval_probes", "training_probes"},
    "Finished": {"reason"},
    "RecoveryStarted": {"subgoals", "failed_rounds", "parents", "held", "trajectories", "transitions", "probes_spent"},
}


def test_events_have_the_contract_schema_and_are_json():
    eng = HRCEngine(small())
    events = eng.run("end")
    kinds = [e.kind for e in events]
    # first iteration intervenes on nothing: sampling comes before any choice
    assert kinds[:3] == ["InterventionSampled", "GraphUpdated", "SubgoalsTrained"]
    assert events[0].intervention_set == []
    assert kinds[-1] == "Finished" and set(kinds) <= set(EVENT_TYPES)
    for ev in events:
        d = json.loads(json.dumps(ev.to_dict()))  # JSON-able as is
        assert COMMON | SPECIFIC[d["kind"]] <= set(d), d["kind"]
        assert set(d["probes_by_phase"]) == {"sampling", "exploration", "training", "evaluation"}
        assert d["probes"] == sum(d["probes_by_phase"].values())
        # the reference count leaves out reaching the interventions (and evaluation)
        assert d["reference_probes"] == d["probes_by_phase"]["exploration"] + d["probes_by_phase"]["training"]
    chosen = [e for e in events if isinstance(e, InterventionChosen)]
    assert chosen and all(c["subgoal"] for c in chosen[0].candidates)
    assert all(0 <= e.success <= 1 for e in events if isinstance(e, Evaluated))
    # the graph of the first iteration is the roots (children of A) only: oracle discovery, IS = {}
    g0 = next(e for e in events if isinstance(e, GraphUpdated))
    assert g0.reachable == ["x0"]


def test_same_seed_same_event_stream_synthetic():
    a, b = HRCEngine(small()), HRCEngine(small())
    assert stream(a.run("end")) == stream(b.run("end"))
    c = HRCEngine(small(seed=4))
    assert stream(c.run("end")) != stream(a.events)  # the seed matters


def test_same_seed_same_event_stream_minecraft_short_budget():
    cfg = dict(env="minecraft", discovery="ssd", goal="iron", budget=12_000, attempts_per_iteration=64,
               train_chunk_attempts=64)
    a, b = HRCEngine(small(**cfg)), HRCEngine(small(**cfg))
    ea, eb = a.run("end"), b.run("end")
    assert isinstance(ea[-1], Finished) and len(ea) > 3
    assert stream(ea) == stream(eb)


@pytest.mark.slow
def test_resumed_run_continues_exactly(tmp_path):
    cfg = small(env="minicraft", budget=30_000)
    whole = HRCEngine(cfg)
    whole.run("end")
    part = HRCEngine(cfg)
    part.run("iteration")
    part.run("iteration")
    part.step()  # stop mid-iteration, not only at a boundary
    part.save(tmp_path / "ck")
    resumed = HRCEngine.load(tmp_path / "ck")
    assert resumed.state == part.state
    resumed.run("end")
    assert stream(resumed.events) == stream(whole.events)


def test_corrupted_checkpoint_is_refused_untouched(tmp_path):
    eng = HRCEngine(small())
    eng.run("iteration")
    ck = eng.save(tmp_path / "ck")
    (ck / "torch.pt").write_bytes(b"not a torch file")
    before = {p.name: p.read_bytes() for p in ck.iterdir()}
    with pytest.raises(ValueError, match="corrupted"):
        HRCEngine.load(ck)
    assert {p.name: p.read_bytes() for p in ck.iterdir()} == before


def test_run_until_intervention_and_probe_budget():
    eng = HRCEngine(small())
    evs = eng.run("intervention")
    assert isinstance(evs[-1], InterventionChosen) and not eng.finished
    eng.run(until=eng.total_probes + 1)  # a probe count: stops once passed
    assert not eng.finished
    with pytest.raises(ValueError, match="until"):
        eng.run("forever")


@pytest.mark.slow
def test_minicraft_end_to_end_reaches_the_goal():
    # Mini-Craft (wood, stone -> pickaxe -> gold ore) with SSD discovery and the hybrid rule.
    # Measured: success 0.5 after ~115 k training probes and 0.9 at ~130 k (seed 0, 64 worlds);
    # a 400 k budget leaves a 3x margin, and 0.5 is the controllability threshold of docs/method.md §2.
    eng = HRCEngine(HRCConfig(env="minicraft", rule="hybrid", discovery="ssd", seed=0, budget=400_000))
    eng.run("end")
    assert eng.state.finish_reason == "goal controllable"
    assert eng.state.success >= 0.5
    assert eng.describe()["intervention_set"][-1] == "pickaxe"  # the goal's only parent was intervened on last
