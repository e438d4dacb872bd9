"""Run directories in the app: the shipped recorded runs, uploaded run zips, downloads.

Runs are read only through ``hrc.engine.runs.load_run`` (the project's one reader of
``events.jsonl`` / ``curve.csv`` / ``summary.json``), shipped runs and uploads alike. Uploaded zips are validated member by member (size, count,
names, no paths outside the folder) and only JSON / CSV text is read: nothing is unpickled, and
checkpoint files in an upload are ignored.

Uploads never name server paths. A run's world (its ground-truth graph) is taken from the graph
stored in its summary.json, or rebuilt from a spec that needs no file (``minecraft``,
``minicraft``, ``tree:``, ``semi-er:``), or from a world file inside the upload: a
``graph:PATH`` / ``recipes:PATH`` spec is read only from the zip member with PATH's file name,
next to events.jsonl; the path itself is never opened. Synthetic specs and stored graphs are
limited to :data:`MAX_UPLOAD_SUBGOALS` subgoals, so an upload cannot cost seconds of server CPU.

Temporary folders: an uploaded zip is extracted into a temporary folder that is removed as soon
as the run is read (Explore) or when the session ends (Compare keeps its uploads for the session,
in the session's folder, :func:`session_temp`).
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
import shutil
import tempfile
import time
import weakref
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any, MutableMapping

import pandas as pd

import hrc.limits as limits
from hrc.engine.runs import RunError  # the project's one run error (no torch: hrc.engine loads lazily)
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
MAX_UPLOAD_SUBGOALS = limits.MAX_UPLOAD_SUBGOALS
"""Largest world an uploaded run may name or store (the Explore sidebar's largest semi-ER world)."""
SERVER_PATH_REFUSED = ("its world is read from a file, and an uploaded run cannot name files on the server; put "
                       "the file in the zip next to events.jsonl, or store the graph in summary.json ('true_graph')")
"""The one message for a refused path: it names neither the path nor whether it exists."""
MAX_WORLD_FILE_BYTES = 20 * 1024 * 1024
"""A world file inside an uploaded run zip (the same limit as an uploaded world file)."""
WORLD_FILE_SUFFIXES = (".json", ".graphml")
SESSION_PREFIX = "hrc-session-"
SESSION_KEY = "hrc_session_tmp"
MAX_SESSION_FOLDERS = 64
"""At most this many session folders are kept in the temp dir (oldest removed first), and none older
than SESSION_MAX_AGE_S: a backstop for servers that were killed before their sessions ended."""
SESSION_MAX_AGE_S = 24 * 3600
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
    spec = _upload_safe_spec(spec, run.name, world_dir)
    goal = run.config.get("goal")
    try:
        return ground_truth_graph(spec, **({"goal": goal} if goal else {}))
    except ValueError as e:
        raise RunError(f"run {run.name!r}: its world {_shown_spec(spec)!r} cannot be rebuilt: "
                       f"{_scrub(str(e), world_dir)}") from None


def _upload_safe_spec(spec, name: str, world_dir: Path | None):
    """The spec with a file path replaced by the upload's own copy; RunError for anything else."""
    from hrc.envs.specs import PATH_KINDS, EnvSpec

    p = spec.params
    if spec.kind in PATH_KINDS:
        file_name = PurePosixPath(str(p["path"]).replace("\\", "/")).name
        local = world_dir / WORLD_DIR / file_name if world_dir is not None and file_name else None
        if local is None or not local.is_file():
            raise RunError(f"run {name!r}: its world {spec.kind}:{file_name or '?'} is read from a file, and an "
                           f"uploaded run cannot name files on the server; put {file_name or 'the file'} in the zip "
                           "next to events.jsonl, or store the graph in summary.json ('true_graph')")
        return EnvSpec(spec.kind, {**p, "path": str(local)})
    if spec.kind == "tree":
        b, d = p.get("b"), p.get("d")
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in (b, d)):
            raise RunError(f"run {name!r}: tree world needs integers b, d ≥ 1, got b={b!r}, d={d!r}")
        size = _tree_nodes_capped(b, d, MAX_UPLOAD_SUBGOALS)
    elif spec.kind == "semi-er":
        size = p.get("n")
        if not isinstance(size, int) or isinstance(size, bool):
            raise RunError(f"run {name!r}: semi-er world needs an integer n, got {size!r}")
    else:
        return spec  # the built-in crafting worlds: small and file-free
    if size > MAX_UPLOAD_SUBGOALS:
        raise RunError(f"run {name!r}: its world {spec} has more than {MAX_UPLOAD_SUBGOALS} subgoals; "
                       f"the app shows runs over at most {MAX_UPLOAD_SUBGOALS}")
    return spec


def _tree_nodes_capped(b: int, d: int, cap: int) -> int:
    """(b^d - 1)/(b - 1) nodes, or cap + 1 as soon as the count passes cap (b^d is never computed)."""
    total, level = 0, 1
    for _ in range(d):
        total += level
        if total > cap:
            return cap + 1
        level *= b
    return total


def _shown_spec(spec) -> str:
    from hrc.envs.specs import PATH_KINDS

    if spec.kind in PATH_KINDS:
        return f"{spec.kind}:{Path(str(spec.params['path'])).name}"
    return str(spec)


# ------------------------------------------------------------------------- zips
def _safe_member(name: str) -> PurePosixPath | None:
    p = PurePosixPath(name)
    if p.is_absolute() or ".." in p.parts or any(":" in part for part in p.parts):
        raise RunError(f"the zip holds an unsafe path {name!r}")
    return p


WORLD_DIR = "world"
"""Sub-folder of an extracted upload holding the world file its spec names (if the zip has it)."""


def extract_run_zip(data: bytes, label: str = "upload", parent: str | Path | None = None) -> Path:
    """Validate a run zip and extract its text files into a fresh temporary folder; returns the run folder.

    The zip may hold the files at its top level or inside one folder. Only events.jsonl, curve.csv
    and summary.json are extracted (checkpoints are never read from uploads), plus the world file
    that summary.json's env spec names (``graph:PATH`` / ``recipes:PATH``), found by its file name
    next to events.jsonl. The folder is made inside ``parent`` (default: the system temp dir); on
    any error it is removed again. The caller removes it when done (:func:`remove_upload`)."""
    limits.check_size(len(data), MAX_ZIP_BYTES, label, RunError)
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise RunError(f"{label} is not a zip file") from None
    if parent is not None:
        Path(parent).mkdir(parents=True, exist_ok=True)
    root = Path(tempfile.mkdtemp(prefix="hrc-upload-", dir=parent))
    try:
        with zf:
            out = _extract(zf, label, root)
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)
        raise
    return out


def _extract(zf: zipfile.ZipFile, label: str, root: Path) -> Path:
    infos = zf.infolist()
    if len(infos) > MAX_ZIP_MEMBERS:
        raise RunError(f"{label} holds {len(infos):,} files; the limit is {MAX_ZIP_MEMBERS:,}")
    wanted: dict[str, zipfile.ZipInfo] = {}
    others: dict[PurePosixPath, zipfile.ZipInfo] = {}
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
        elif len(p.parts) <= 2 and p.suffix.lower() in WORLD_FILE_SUFFIXES:
            others[p] = info
    if "events.jsonl" not in wanted:
        raise RunError(f"{label} is not a run folder: events.jsonl is missing")
    out = root / slug(PurePosixPath(label).stem)
    out.mkdir()
    texts: dict[str, bytes] = {}
    for fname, info in wanted.items():
        raw = _read_member(zf, info, label)
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError:
            raise RunError(f"{label}: {fname} is not UTF-8 text") from None
        (out / fname).write_bytes(raw)
        texts[fname] = raw
    summary = None
    if "summary.json" in texts:
        summary = limits.loads_json(texts["summary.json"].decode("utf-8"), f"{label}: summary.json", RunError)
        if not isinstance(summary, dict):
            raise RunError(f"{label}: summary.json must hold a JSON object")
    world = _world_member(summary, others, PurePosixPath(wanted["events.jsonl"].filename).parent)
    if world is not None:
        limits.check_size(world.file_size, MAX_WORLD_FILE_BYTES, f"{label}: {world.filename}", RunError)
        (out / WORLD_DIR).mkdir()
        (out / WORLD_DIR / PurePosixPath(world.filename).name).write_bytes(_read_member(zf, world, label))
    if summary is not None:
        # Before anything reads the run: its settings checked as a run's are, and every field that
        # names a file pointed at the zip's own member (or the upload refused).
        safe = safe_upload_summary(summary, label, out)
        if safe != summary:
            (out / "summary.json").write_text(json.dumps(safe, indent=1), encoding="utf-8")
    return out


def safe_upload_summary(summary: dict, label: str, folder: Path) -> dict:
    """An uploaded summary with every world spec made upload-safe and its configuration validated.

    ``config.env`` and ``env`` naming a file (``graph:PATH``, ``recipes:PATH``) are rewritten to the
    zip's member of PATH's file name (extracted to ``folder/world``), else the upload is refused
    with :data:`SERVER_PATH_REFUSED` (the same words whether PATH exists on the server or not).
    The configuration goes through HRCConfig's validation (types, ranges, finiteness; env_options
    restricted to the world's known options, so none of them can name a file either), so a run
    with ``seed = "abc"`` is refused here, not when a page replays it. RunError naming ``label``."""
    from hrc.envs.specs import PATH_KINDS, EnvSpec, parse_env_spec

    out = dict(summary)
    cfg = out.get("config")
    if cfg is not None and not isinstance(cfg, dict):
        raise RunError(f"{label}: summary.json 'config' must be an object of run settings")
    cfg = dict(cfg) if cfg is not None else None
    for holder, key in ((cfg, "env"), (out, "env")):
        if holder is None or holder.get(key) is None:
            continue
        env = holder[key]
        if not isinstance(env, str):
            raise RunError(f"{label}: summary.json {key!r} must be an environment spec string")
        try:
            spec = parse_env_spec(env)
        except ValueError as e:
            raise RunError(f"{label}: {e}") from None
        if spec.kind in PATH_KINDS:
            file_name = PurePosixPath(str(spec.params["path"]).replace("\\", "/")).name
            local = folder / WORLD_DIR / file_name if file_name else None
            if local is None or not local.is_file():
                raise RunError(f"{label}: {SERVER_PATH_REFUSED}")
            if spec.kind == "graph":   # recipe books are bounded by their own loader (63 items at most)
                _check_world_file_size(local, label)
            spec = EnvSpec(spec.kind, {**spec.params, "path": str(local)})
            holder[key] = str(spec)
        else:
            _upload_safe_spec(spec, label, folder)    # the subgoal bound of uploads, before any world is built
    if cfg is not None:
        _validated_upload_config(cfg, label)
        out["config"] = cfg
    return out


def check_app_world_path(config: dict) -> None:
    """Refuse a configuration whose world spec names a file outside the app's own temporary folders.

    Every engine the app builds from recorded run data (branch, replay, continue) goes through this:
    an uploaded run's file spec was pointed at its zip's member when it was extracted, so a path
    anywhere else (``recipes:/etc/passwd``) or a member whose folder is gone is refused with
    :data:`SERVER_PATH_REFUSED`, whether or not the path exists."""
    from hrc.envs.specs import PATH_KINDS, parse_env_spec

    env = config.get("env") if isinstance(config, dict) else None
    if not isinstance(env, str):
        return
    try:
        spec = parse_env_spec(env)
    except ValueError as e:
        raise RunError(str(e)) from None
    if spec.kind not in PATH_KINDS:
        return
    base = Path(tempfile.gettempdir()).resolve()
    path = Path(str(spec.params["path"]))
    try:
        resolved = path.resolve(strict=False)
        inside = path.is_absolute() and resolved.is_relative_to(base) and \
            resolved.relative_to(base).parts[0].startswith("hrc-")
    except (OSError, ValueError, IndexError):
        inside = False
    if not inside or not resolved.is_file():
        raise RunError(f"this run cannot be replayed: {SERVER_PATH_REFUSED}")


def _check_world_file_size(path: Path, label: str) -> None:
    """A graph file inside an upload: at most MAX_UPLOAD_SUBGOALS subgoals, counted before the graph is built."""
    if path.suffix.lower() != ".json":
        from hrc.graphs import load_graph
        try:
            n = load_graph(path).n
        except (GraphError, ValueError) as e:
            raise RunError(f"{label}: {path.name}: {_scrub(str(e), path.parent)}") from None
    else:
        data = limits.loads_json(path.read_text(encoding="utf-8", errors="replace"), f"{label}: {path.name}", RunError)
        nodes = data.get("nodes") if isinstance(data, dict) else None
        n = len(nodes) - 1 if isinstance(nodes, list) and nodes else 0   # the action node A aside
    if n > MAX_UPLOAD_SUBGOALS:
        raise RunError(f"{label}: {path.name} has {n:,} subgoals; the app shows runs over at most "
                       f"{MAX_UPLOAD_SUBGOALS} subgoals")


def _validated_upload_config(cfg: dict, label: str) -> None:
    """HRCConfig's checks on a recorded configuration (unknown keys of other versions aside)."""
    from dataclasses import fields

    from hrc.engine.config import HRCConfig
    from hrc.engine.migration import migrate_config

    known = {f.name for f in fields(HRCConfig)}
    try:
        HRCConfig.from_dict({k: v for k, v in migrate_config(dict(cfg)).items() if k in known})
    except (ValueError, TypeError) as e:
        raise RunError(f"{label}: summary.json config: {e}") from None


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str) -> bytes:
    try:
        return zf.read(info)
    except (zipfile.BadZipFile, ValueError, EOFError, OSError, zlib.error, NotImplementedError) as e:
        raise RunError(f"{label}: {info.filename} cannot be read from the zip (a damaged or unsupported "
                       f"archive: {e})") from None


def _world_member(summary: Any, members: dict[PurePosixPath, zipfile.ZipInfo],
                  folder: PurePosixPath) -> zipfile.ZipInfo | None:
    """The zip member with the file name of the run's graph:/recipes: path, beside events.jsonl."""
    if not isinstance(summary, dict):
        return None
    cfg = summary.get("config") if isinstance(summary.get("config"), dict) else {}
    env = cfg.get("env") or summary.get("env")
    if not isinstance(env, str) or ":" not in env:
        return None
    kind, _, rest = env.partition(":")
    if kind.strip().lower() not in ("graph", "recipes"):
        return None
    name = PurePosixPath(rest.split(",")[0].strip().replace("\\", "/")).name
    return members.get(folder / name) if name else None


def remove_upload(folder: str | Path) -> None:
    """Remove the temporary folder :func:`extract_run_zip` made for ``folder`` (its run folder)."""
    root = Path(folder).parent
    if root.name.startswith("hrc-upload-"):
        shutil.rmtree(root, ignore_errors=True)


def _scrub(message: str, *folders: Path | None) -> str:
    """A message without the server's temporary paths (the user knows the upload by its own name)."""
    for f in folders:
        if f is not None:
            for prefix in (str(f) + os.sep, str(f)):
                message = message.replace(prefix, "")
    return message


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
        raise RunError(f"{label}: {_scrub(str(e), folder)}") from None
    finally:
        remove_upload(folder)
    return run


def upload_error(label: str, exc: BaseException, *folders: Path | None) -> str:
    """The app's one-line message for a failed upload (the CLI's boundary, for the page).

    Expected failures (bad data: ValueError and its kin, unreadable files) give their message,
    prefixed by the user's file name once and stripped of server paths; anything else says it
    was unexpected, and its traceback goes to the server log, not the page."""
    if isinstance(exc, RecursionError):
        msg = "the file is nested too deeply to read"
    elif isinstance(exc, MemoryError):
        msg = "the file is too large to read"
    elif isinstance(exc, (ValueError, zipfile.BadZipFile, KeyError)):
        msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    elif isinstance(exc, OSError):
        msg = f"could not be read ({exc.strerror or type(exc).__name__})"
    else:
        logging.getLogger("hrc.app").error("unexpected error reading upload %r", label, exc_info=exc)
        msg = f"unexpected error ({type(exc).__name__}); the server log has the details"
    msg = _scrub(msg.strip().splitlines()[0] if msg.strip() else type(exc).__name__,
                 *folders, Path(tempfile.gettempdir()))
    return msg if msg.startswith(label) else f"{label}: {msg}"


# ------------------------------------------------------------------------- session folders
class SessionTemp:
    """A private temporary folder for one app session.

    Removed when the session's state is dropped (the object is garbage-collected when Streamlit
    forgets the session) or the server exits; :func:`prune_session_folders` is the backstop for a
    server that was killed."""

    def __init__(self) -> None:
        prune_session_folders()
        self.path = Path(tempfile.mkdtemp(prefix=SESSION_PREFIX))
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(self.path), True)

    def sub(self, name: str, fresh: bool = False) -> Path:
        """A sub-folder (emptied first with ``fresh=True``: the session's previous world is replaced)."""
        d = self.path / name
        if fresh and d.exists():
            shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True, exist_ok=True)
        return d

    def cleanup(self) -> None:
        self._finalizer()

    def __fspath__(self) -> str:
        return str(self.path)

    def __str__(self) -> str:
        return str(self.path)


def session_temp(state: MutableMapping) -> SessionTemp:
    """The session's temporary folder, made on first use (a session that uploads nothing makes none)."""
    tmp = state.get(SESSION_KEY)
    if not isinstance(tmp, SessionTemp) or not tmp.path.is_dir():
        tmp = state[SESSION_KEY] = SessionTemp()
    return tmp


def prune_session_folders(max_count: int = MAX_SESSION_FOLDERS, max_age_s: float = SESSION_MAX_AGE_S) -> int:
    """Remove this user's session folders older than ``max_age_s`` and all but the newest
    ``max_count - 1`` (room for the one about to be made); returns how many were removed."""
    base = Path(tempfile.gettempdir())
    try:
        mine = [p for p in base.glob(SESSION_PREFIX + "*")
                if p.is_dir() and not p.is_symlink() and p.stat().st_uid == getattr(os, "getuid", lambda: -1)()]
    except OSError:
        return 0
    mine.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    now = time.time()
    doomed = mine[max(max_count - 1, 0):] + [p for p in mine[:max(max_count - 1, 0)]
                                             if now - p.stat().st_mtime > max_age_s]
    for p in doomed:
        shutil.rmtree(p, ignore_errors=True)
    return len(doomed)


def zip_directory(directory: str | Path, include_checkpoint: bool = True) -> bytes:
    """Zip a run folder (its name as the top folder) for download."""
    d = Path(directory)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(d.rglob("*")):
            if path.name == ".lock":
                continue  # the writer's lock file (hrc.engine.locks) is not run data
            if path.is_file() and (include_checkpoint or "checkpoint" not in path.relative_to(d).parts):
                zf.write(path, (PurePosixPath(d.name) / path.relative_to(d).as_posix()).as_posix())
    return buf.getvalue()


def run_to_zip(run: LoadedRun) -> bytes:
    """Zip a loaded run's three files (events, curve, summary) for download."""
    buf = io.BytesIO()
    base = PurePosixPath(slug(run.name))
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(str(base / "events.jsonl"), events_jsonl(run.events))
        zf.writestr(str(base / "curve.csv"), run.curve.to_csv(index=False) if not run.curve.empty
                    else "probes,training_probes,success\n")
        zf.writestr(str(base / "summary.json"), json.dumps(run.summary, indent=1, default=str))
    return buf.getvalue()


def events_jsonl(events: list[dict]) -> str:
    return "".join(json.dumps(e, default=str) + "\n" for e in events)


def slug(text: str, max_len: int = 60) -> str:
    """A file-name-safe form of a run or choice name (run zips, upload folders, branch folders):
    letters, digits and ``-_.`` kept, every other run of characters one ``-``, at most ``max_len``
    characters, never empty and never a dot-file."""
    keep = re.sub(r"[^\w.-]+", "-", str(text))[:max_len].strip("-.")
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
