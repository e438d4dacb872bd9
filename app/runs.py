"""Run directories in the app: the shipped recorded runs, the run a page opens, a run's world.

Runs are read only through ``hrc.engine.runs.load_run`` (the project's one reader of
``events.jsonl`` / ``curve.csv`` / ``summary.json``), shipped runs and uploads alike. A run's world
(its ground-truth graph) is taken from the graph stored in its summary.json, or rebuilt from its env
spec, made upload-safe first (:mod:`app.upload_safety`).

This is the app's one import for run data: the parts it is built from are re-exported here, so
pages import ``app.runs`` only. Uploaded zips are validated and extracted by :mod:`app.run_uploads`,
the session's temporary folders are :mod:`app.session_folders`, downloads :mod:`app.run_downloads`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from app.run_downloads import estimated_graph_json, events_jsonl, run_to_zip, slug, zip_directory
from app.run_uploads import (MAX_MEMBER_BYTES, MAX_WORLD_FILE_BYTES, MAX_ZIP_BYTES, MAX_ZIP_MEMBERS, RUN_FILES,
                             WORLD_FILE_SUFFIXES, extract_run_zip, remove_upload, upload_error)
from app.session_folders import (MAX_SESSION_FOLDERS, SESSION_KEY, SESSION_MAX_AGE_S, SESSION_PREFIX, SessionTemp,
                                 prune_session_folders, session_temp)
from app.upload_safety import (MAX_UPLOAD_SUBGOALS, SERVER_PATH_REFUSED, WORLD_DIR, check_app_world_path,
                               safe_upload_summary, scrub_paths, shown_spec, upload_safe_spec)
from hrc.engine.runs import RunError  # the project's one run error (no torch: hrc.engine loads lazily)
from hrc.graphs import GraphError, SubgoalGraph, graph_from_json

__all__ = [
    "BENCHMARK_RUNS_DIR", "DEFAULT_RUN_PREFERENCE", "MAX_MEMBER_BYTES", "MAX_SESSION_FOLDERS", "MAX_UPLOAD_SUBGOALS",
    "MAX_WORLD_FILE_BYTES", "MAX_ZIP_BYTES", "MAX_ZIP_MEMBERS", "REPO_ROOT", "RUNS_DIR", "RUN_FILES",
    "SERVER_PATH_REFUSED", "SESSION_KEY", "SESSION_MAX_AGE_S", "SESSION_PREFIX", "WORLD_DIR", "WORLD_FILE_SUFFIXES",
    "LoadedRun", "RunError", "SessionTemp", "benchmark_groups", "check_app_world_path", "estimated_graph_json",
    "events_jsonl", "extract_run_zip", "load_default_run", "load_run_dir", "load_run_zip", "load_shipped",
    "no_shipped_run_message", "prune_session_folders", "remove_upload", "run_to_zip", "safe_upload_summary",
    "session_temp", "shipped_runs", "slug", "true_graph_of", "upload_error", "zip_directory",
]

REPO_ROOT = Path(__file__).resolve().parent.parent
RUNS_DIR = REPO_ROOT / "assets" / "runs"
BENCHMARK_RUNS_DIR = REPO_ROOT / "assets" / "benchmark_runs"
"""Curves of the benchmark runs (``benchmarks/bench_baselines.py --ship``): HRC and the baselines on
one world, several seeds each, for the Compare page. One sub-folder per world, one run folder per
(method, seed)."""
DEFAULT_RUN_PREFERENCE = ("minecraft-iron-hybrid", "tree-hybrid", "minicraft", "tree", "semi-er")
"""Which shipped run the Explore page opens on (first folder whose name starts with one of these)."""


@dataclass
class LoadedRun:
    """What the app keeps of a run: event dicts, the goal-success curve and the summary."""

    name: str
    events: list[dict]
    curve: pd.DataFrame
    summary: dict

    @property
    def config(self) -> dict:
        cfg = self.summary.get("config") or {}
        return cfg if isinstance(cfg, dict) else {}

    @property
    def rule(self) -> str:
        for e in self.events:
            if e.get("kind") == "InterventionChosen" and e.get("rule"):
                return str(e["rule"])
        return str(self.config.get("rule") or self.summary.get("rule") or "?")


# ------------------------------------------------------------------------- reading
def load_run_dir(directory: str | Path, name: str | None = None) -> LoadedRun:
    """Load a run directory through the library's reader (``hrc.engine.runs.load_run``, with its
    full validation; it needs no torch, so the cold path pays nothing for it); RunError on bad data,
    under the run's name."""
    from hrc.engine.runs import load_run

    d = Path(directory)
    if not (d / "events.jsonl").is_file():
        raise RunError(f"{d.name!r} is not a run folder: events.jsonl is missing")
    try:
        rec = load_run(d)
    except RunError as e:
        raise RunError(f"run {d.name!r} could not be read: {e}") from None
    except (ValueError, KeyError, TypeError, OSError, pd.errors.ParserError) as e:
        raise RunError(f"run {d.name!r} could not be read: {e}") from None
    events, curve, summary = list(rec.events), rec.curve, dict(rec.summary)
    if not all(isinstance(e, dict) and "kind" in e for e in events):
        raise RunError(f"run {d.name!r}: every line of events.jsonl must be an event object with a 'kind'")
    if not events:
        raise RunError(f"run {d.name!r} has no events")
    if curve is None or not isinstance(curve, pd.DataFrame):
        curve = pd.DataFrame()
    return LoadedRun(name or summary.get("name") or d.name, events, curve, summary)


def shipped_runs() -> list[str]:
    """Names of the recorded runs under assets/runs (sorted, default first)."""
    if not RUNS_DIR.is_dir():
        return []
    names = sorted(p.name for p in RUNS_DIR.iterdir() if (p / "events.jsonl").is_file())
    for pref in DEFAULT_RUN_PREFERENCE:
        hit = [n for n in names if n.startswith(pref)]
        if hit:
            names.remove(hit[0])
            return [hit[0]] + names
    return names


def benchmark_groups() -> dict[str, dict[str, list[Path]]]:
    """The shipped benchmark runs: {world folder: {method: [run folders, one per seed]}}.

    A method is the group of :func:`hrc.engine.compare.method_of` (``rule+discovery`` for an HRC
    run, the ``algo`` for a baseline). Only ``summary.json`` is read here; folders without
    a readable one are left out (the Compare page validates the whole run when it is picked).
    """
    from hrc.engine.compare import method_of

    out: dict[str, dict[str, list[Path]]] = {}
    if not BENCHMARK_RUNS_DIR.is_dir():
        return out
    for world in sorted(p for p in BENCHMARK_RUNS_DIR.iterdir() if p.is_dir()):
        methods: dict[str, list[Path]] = {}
        for run in sorted(p for p in world.iterdir() if (p / "summary.json").is_file()):
            try:
                s = json.loads((run / "summary.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            method = method_of(s) if isinstance(s, dict) else None
            if method is None:
                continue
            methods.setdefault(method[0], []).append(run)
        if methods:
            out[world.name] = methods
    return out


def load_shipped(name: str) -> LoadedRun:
    if name not in shipped_runs():
        raise RunError(f"no recorded run named {name!r}")
    return load_run_dir(RUNS_DIR / name, name)


def no_shipped_run_message() -> str:
    """The one line the app shows when ``assets/runs/`` holds no recorded run."""
    return (f"No recorded demo run in {RUNS_DIR}: record one with `python -m app.record_demo --env minicraft "
            f"--rule hybrid --seed 0 --out assets/runs/minicraft-hybrid`, or press Step for a live run.")


def load_default_run() -> LoadedRun:
    """The run the Explore page opens on: the first shipped run; RunError when none ships.

    Decision: the app never fabricates a run to fill the page; without a recorded one it says
    what is missing and how to record it (``no_shipped_run_message``)."""
    names = shipped_runs()
    if not names:
        raise RunError(no_shipped_run_message())
    return load_shipped(names[0])


# ------------------------------------------------------------------------- the run's worlds
def true_graph_of(run: LoadedRun, world_dir: Path | None = None) -> SubgoalGraph:
    """The ground-truth subgoal graph of a run: from the summary if stored, else rebuilt from its env.

    Run data never decides which server file is read: an env spec that names a file
    (``graph:PATH``, ``recipes:PATH``) is read only from ``world_dir`` (an upload's own folder),
    by the file name of PATH, and refused otherwise. Worlds over MAX_UPLOAD_SUBGOALS are refused
    before they are built."""
    for key in ("true_graph", "graph"):
        data = run.summary.get(key)
        if isinstance(data, dict):
            nodes = data.get("nodes")
            if isinstance(nodes, list) and len(nodes) > MAX_UPLOAD_SUBGOALS + 1:
                raise RunError(f"run {run.name!r}: its stored {key} has {len(nodes):,} nodes; the app shows runs "
                               f"over at most {MAX_UPLOAD_SUBGOALS} subgoals")
            return graph_from_json(data, f"run {run.name!r} {key}")
    env = run.config.get("env") or run.summary.get("env")
    if not env or not isinstance(env, str):
        raise RunError(f"run {run.name!r} names no environment and stores no graph")
    from hrc.envs.specs import ground_truth_graph, parse_env_spec  # lazily: the page must open fast

    try:
        spec = parse_env_spec(env)
    except ValueError as e:
        raise RunError(f"run {run.name!r}: {e}") from None
    spec = upload_safe_spec(spec, run.name, world_dir)
    goal = run.config.get("goal")
    try:
        return ground_truth_graph(spec, **({"goal": goal} if goal else {}))
    except ValueError as e:
        raise RunError(f"run {run.name!r}: its world {shown_spec(spec)!r} cannot be rebuilt: "
                       f"{scrub_paths(str(e), world_dir)}") from None


def load_run_zip(data: bytes, label: str = "upload") -> LoadedRun:
    """Read an uploaded run zip into memory (its ground truth included) and remove its temporary folder."""
    folder = extract_run_zip(data, label)
    name = Path(label).stem or "upload"
    try:
        run = load_run_dir(folder, name)
        if not any(isinstance(run.summary.get(k), dict) for k in ("true_graph", "graph")):
            # rebuilt now, while the upload's own world file (if any) is still on disk
            run.summary["true_graph"] = true_graph_of(run, world_dir=folder).to_dict()
    except (RunError, GraphError) as e:
        raise RunError(f"{label}: {scrub_paths(str(e), folder)}") from None
    finally:
        remove_upload(folder)
    return run
