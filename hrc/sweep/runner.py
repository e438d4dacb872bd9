"""``hrc sweep``: worlds × rules × seeds of HRC runs into standard run directories, resumable.

Layout of a sweep folder::

    sweep.json                 what was asked (worlds, rules, seeds, discovery, budget, settings)
    table.csv, table.json      one row per ended run (hrc.sweep.table), rewritten as runs end
    runs/<world>/<rule>/seed<k>/   the same files ``hrc run`` writes (events, curve, summary, checkpoint)

Every run is the run ``hrc run --env WORLD --rule RULE --discovery D --seed K --budget B
--set ...`` would make (the configuration is built by the same function), so a sweep's
run directory can be opened, compared and resumed like any other.

Resuming (rerun the same command): a run whose summary says it finished is skipped; one
with a checkpoint continues from it (exactly, as ``hrc run --resume``); one without a
checkpoint (killed before its first iteration ended) starts again. A run directory whose
configuration differs from the one asked for is refused with a clear message, never mixed.

Reuse rule (:func:`hrc.provenance.run_mismatch`): a run folder, finished or resumable, stands
for the run asked for only when its configuration and the code version recorded in its
summary.json match this process's. Decision: a configuration that differs is always refused
(the folder holds another experiment: the user asked for something else, so a silent rerun
would destroy it); a code version that differs (or is missing: a run recorded before runs
kept one) is refused too by default, in one line naming both versions, because rerunning
costs hours and the old figures may be wanted, and ``stale="rerun"`` (``hrc sweep
--rerun-stale``; the benchmarks pass it, whose job is figures of the current code) runs such
runs again from scratch with this code. A half-done run of other code is never resumed
into a mix of two engines.

Backends: :func:`hrc.parallel.run_tasks` (this process, a local process pool, or Ray), the
executor ``hrc cost`` uses too. Each run is one task.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

from hrc.atomic import write_text_atomic
from hrc.parallel import run_tasks

SPEC_FILE = "sweep.json"
RUNS_DIR = "runs"
DEFAULT_DISCOVERY = "ssd"
DEFAULT_BUDGET = 2_000_000
_SLUG_MAX = 48


@dataclass(frozen=True)
class SweepSpec:
    """What to run: every (world, rule, seed). ``settings`` are ``--set KEY=VALUE`` strings
    (any HRCConfig field; ``ranking.X``, ``recovery.X``, ``policy.X`` for a group's settings), applied
    to every run."""

    worlds: tuple[str, ...]
    rules: tuple[str, ...]
    seeds: tuple[int, ...]
    discovery: str = DEFAULT_DISCOVERY
    budget: int = DEFAULT_BUDGET
    settings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("worlds", "rules", "seeds", "settings"):
            value = getattr(self, name)
            if isinstance(value, (str, int)):
                value = (value,)
            object.__setattr__(self, name, tuple(value))
        if not self.worlds:
            raise ValueError("sweep: no worlds given (--world SPEC)")
        if not self.rules:
            raise ValueError("sweep: no rules given (--rules hybrid,random)")
        if not self.seeds:
            raise ValueError("sweep: no seeds given (--seeds 0-7)")
        for s in self.seeds:
            if not isinstance(s, int) or isinstance(s, bool) or s < 0:
                raise ValueError(f"sweep: seeds must be integers ≥ 0, got {s!r}")
        if len(set(self.worlds)) != len(self.worlds) or len(set(self.rules)) != len(self.rules) \
                or len(set(self.seeds)) != len(self.seeds):
            raise ValueError("sweep: a world, rule or seed is listed twice")
        if not isinstance(self.budget, int) or isinstance(self.budget, bool) or self.budget <= 0:
            raise ValueError(f"sweep: budget must be a positive number of system probes, got {self.budget!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep (picklable: sent to workers)."""

    world: str
    rule: str
    seed: int
    discovery: str
    budget: int
    settings: tuple[str, ...]
    directory: str
    config: dict = field(default_factory=dict, compare=False)   # HRCConfig.to_dict()
    restart: bool = field(default=False, compare=False)         # stale: start again from scratch


def world_slug(world: str) -> str:
    """A folder name for a world spec: readable, filesystem-safe, unique per spec.

    Decision: the spec's characters outside [A-Za-z0-9._-] become "_"; a file path is
    shortened to its file name; a short hash of the full spec is appended whenever the name
    was shortened (a path, or over 48 characters), so two specs never share a folder."""
    kind, _, rest = world.partition(":")
    shortened = False
    if kind in ("recipes", "graph") and rest:
        path, _, options = rest.partition(",")
        rest = Path(path).stem + ("," + options if options else "")
        shortened = True
    text = kind + ("_" + rest if rest else "")
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_.") or "world"
    if len(slug) > _SLUG_MAX:
        slug, shortened = slug[:_SLUG_MAX].rstrip("_."), True
    if shortened:
        slug += "-" + hashlib.sha1(world.encode()).hexdigest()[:6]
    return slug


def build_run_config(world: str, rule: str, seed: int, discovery: str, budget: int,
                     settings: Sequence[str]):
    """The HRCConfig of one run, built exactly as ``hrc run`` builds it from its options."""
    from hrc.engine.cli import build_config
    args = argparse.Namespace(config=None, env=world, goal=None, layout=None, rule=rule,
                              discovery=discovery, seed=seed, budget=budget, set=list(settings))
    return build_config(args)


def plan_runs(spec: SweepSpec, out_dir: str | Path) -> list[RunTask]:
    """Every run of the sweep in table order (world, rule, seed), configurations validated
    up front (a bad world or setting is reported before anything runs)."""
    out = Path(out_dir)
    tasks = []
    for world in spec.worlds:
        slug = world_slug(world)
        for rule in spec.rules:
            for seed in spec.seeds:
                cfg = build_run_config(world, rule, seed, spec.discovery, spec.budget, spec.settings)
                directory = out / RUNS_DIR / slug / rule / f"seed{seed}"
                tasks.append(RunTask(world, rule, seed, spec.discovery, spec.budget, spec.settings,
                                     str(directory), cfg.to_dict()))
    return tasks


# ----------------------------------------------------------------------------- one run
STALE_POLICIES = ("refuse", "rerun")


def run_state(task: RunTask, stale: str = "refuse") -> str:
    """"finished", "checkpoint" (resumable), "new", or "stale" (made by other code; only with
    ``stale="rerun"``, else refused), from what the run directory holds."""
    from hrc.engine.runs import CHECKPOINT_DIR, SUMMARY_FILE
    from hrc.provenance import code_version
    d = Path(task.directory)
    summary = _read_json(d / SUMMARY_FILE)
    has_checkpoint = (d / CHECKPOINT_DIR / "state.json").is_file()
    if summary is not None and (summary.get("finished") or has_checkpoint):
        _check_same_config(task, summary.get("config"))
        saved = summary.get("code_version")
        if saved != code_version():
            if stale == "rerun":
                return "stale"
            made = "records no code version (made before runs recorded one)" if saved is None \
                else f"was made by code version {saved}"
            raise ValueError(f"sweep: {task.directory} {made}, this code is {code_version()}; "
                             f"pass --rerun-stale to run it again with this code, or use another --out folder")
        if summary.get("finished"):
            return "finished"
    if has_checkpoint:
        return "checkpoint"
    return "new"


def execute_run(task: RunTask) -> dict:
    """Run (or resume, or skip) one run and return its table row. Runs in a worker."""
    from hrc.engine.config import HRCConfig
    from hrc.engine.engine import HRCEngine
    from hrc.engine.recording import record_run
    from hrc.engine.runs import CHECKPOINT_DIR
    from hrc.sweep.table import row_for_run

    cpu0 = time.process_time()
    state = "stale" if task.restart else run_state(task)
    d = Path(task.directory)
    if state == "stale":
        from hrc.provenance import clear_run_folder
        clear_run_folder(d)
        state = "new"
    if state != "finished":
        if state == "checkpoint":
            try:
                engine = HRCEngine.load(d / CHECKPOINT_DIR)
            except (ValueError, OSError, KeyError) as e:
                raise ValueError(f"sweep: cannot resume {d}: {e}") from None
            _check_same_config(task, engine.config.to_dict())
        else:
            # Nothing resumable: any files a killed first iteration left are rewritten.
            engine = HRCEngine(HRCConfig.from_dict(dict(task.config)))
            d.mkdir(parents=True, exist_ok=True)
        # A finished engine (killed after its last checkpoint, before its summary) only gets
        # its files and summary rewritten: record_run steps nothing then.
        record_run(engine, d, resume=True, progress=False)
    row = row_for_run(task)
    # CPU of this process for this call (a resumed run: only the part run now).
    row["cpu_seconds"] = round(time.process_time() - cpu0, 2)
    return row


def _check_same_config(task: RunTask, saved: dict | None) -> None:
    if saved is None or not task.config:
        return
    if not isinstance(saved, dict):   # a summary.json edited between resumes
        raise ValueError(f"sweep: {task.directory}/summary.json holds no configuration object; "
                         "use another --out folder")
    from hrc.provenance import config_differences
    diff = config_differences(task.config, saved)
    if diff:
        raise ValueError(f"sweep: {task.directory} holds a run with other settings ({', '.join(diff)}); "
                         f"use another --out folder or the same options as before")


def _read_json(path: Path) -> dict | None:
    """A JSON object file of the sweep folder, None when absent or unreadable; nesting bounded as
    every JSON file read (a file edited between resumes is refused, never a RecursionError)."""
    from hrc.limits import MAX_SUMMARY_FILE_BYTES, loads_json

    try:
        if path.stat().st_size > MAX_SUMMARY_FILE_BYTES:
            return None
        data = loads_json(path.read_text(encoding="utf-8"), str(path))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


# ----------------------------------------------------------------------------- the sweep
Progress = Callable[[int, int], None]


def _is_sweep_spec(spec) -> bool:
    """What sweep.json's "spec" must be for its lists to be merged: lists of names and seeds."""
    if not isinstance(spec, dict):
        return False
    for key in ("worlds", "rules", "settings"):
        if key in spec and not (isinstance(spec[key], list) and all(isinstance(v, str) for v in spec[key])):
            return False
    seeds = spec.get("seeds", [])
    return isinstance(seeds, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in seeds)


def _refuse_run_folder(out: Path) -> None:
    """A sweep folder holds runs in runs/<world>/<rule>/seed<k>/; one holding a run's own files (a folder
    ``hrc run`` wrote) is refused before anything is written, so the run's files are never touched."""
    from hrc.engine.runs import CHECKPOINT_DIR, CURVE_FILE, EVENTS_FILE, SUMMARY_FILE

    held = sorted(f for f in (SUMMARY_FILE, CHECKPOINT_DIR, EVENTS_FILE, CURVE_FILE) if os.path.lexists(out / f))
    if held:
        raise ValueError(f"--out {out} is a run folder ({', '.join(held)}), not a sweep folder; "
                         "use another --out folder")


def _check_spec_file(spec: SweepSpec, out: Path) -> None:
    path = out / SPEC_FILE
    if path.exists():
        old = _read_json(path)
        old_spec = old.get("spec") if old is not None else None
        if not _is_sweep_spec(old_spec):
            raise ValueError(f"{path} is not a sweep file (an object with a 'spec' of worlds, rules and seeds "
                             "lists); use another --out folder")
        for key in ("discovery", "budget", "settings"):
            if old_spec.get(key) != spec.to_dict()[key]:
                raise ValueError(f"{out} holds a sweep with {key}={old_spec.get(key)!r}, this one has "
                                 f"{spec.to_dict()[key]!r}; its runs would not be comparable: use another --out folder")
    # Worlds, rules and seeds may grow: the file records the union of everything asked so far.
    merged = spec.to_dict()
    if path.exists():
        old_spec = (_read_json(path) or {}).get("spec", {})
        for key in ("worlds", "rules", "seeds"):
            merged[key] = list(dict.fromkeys(list(old_spec.get(key, [])) + merged[key]))
    write_text_atomic(path, json.dumps({"format": "hrc-sweep", "spec": merged}, indent=2) + "\n")


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, workers: int = 1, ray: str | None = None,
              progress: Progress | None = None, stale: str = "refuse") -> "pd.DataFrame":
    """Run (or resume) every run of ``spec`` under ``out_dir``; return the table of this
    sweep's runs (also written to table.csv / table.json, with the rows of earlier parts of
    the same folder). ``progress(done_runs, total_runs)`` is called at the start and after
    each run; finished runs count as done at the start. ``stale``: what to do with a run
    folder made by another code version, "refuse" (a ValueError before anything runs) or
    "rerun" (start it again; see the module's reuse rule)."""
    if stale not in STALE_POLICIES:
        raise ValueError(f"sweep: stale must be one of {STALE_POLICIES}, got {stale!r}")
    from hrc.sweep.table import read_sweep, row_for_run, table_rows, write_table

    out = Path(out_dir)
    tasks = plan_runs(spec, out)       # validates every configuration before anything is written
    _refuse_run_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_spec_file(spec, out)
    rows = table_rows(out)             # earlier parts of this folder stay in the table
    todo = []
    for t in tasks:
        state = run_state(t, stale)
        if state == "finished":
            row = row_for_run(t)
            row["cpu_seconds"] = rows.get(row["run"], {}).get("cpu_seconds")
            rows[row["run"]] = row
        else:
            todo.append(replace(t, restart=True) if state == "stale" else t)
    total = len(tasks)
    done_before = total - len(todo)
    if progress:
        progress(done_before, total)

    def collect(row: dict, done: int) -> None:
        rows[row["run"]] = row
        write_table(out, rows.values())
        if progress:
            progress(done_before + done, total)

    write_table(out, rows.values())
    run_tasks(execute_run, todo, collect, workers=workers, ray=ray)
    table = read_sweep(out)
    mine = {run_name(t) for t in tasks}
    return table[table["run"].isin(mine)].reset_index(drop=True)


def run_name(task: RunTask) -> str:
    """The run directory relative to the sweep folder (the table's "run" column)."""
    parts = Path(task.directory).parts
    return "/".join(parts[-4:])          # runs/<world>/<rule>/seed<k>
