"""Engine checkpoints: JSON for the loop state, torch state dicts (loaded with
``weights_only=True``) for the networks and optimisers, numpy ``.npz`` (loaded with
``allow_pickle=False``) for the replay buffers and the intervention data, and the event
log. A resumed engine continues exactly as the uninterrupted one: every generator state
is saved. The last discovery result is not stored: it is refitted from the saved data
(discovery is deterministic given the data).

A checkpoint is a folder ``checkpoint/`` holding ``state.json``, ``torch.pt``,
``arrays.npz`` and ``events.jsonl``. It is written only between two engine steps (a phase
boundary: every counter, buffer and event agrees), into ``checkpoint.tmp/`` first: every
file is fsynced, ``state.json`` is written last and records the size and SHA-256 of the
others, then the folder is renamed into place. So a crash, a kill or a full disk mid-save
leaves the previous checkpoint intact, and a half-written one is never read. (If the
process dies between the two renames of the swap, the complete ``checkpoint.tmp/`` is read
and later renamed into place.)

Loading validates everything before anything is written: the files against their recorded
checksums, the configuration and its world, and every value of the state (phase names,
subgoal indices, counts, array shapes and ranges, the event log's probes agreeing with the
probe counters). A checkpoint that fails any check is refused with one line (ValueError)
and the run directory is left as it is. ``state.json`` also records the world it belongs to
(environment spec, options, goal); :func:`check_belongs` refuses to continue a run folder from a
checkpoint whose world, configuration or event log is not that folder's own.

The loop state is :class:`hrc.engine.state.EngineState`, serialised by its own
``to_json``/``from_json`` (adding state: one field there). Arrays go in
:func:`_engine_arrays` / :func:`_load_arrays`.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from hrc.atomic import fsync_dir, open_new
from hrc.limits import MAX_TORCH_STATE_BYTES, check_npz, check_zip_size, loads_json

from hrc.engine.config import HRCConfig
from hrc.engine.events import Evaluated, event_from_dict
from hrc.engine.migration import RetiredSetting, migrate_config
from hrc.engine.state import EngineState, World, check_dict, check_float, check_int

CHECKPOINT_VERSION = 4
"""4: the configuration in groups (``ranking``, ``recovery``, ``policy.step_limit``) and the loop state's
``reachable`` and ``step_limits``. 3: the configuration holds only this engine's settings. 2: each file's
size and SHA-256 recorded. Versions 1 to 3 are read through :func:`migrate_checkpoint`."""
READABLE_VERSIONS = (1, 2, 3, 4)
FILES = ("state.json", "torch.pt", "arrays.npz", "events.jsonl")
DATA_FILES = FILES[1:]

RETIRED_STATE = ("pregoal_samplings_used", "pregoal_sampling_due", "zero_effect_resamples_used")
"""Loop-state fields of versions 1 and 2 kept only for settings :data:`hrc.engine.migration.RETIRED`; a
checkpoint that passed the configuration's migration holds them empty, and they are dropped."""
RENAMED_STATE = {"candidates": "reachable", "horizons": "step_limits"}
"""Loop-state fields of versions 1 to 3 under the names this engine gives them."""


def migrate_checkpoint(state: dict) -> dict:
    """A version 1 to 3 ``state.json`` as version 4: its configuration through
    :func:`hrc.engine.migration.migrate_config` (RetiredSetting, one line, when it cannot run here), the
    retired loop-state fields dropped and the renamed ones moved. A version 4 state is returned as it is."""
    if state.get("version") == CHECKPOINT_VERSION:
        return state
    out = dict(state, version=CHECKPOINT_VERSION, config=migrate_config(state.get("config")))
    for name in RETIRED_STATE:
        value = out.pop(name, None)
        if value:   # only a retired mechanism fills them, and its setting was refused above
            raise ValueError(f"state field {name} holds {value!r} in a run whose settings never use it")
    for old, new in RENAMED_STATE.items():
        if old in out:
            if new in out:
                raise ValueError(f"state.json holds both {old} and {new} (one field under two names)")
            out[new] = out.pop(old)
    return out


class CheckpointError(ValueError):
    """A checkpoint cannot be written or read; the message names the folder and the problem."""


# =========================================================================== writing
def _engine_arrays(engine) -> dict[str, np.ndarray]:
    arrays = {"data_x": engine.data_x, "data_xn": engine.data_xn, "data_a": engine.data_a}
    arrays.update(engine.learner.replay_arrays())
    return arrays


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_synced(path: Path, write: Callable[[Any], None]) -> None:
    # Created with O_EXCL in the folder this save just made: no name placed there beforehand is opened.
    with open_new(path, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())


def _remove(path: Path) -> None:
    """Remove a file, a folder or a symbolic link (the link itself: what it names is never touched)."""
    if path.is_symlink() or (os.path.lexists(path) and not path.is_dir()):
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def world_of(config: HRCConfig, goal: str) -> dict:
    """What a checkpoint records of the world it belongs to: the environment spec, its options and the goal."""
    return json.loads(json.dumps({"env": config.env, "env_options": config.to_dict().get("env_options"),
                                  "goal": goal}))


def save_engine(engine, directory: Path) -> Path:
    """Write the checkpoint atomically (see the module docstring). Call it between two steps only.

    A failed write (a full disk, an unwritable folder) removes its temporary folder, keeps the
    previous checkpoint and raises CheckpointError."""
    directory = Path(directory)
    tmp, old = _siblings(directory)
    _promote(directory)
    try:
        _remove(tmp)            # a save that did not finish, or a link placed at its name
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()             # exclusive: fails rather than reuse anything created at that name meanwhile
        state: dict[str, Any] = {"version": CHECKPOINT_VERSION, "config": engine.config.to_dict(),
                                 "world": world_of(engine.config, engine.names[engine.goal])}
        state.update(engine.state.to_json())
        state["wall"] = engine.wall
        state["rng"] = {"engine": engine.rng.bit_generator.state, "world": engine.world_rng.bit_generator.state,
                        "policy": engine.policy_rng.bit_generator.state}
        _write_synced(tmp / "torch.pt", lambda f: torch.save(engine.learner.torch_state(), f))
        _write_synced(tmp / "arrays.npz", lambda f: np.savez(f, **_engine_arrays(engine)))
        _write_synced(tmp / "events.jsonl", lambda f: f.write(
            "".join(json.dumps(ev.to_dict()) + "\n" for ev in engine.events).encode("utf-8")))
        state["files"] = {name: {"bytes": (tmp / name).stat().st_size, "sha256": _sha256(tmp / name)}
                          for name in DATA_FILES}
        _write_synced(tmp / "state.json", lambda f: f.write(json.dumps(state).encode("utf-8")))  # last: marks it complete
        fsync_dir(tmp)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        kept = "the previous checkpoint was kept" if directory.is_dir() else "there is no earlier checkpoint"
        raise CheckpointError(f"could not write the checkpoint {directory}: {e.strerror or e}; {kept}") from None
    try:
        if os.path.lexists(directory):
            _remove(old)
            directory.rename(old)
            tmp.rename(directory)   # a crash between these two renames: loading reads the complete tmp
            _remove(old)
        else:
            tmp.rename(directory)
    except OSError as e:
        raise CheckpointError(f"could not put the checkpoint {directory} in place: {e.strerror or e}") from None
    fsync_dir(directory.parent)
    return directory


def _siblings(directory: Path) -> tuple[Path, Path]:
    return directory.with_name(directory.name + ".tmp"), directory.with_name(directory.name + ".old")


def _complete(folder: Path) -> bool:
    """A folder whose save finished: every file present and matching state.json's manifest."""
    try:
        _verify(folder)
        return True
    except (ValueError, OSError):
        return False


def _promote(directory: Path) -> None:
    """After a crash mid-swap (no ``directory``), rename the newest complete save into place."""
    if os.path.lexists(directory):
        return
    tmp, old = _siblings(directory)
    for candidate in (tmp, old):
        if candidate.is_dir() and not candidate.is_symlink() and _complete(candidate):
            candidate.rename(directory)
            return


# =========================================================================== reading
def find_checkpoint(path: Path) -> Path:
    """The checkpoint folder to read for ``path`` (a run directory or a checkpoint folder);
    CheckpointError (FileNotFoundError-like wording) when there is none. Reads only."""
    path = Path(path)
    holds_files = path.is_dir() and any((path / f).exists() for f in FILES if f != "events.jsonl")  # run dirs have one too
    base = path if holds_files or not path.is_dir() else path / "checkpoint"   # a checkpoint, or a run directory
    if base.is_dir() and not base.is_symlink():
        return base
    tmp, old = _siblings(base)
    for candidate in (tmp, old):  # a save that died between its two renames
        if candidate.is_dir() and not candidate.is_symlink() and _complete(candidate):
            return candidate
    if tmp.exists():
        raise CheckpointError(f"{path} has no complete checkpoint: {tmp.name}/ is an unfinished save (the run "
                              "stopped or the disk filled before its first checkpoint was written); start the run again")
    raise CheckpointError(f"no checkpoint folder at {base}")


def _verify(directory: Path) -> dict:
    """Read state.json and check the other files against its manifest; returns the state."""
    for name in FILES:
        p = directory / name
        if p.is_symlink():
            raise ValueError(f"{name} is a symbolic link")
        if not p.is_file():
            raise ValueError(f"missing {name}")
    # nesting bounded as every JSON file read: a damaged state.json is a ValueError, never a RecursionError
    state = loads_json((directory / "state.json").read_text(encoding="utf-8"), "state.json")
    if not isinstance(state, dict):
        raise ValueError("state.json must hold a JSON object")
    version = state.get("version")
    if version not in READABLE_VERSIONS:
        raise ValueError(f"checkpoint version {version!r}, expected one of {READABLE_VERSIONS}")
    if version >= 2:
        files = check_dict(state.get("files"), "files")
        for name in DATA_FILES:
            rec = check_dict(files.get(name), f"files.{name}")
            size = (directory / name).stat().st_size
            if size != rec.get("bytes") or _sha256(directory / name) != rec.get("sha256"):
                raise ValueError(f"{name} does not match the size and checksum recorded in state.json "
                                 "(the file was changed or its save did not finish)")
    return state


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    check_npz(path, path.name)  # decompressed size bounded before reading
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def load_engine(cls, directory: Path):
    """Read, validate and rebuild an engine; CheckpointError naming the problem. Writes nothing."""
    directory = find_checkpoint(Path(directory))
    missing = [f for f in FILES if not (directory / f).is_file()]
    if missing:
        raise CheckpointError(f"checkpoint {directory} is incomplete: missing {', '.join(missing)}")
    try:
        state = migrate_checkpoint(_verify(directory))
        config = HRCConfig.from_dict(state["config"])
        check_zip_size(directory / "torch.pt", "torch.pt", MAX_TORCH_STATE_BYTES)  # before torch allocates
        tstate = torch.load(directory / "torch.pt", weights_only=True)
        arrays = _read_arrays(directory / "arrays.npz")
        events = [event_from_dict(json.loads(line)) for line in
                  (directory / "events.jsonl").read_text(encoding="utf-8").splitlines() if line.strip()]
    except RetiredSetting as e:
        raise CheckpointError(f"checkpoint {directory}: {e}; the run directory was left as it is") from None
    except ValueError as e:
        raise CheckpointError(f"checkpoint {directory} is corrupted or invalid: {e}") from None
    except Exception as e:  # torch's unpickler, zip and JSON readers each raise their own types on a damaged file
        raise CheckpointError(f"checkpoint {directory} is corrupted ({type(e).__name__}: {e}); "
                              "the run directory was left as it is") from None
    try:
        engine = cls(config)
    except (ValueError, KeyError, TypeError) as e:
        raise CheckpointError(f"checkpoint {directory}: its configuration cannot be run: {e}") from None
    recorded = state.get("world")   # absent from checkpoints written before it was recorded
    if recorded is not None and recorded != world_of(config, engine.names[engine.goal]):
        raise CheckpointError(f"checkpoint {directory} records the world {recorded} but its configuration "
                              f"builds {world_of(config, engine.names[engine.goal])}; the run directory was left as it is")
    try:
        _restore(engine, state, tstate, arrays, events)
    except (KeyError, ValueError, TypeError, RuntimeError, IndexError, OverflowError, AttributeError) as e:
        what = f"missing {e}" if isinstance(e, KeyError) else str(e)
        raise CheckpointError(f"checkpoint {directory} holds invalid values: {what}; "
                              "the run directory was left as it is") from None
    if engine.state.phase in ("choose", "train", "evaluate", "finish"):
        engine.result = engine._fit()  # the model the next phases read
    return engine


def check_belongs(run_dir: Path, engine) -> None:
    """Refuse (CheckpointError, one line) to continue ``run_dir`` from ``engine``, loaded from a checkpoint,
    when that checkpoint belongs to another run: a world (environment, options, goal) or a configuration
    other than the folder's summary.json records, or an event log that is not the start of the folder's
    events.jsonl (a ``checkpoint/`` copied in from another run's folder). Reads only.

    Decision: the budget may differ (``hrc run --resume DIR --budget N`` changes it and the next summary
    records it). A folder with no summary and no events holds nothing of its own yet: any checkpoint
    continues it. A torn or unreadable line of events.jsonl ends the comparison (a kill mid-line), and so
    does a shorter log: the resume rewrites events.jsonl from the checkpoint's log."""
    from hrc.engine.runs import EVENTS_FILE, MAX_EVENT_LINE_BYTES, SUMMARY_FILE, RunError, _read_summary, to_jsonable

    run_dir = Path(run_dir)

    def refuse(why: str) -> CheckpointError:
        return CheckpointError(f"{run_dir}: its checkpoint/ belongs to another run ({why}); not resumed, "
                               "nothing was changed")

    world = world_of(engine.config, engine.names[engine.goal])
    summary_path = run_dir / SUMMARY_FILE
    if os.path.lexists(summary_path):
        try:
            summary = _read_summary(summary_path)
        except RunError as e:
            raise CheckpointError(f"{run_dir}: cannot check that its checkpoint/ belongs to it: {e}") from None
        cfg = summary.get("config")
        if not isinstance(cfg, dict):
            raise refuse("summary.json records no configuration to check it against")
        theirs = {"env": cfg.get("env"), "env_options": cfg.get("env_options"), "goal": summary.get("goal")}
        if json.loads(json.dumps(to_jsonable(theirs))) != world:
            raise refuse(f"the folder's summary.json records the world {theirs}, the checkpoint {world}")
        mine = json.loads(json.dumps(to_jsonable(engine.config.to_dict())))
        try:
            recorded = migrate_config(json.loads(json.dumps(to_jsonable(cfg))))
        except (TypeError, ValueError) as e:
            raise refuse(f"summary.json's configuration cannot be read: {e}") from None
        diff = sorted(k for k in set(mine) | set(recorded) if k != "budget" and mine.get(k) != recorded.get(k))
        if diff:
            raise refuse(f"the folder's summary.json records other settings: {', '.join(diff)}")
    events_path = run_dir / EVENTS_FILE
    if not engine.events or events_path.is_symlink() or not events_path.is_file():
        return
    with open(events_path, "rb") as f:
        k = 0
        while k < len(engine.events):
            line = f.readline(MAX_EVENT_LINE_BYTES + 1)
            if not line.endswith(b"\n"):
                return                      # the end of the file, or a line cut short
            if not line.strip():
                continue
            try:
                theirs = to_jsonable(json.loads(line))
            except (ValueError, RecursionError):
                return
            ours = to_jsonable(engine.events[k].to_dict())
            if not isinstance(theirs, dict) or any(theirs[key] != ours[key] for key in theirs.keys() & ours.keys()):
                raise refuse(f"event {k + 1} of the folder's events.jsonl is not the checkpoint's event {k + 1}")
            k += 1


def _restore(engine, state: dict, tstate: dict, arrays: dict, events: list) -> None:
    engine.state = EngineState.from_json(state, World(engine.n, tuple(engine.names)))
    rng = check_dict(state["rng"], "rng")
    for key, gen in (("engine", engine.rng), ("world", engine.world_rng), ("policy", engine.policy_rng)):
        try:
            gen.bit_generator.state = rng[key]
        except (TypeError, ValueError, KeyError) as e:
            raise ValueError(f"rng.{key} is not a generator state ({e})") from None
    engine._wall_offset = check_float(state["wall"], "wall", 0)
    _load_arrays(engine, arrays)
    _load_learner(engine, tstate, arrays)
    _check_events(engine, events)
    engine.events = events


def _array(arrays: dict, key: str, shape: tuple, lo: int | None = None, hi: int | None = None) -> np.ndarray:
    """An array with the given shape (None = any length) whose values are finite and in [lo, hi)."""
    if key not in arrays:
        raise KeyError(f"array {key}")
    a = arrays[key]
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"array {key} has shape {a.shape}, expected {want}")
    if a.dtype.kind not in "biuf":
        raise ValueError(f"array {key} has dtype {a.dtype}, expected numbers")
    if a.size and a.dtype.kind == "f" and not np.isfinite(a).all():
        raise ValueError(f"array {key} holds non-finite numbers")
    if a.size and lo is not None and (a.min() < lo or a.max() >= hi):
        raise ValueError(f"array {key} holds values outside {lo}..{hi - 1}")
    return a


def _load_arrays(engine, arrays: dict) -> None:
    n, n_actions = engine.n, int(engine.world.n_actions)
    x = _array(arrays, "data_x", (None, n), 0, 2)
    k = len(x)
    engine.data_x = x.astype(np.uint8)
    engine.data_xn = _array(arrays, "data_xn", (k, n), 0, 2).astype(np.uint8)
    engine.data_a = _array(arrays, "data_a", (k,), 0, n_actions).astype(np.int64)


def _load_learner(engine, tstate: dict, arrays: dict) -> None:
    learner, n = engine.learner, engine.n
    if not isinstance(tstate, dict) or "n_levels" not in tstate:
        raise KeyError("torch.pt n_levels")
    levels = int(tstate["n_levels"])
    if not 1 <= levels <= n + 1:  # one level per hierarchy depth at most; a huge count would allocate that many nets
        raise ValueError(f"torch.pt n_levels {levels} is not in 1..{n + 1}")
    _array(arrays, "h_opt_parents", (n, n), 0, 2)
    _array(arrays, "h_level_of", (n,), -1, levels)
    _array(arrays, "h_is_and", (n,), 0, 2)
    learner.load_torch_state(tstate)
    for lv_index, lv in enumerate(learner.levels):
        for group in lv.opt.param_groups:  # optimiser moments must match their parameters, else the first step fails
            for p in group["params"]:
                for name, v in lv.opt.state.get(p, {}).items():
                    if torch.is_tensor(v) and v.dim() > 0 and v.shape != p.shape:
                        raise ValueError(f"torch.pt level {lv_index} optimiser state {name} has shape "
                                         f"{tuple(v.shape)}, expected {tuple(p.shape)}")
        prefix = f"replay{lv_index}."
        n_out = learner.n_actions if lv_index == 0 else n + 1
        ps = _array(arrays, prefix + "_pos_size", (2,))
        size = int(ps[1])
        _array(arrays, prefix + "goal", (size,), 0, n)
        _array(arrays, prefix + "action", (size,), 0, n_out)
        for f in ("reward", "discount"):
            _array(arrays, prefix + f, (size,))
        for f in ("obs", "next_obs"):
            _array(arrays, prefix + f, (size, learner.obs_dim))
        _array(arrays, prefix + "next_items", (size, n), 0, 2)
    learner.load_replay_arrays(arrays)


def _check_events(engine, events: list) -> None:
    """The event log must end where the counters stand: a checkpoint is taken between two steps,
    and the last event records the probes after its step."""
    for k, e in enumerate(events, 1):
        check_int(e.probes, f"event {k} ({e.kind}) probes")
        check_int(e.iteration, f"event {k} ({e.kind}) iteration")
        if isinstance(e, Evaluated):
            check_float(e.success, f"event {k} (Evaluated) success", 0, 1)
            check_int(e.training_probes, f"event {k} (Evaluated) training_probes")
    total = engine.state.total_probes
    last = events[-1].probes if events else 0
    if last != total:
        raise ValueError(f"the event log ends at {last:,} probes but the counters hold {total:,} (the checkpoint "
                         "was not taken between two steps, so the run cannot resume exactly)")
    if len(engine.data_a) != max((getattr(e, "total_transitions", 0) for e in events), default=0):
        raise ValueError(f"the intervention data holds {len(engine.data_a):,} transitions but the event log "
                         "records a different total")
    previous = 0
    for e in events:
        if isinstance(e, Evaluated):
            if not 0 <= e.success <= 1 or e.training_probes < 0 or e.probes < previous:
                raise ValueError(f"event log: an evaluation at iteration {e.iteration} has success {e.success}, "
                                 f"probes {e.probes} (must lie in [0, 1] and not decrease)")
            previous = e.probes
