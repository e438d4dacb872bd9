"""Engine checkpoints: JSON for the loop state, torch state dicts (loaded with
``weights_only=True``) for the networks and optimisers, numpy ``.npz`` (loaded with
``allow_pickle=False``) for the replay buffers and the intervention data, and the event
log. A resumed engine continues exactly as the uninterrupted one: every generator state
is saved. The last discovery result is not stored: it is refitted from the saved data
(discovery is deterministic given the data).

Files are written to a temporary sibling folder and renamed into place, so a crash
mid-save leaves the previous checkpoint intact; a corrupted checkpoint is refused with a
clear message and nothing in the run directory is touched.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch

from hrc.engine.config import HRCConfig
from hrc.engine.events import event_from_dict

CHECKPOINT_VERSION = 1
FILES = ("state.json", "torch.pt", "arrays.npz", "events.jsonl")


def _int_keys(d: dict) -> dict:
    return {int(k): v for k, v in d.items()}


def save_engine(engine, directory: Path) -> Path:
    directory = Path(directory)
    tmp = directory.with_name(directory.name + ".tmp")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    state = {
        "version": CHECKPOINT_VERSION,
        "config": engine.config.to_dict(),
        "phase": engine.phase, "iteration": engine.iteration,
        "intervened": engine.intervened, "controllable": engine.controllable,
        "hierarchy": {str(k): list(v) for k, v in engine.hierarchy.items()},
        "candidates": engine.candidates,
        "set_aside": {str(k): list(v) for k, v in engine.set_aside.items()},
        "stats": {str(k): v for k, v in engine.stats.items()},
        "g_costs": {str(k): v for k, v in engine.g_costs.items()},
        "cum_cost": engine.cum_cost, "plan": engine.plan, "probes": engine.probes,
        "round_attempts": engine.round_attempts, "stall_rounds": engine.stall_rounds,
        "recovery": {"failed_rounds": {str(k): v for k, v in engine.failed_rounds.items()},
                     "recovered_with": {str(k): v for k, v in engine.recovered_with.items()},
                     "queue": engine.recovery_queue, "held": engine.recovery_held},
        "empty_recoveries": [[list(k), v] for k, v in engine.empty_recoveries.items()],
        "goal_extra_used": engine.goal_extra_used, "success": engine.success,
        "finish_reason": engine.finish_reason, "edges": [list(e) for e in engine.edges],
        "trained_order": engine.trained_order, "wall": engine.wall,
        "rng": {"engine": engine.rng.bit_generator.state, "world": engine.world_rng.bit_generator.state,
                "policy": engine.policy_rng.bit_generator.state},
    }
    (tmp / "state.json").write_text(json.dumps(state))
    torch.save(engine.learner.torch_state(), tmp / "torch.pt")
    arrays = {"data_x": engine.data_x, "data_xn": engine.data_xn, "data_a": engine.data_a}
    arrays.update(engine.learner.replay_arrays())
    np.savez(tmp / "arrays.npz", **arrays)
    with open(tmp / "events.jsonl", "w") as f:
        for ev in engine.events:
            f.write(json.dumps(ev.to_dict()) + "\n")
    if directory.exists():
        old = directory.with_name(directory.name + ".old")
        if old.exists():
            shutil.rmtree(old)
        directory.rename(old)
        tmp.rename(directory)
        shutil.rmtree(old)
    else:
        tmp.rename(directory)
    return directory


def load_engine(cls, directory: Path):
    directory = Path(directory)
    if (directory / "checkpoint" / "state.json").is_file():  # a run directory: use its checkpoint
        directory = directory / "checkpoint"
    if not directory.is_dir():
        raise FileNotFoundError(f"no checkpoint folder at {directory}")
    missing = [f for f in FILES if not (directory / f).is_file()]
    if missing:
        raise ValueError(f"checkpoint {directory} is incomplete: missing {', '.join(missing)}")
    try:
        state = json.loads((directory / "state.json").read_text())
        if state.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"checkpoint version {state.get('version')!r}, expected {CHECKPOINT_VERSION}")
        # a checkpoint written before HRCConfig.episode_memory existed ran without it (its networks' inputs)
        config = HRCConfig.from_dict({"episode_memory": False, **state["config"]})
        tstate = torch.load(directory / "torch.pt", weights_only=True)
        with np.load(directory / "arrays.npz", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        events = [event_from_dict(json.loads(line)) for line in
                  (directory / "events.jsonl").read_text().splitlines() if line.strip()]
    except ValueError as e:
        raise ValueError(f"checkpoint {directory} is corrupted or invalid: {e}") from None
    except Exception as e:  # torch's unpickler, zip and JSON readers each raise their own types on a damaged file

        raise ValueError(f"checkpoint {directory} is corrupted ({type(e).__name__}: {e}); "
                         "the run directory was left as it is") from None
    engine = cls(config)
    try:
        engine.phase, engine.iteration = state["phase"], int(state["iteration"])
        engine.intervened = [int(i) for i in state["intervened"]]
        engine.controllable = [int(i) for i in state["controllable"]]
        engine.hierarchy = {k: tuple(v) for k, v in _int_keys(state["hierarchy"]).items()}
        engine.candidates = [int(i) for i in state["candidates"]]
        engine.set_aside = {k: tuple(v) for k, v in _int_keys(state["set_aside"]).items()}
        engine.stats = _int_keys(state["stats"])
        engine.g_costs = {k: float(v) for k, v in _int_keys(state["g_costs"]).items()}
        engine.cum_cost = float(state["cum_cost"])
        engine.plan = [int(i) for i in state["plan"]]
        engine.probes = {k: int(v) for k, v in state["probes"].items()}
        engine.round_attempts, engine.stall_rounds = int(state["round_attempts"]), int(state["stall_rounds"])
        rec = state.get("recovery", {})  # absent in checkpoints written before recovery existed
        engine.failed_rounds = {k: int(v) for k, v in _int_keys(rec.get("failed_rounds", {})).items()}
        engine.recovered_with = {k: [int(i) for i in v] for k, v in _int_keys(rec.get("recovered_with", {})).items()}
        engine.recovery_queue = [int(i) for i in rec.get("queue", [])]
        engine.recovery_held = [int(i) for i in rec.get("held", [])]
        engine.empty_recoveries = {tuple(int(i) for i in k): int(v) for k, v in state.get("empty_recoveries", [])}
        engine.goal_extra_used, engine.success = int(state["goal_extra_used"]), float(state["success"])
        engine.finish_reason = state["finish_reason"]
        engine.edges = [tuple(e) for e in state["edges"]]
        engine.trained_order = list(state["trained_order"])
        engine.rng.bit_generator.state = state["rng"]["engine"]
        engine.world_rng.bit_generator.state = state["rng"]["world"]
        engine.policy_rng.bit_generator.state = state["rng"]["policy"]
        engine.data_x = arrays["data_x"].astype(np.uint8)
        engine.data_xn = arrays["data_xn"].astype(np.uint8)
        engine.data_a = arrays["data_a"].astype(np.int64)
        engine.learner.load_torch_state(tstate)
        engine.learner.load_replay_arrays(arrays)
        engine.events = events
        engine._wall_offset = float(state["wall"])
    except (KeyError, ValueError, TypeError, RuntimeError) as e:
        raise ValueError(f"checkpoint {directory} does not fit its configuration ({type(e).__name__}: {e})") from None
    if engine.phase in ("choose", "train", "evaluate", "finish") and engine.intervened is not None:
        engine.result = engine._fit()  # the model the next phases read
    return engine
