"""Run directories in the app: the shipped recorded runs, uploaded run zips, downloads.

Runs are read only through ``hrc.engine.runs.load_run`` (the project's one reader of
``events.jsonl`` / ``curve.csv`` / ``summary.json``); a local reader of the same files stands in
while the engine package is absent. Uploaded zips are validated member by member (size, count,
names, no paths outside the folder) and only JSON / CSV text is read: nothing is unpickled, and
checkpoint files in an upload are ignored.
"""

from __future__ import annotations

import io
import json
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import pandas as pd

import hrc.limits as limits

from hrc.graphs import GraphError, SubgoalGraph, graph_from_json

REPO_ROOT = Path(__file__).resolve().parent.parent
RUNS_DIR = REPO_ROOT / "assets" / "runs"
BENCHMARK_RUNS_DIR = REPO_ROOT / "assets" / "benchmark_runs"
"""Curves of the benchmark runs (``benchmarks/bench_baselines.py --ship``): HRC and the baselines on
one world, several seeds each, for the Compare page. One sub-folder per world, one run folder per
(method, seed)."""
RUN_FILES = ("events.jsonl", "curve.csv", "summary.json")
MAX_ZIP_BYTES = limits.MAX_UPLOAD_ZIP_BYTES
"""Largest accepted run zip (a recorded run is a few MB; checkpoints are not needed to view)."""
MAX_ZIP_MEMBERS = limits.MAX_UPLOAD_ZIP_MEMBERS
MAX_MEMBER_BYTES = limits.MAX_UPLOAD_MEMBER_BYTES
DEFAULT_RUN_PREFERENCE = ("minecraft-iron-hybrid", "tree-hybrid", "minicraft", "tree", "semi-er")
"""Which shipped run the Explore page opens on (first folder whose name starts with one of these)."""


class RunError(ValueError):
    """A run folder or upload is unusable; the message names the problem."""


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
def _local_load(directory: Path) -> tuple[list[dict], pd.DataFrame, dict]:
    events = []
    with open(directory / "events.jsonl", encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            if line.strip():
                try:
                    events.append(json.loads(line))
                except json.JSONDecodeError as e:
                    raise RunError(f"events.jsonl line {lineno} is not valid JSON: {e.msg}") from None
    curve = pd.read_csv(directory / "curve.csv") if (directory / "curve.csv").exists() else pd.DataFrame()
    summary = json.loads((directory / "summary.json").read_text(encoding="utf-8")) \
        if (directory / "summary.json").exists() else {}
    return events, curve, summary


def load_run_dir(directory: str | Path, name: str | None = None, strict: bool = True) -> LoadedRun:
    """Load a run directory; RunError on bad data.

    ``strict=True`` (uploads, Compare) reads through the engine's ``load_run`` with its full
    validation. ``strict=False`` is for the runs shipped with the app: a light reader of the same
    files, because importing ``hrc.engine`` pulls in torch (seconds) and the Explore page must open
    in under 3 s.

    Decision: shipped runs are trusted data made by this project, so the cold path skips the
    engine's reader; every user-supplied run still goes through it.
    """
    d = Path(directory)
    if not (d / "events.jsonl").is_file():
        raise RunError(f"{d.name!r} is not a run folder: events.jsonl is missing")
    try:
        if strict:
            from hrc.engine.runs import load_run
            rec = load_run(d)
            events, curve, summary = list(rec.events), rec.curve, dict(rec.summary)
        else:
            events, curve, summary = _local_load(d)
    except RunError:
        raise
    except (ValueError, KeyError, TypeError, OSError, pd.errors.ParserError) as e:
        raise RunError(f"run {d.name!r} could not be read: {e}") from None
    if not isinstance(events, list) or not all(isinstance(e, dict) and "kind" in e for e in events):
        raise RunError(f"run {d.name!r}: every line of events.jsonl must be an event object with a 'kind'")
    if not events:
        raise RunError(f"run {d.name!r} has no events")
    if curve is None or not isinstance(curve, pd.DataFrame):
        curve = pd.DataFrame()
    return LoadedRun(name or summary.get("name") or d.name, events, curve, summary if isinstance(summary, dict) else {})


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
    return load_run_dir(RUNS_DIR / name, name, strict=False)


def load_default_run() -> LoadedRun:
    """The run the Explore page opens on: the first shipped run, else the hand-made sample."""
    names = shipped_runs()
    if names:
        return load_shipped(names[0])
    from app.sample_run import sample_events, sample_summary
    events = sample_events()
    curve = pd.DataFrame([{"probes": e["probes"], "training_probes": e["training_probes"], "success": e["success"]}
                          for e in events if e["kind"] == "Evaluated"])
    return LoadedRun("sample (hand-made)", events, curve, sample_summary())


# ------------------------------------------------------------------------- the run's worlds
def true_graph_of(run: LoadedRun) -> SubgoalGraph:
    """The ground-truth subgoal graph of a run: from the summary if stored, else rebuilt from its env."""
    for key in ("true_graph", "graph"):
        data = run.summary.get(key)
        if isinstance(data, dict):
            return graph_from_json(data, f"run {run.name!r} {key}")
    env = run.config.get("env") or run.summary.get("env")
    if not env:
        raise RunError(f"run {run.name!r} names no environment and stores no graph")
    from hrc.envs import make_env  # imported lazily: the page must open fast
    options: dict[str, Any] = {}
    goal = run.config.get("goal")
    if goal:
        options["goal"] = goal
    try:
        env_obj = make_env(str(env), **options)
    except TypeError:
        env_obj = make_env(str(env))
    graph = env_obj.unwrapped.subgoal_graph
    if goal and graph.goal_name != goal:
        graph = graph.with_goal(goal)
    return graph


# ------------------------------------------------------------------------- zips
def _safe_member(name: str) -> PurePosixPath | None:
    p = PurePosixPath(name)
    if p.is_absolute() or ".." in p.parts or any(":" in part for part in p.parts):
        raise RunError(f"the zip holds an unsafe path {name!r}")
    return p


def extract_run_zip(data: bytes, label: str = "upload") -> Path:
    """Validate a run zip and extract its text files into a fresh temporary folder; returns the run folder.

    The zip may hold the files at its top level or inside one folder. Only events.jsonl, curve.csv
    and summary.json are extracted (checkpoints are never read from uploads)."""
    if len(data) > MAX_ZIP_BYTES:
        raise RunError(f"{label} is too large ({len(data):,} bytes; the limit is {MAX_ZIP_BYTES:,})")
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise RunError(f"{label} is not a zip file") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_ZIP_MEMBERS:
            raise RunError(f"{label} holds {len(infos):,} files; the limit is {MAX_ZIP_MEMBERS:,}")
        wanted: dict[str, zipfile.ZipInfo] = {}
        for info in infos:
            p = _safe_member(info.filename)
            if info.is_dir() or p is None:
                continue
            if p.name in RUN_FILES and len(p.parts) <= 2:
                if info.file_size > MAX_MEMBER_BYTES:
                    raise RunError(f"{label}: {info.filename} is too large ({info.file_size:,} bytes)")
                if p.name in wanted:
                    raise RunError(f"{label} holds more than one {p.name}; zip one run folder at a time")
                wanted[p.name] = info
        if "events.jsonl" not in wanted:
            raise RunError(f"{label} is not a run folder: events.jsonl is missing")
        out = Path(tempfile.mkdtemp(prefix="hrc-upload-")) / _slug(PurePosixPath(label).stem)
        out.mkdir()
        for fname, info in wanted.items():
            try:
                raw = zf.read(info)
            except (zipfile.BadZipFile, EOFError, zlib.error, NotImplementedError, OSError) as e:
                raise RunError(f"{label}: {fname} cannot be read from the zip ({e or type(e).__name__})") from None
            try:
                raw.decode("utf-8")
            except UnicodeDecodeError:
                raise RunError(f"{label}: {fname} is not UTF-8 text") from None
            (out / fname).write_bytes(raw)
    if (out / "summary.json").exists():
        try:
            json.loads((out / "summary.json").read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise RunError(f"{label}: summary.json is not valid JSON ({e.msg}, line {e.lineno})") from None
        except RecursionError:
            raise RunError(f"{label}: summary.json is nested too deeply to be a run summary") from None
    return out


def load_run_zip(data: bytes, label: str = "upload") -> LoadedRun:
    folder = extract_run_zip(data, label)
    name = Path(label).stem or "upload"
    try:
        return load_run_dir(folder, name)
    except RunError as e:
        raise RunError(f"{label}: {e}") from None


def zip_directory(directory: str | Path, include_checkpoint: bool = True) -> bytes:
    """Zip a run folder (its name as the top folder) for download."""
    d = Path(directory)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(d.rglob("*")):
            if path.is_file() and (include_checkpoint or "checkpoint" not in path.relative_to(d).parts):
                zf.write(path, (PurePosixPath(d.name) / path.relative_to(d).as_posix()).as_posix())
    return buf.getvalue()


def run_to_zip(run: LoadedRun) -> bytes:
    """Zip a loaded run's three files (events, curve, summary) for download."""
    buf = io.BytesIO()
    base = PurePosixPath(_slug(run.name))
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(str(base / "events.jsonl"), events_jsonl(run.events))
        zf.writestr(str(base / "curve.csv"), run.curve.to_csv(index=False) if not run.curve.empty
                    else "probes,training_probes,success\n")
        zf.writestr(str(base / "summary.json"), json.dumps(run.summary, indent=1, default=str))
    return buf.getvalue()


def events_jsonl(events: list[dict]) -> str:
    return "".join(json.dumps(e, default=str) + "\n" for e in events)


def _slug(name: str) -> str:
    keep = "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in str(name)).strip("-.")
    return keep or "run"


def estimated_graph_json(true_graph: SubgoalGraph, edges: list[tuple[str, str]]) -> str:
    """The estimated graph as node-link JSON (the project's graph file format)."""
    try:
        g = SubgoalGraph.from_edges(true_graph.names, edges, true_graph.goal_name, true_graph.types)
        return json.dumps(g.to_dict(), indent=1)
    except GraphError:
        # An estimate can hold a cycle; keep the raw edge list then, still valid JSON.
        return json.dumps({"directed": True, "graph": {"goal": true_graph.goal_name, "note": "cyclic estimate"},
                           "nodes": [{"id": "A"}] + [{"id": n, "type": t} for n, t in
                                                     zip(true_graph.names, true_graph.types)],
                           "edges": [{"source": s, "target": t} for s, t in edges]}, indent=1)
