"""Where a figure came from: the engine's code version, a benchmark's provenance record, and the
rule that decides whether a finished run folder may be reused.

:func:`code_version` is a hash of the ``hrc`` package's own files (its ``.py`` sources and the
data files shipped in it, e.g. the hard-suite worlds): two processes with the same code version
ran the same engine on the same worlds, whatever the git history says, and a run made from an
uncommitted tree still gets an honest version. Every run's summary.json records it
(:func:`hrc.engine.recording.run_summary`).

:func:`start` / :func:`finish` build the record a benchmark's results JSON carries under
``"provenance"``: the git commit and whether the tree was dirty, the command line, the
machine's cores, the load average at start and end, the Python / torch / numpy versions and
the code version.

:func:`run_mismatch` is the one reuse rule for run folders (``hrc sweep``, the benchmarks): a
recorded run stands for the requested one only when its resolved configuration and its code
version both match; the returned line names what differs.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import shlex
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any, Sequence

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_DIR.parent
_SKIPPED_DIRS = {"__pycache__"}
_SKIPPED_SUFFIXES = {".pyc", ".pyo"}
MAX_DIRTY_PATHS = 50


def source_files(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The files whose content defines what the engine does: every file under the package
    except byte-code caches, in a fixed (sorted, relative-path) order."""
    out = []
    for path in package_dir.rglob("*"):
        if not path.is_file() or path.suffix in _SKIPPED_SUFFIXES:
            continue
        if _SKIPPED_DIRS & set(path.relative_to(package_dir).parts):
            continue
        out.append(path)
    return sorted(out, key=lambda p: p.relative_to(package_dir).as_posix())


def hash_sources(package_dir: Path = PACKAGE_DIR) -> str:
    """``src-`` + 16 hex digits of the SHA-256 over each file's relative path and bytes."""
    h = hashlib.sha256()
    for path in source_files(package_dir):
        rel = path.relative_to(package_dir).as_posix().encode()
        data = path.read_bytes()
        # Length-prefixed so that moving bytes between a name and a body cannot collide.
        h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return "src-" + h.hexdigest()[:16]


@lru_cache(maxsize=1)
def code_version() -> str:
    """The code version of the engine this process runs: :func:`hash_sources` of the ``hrc``
    package, computed once per process (the code a process imported does not change under it,
    and summary.json is rewritten after every evaluation)."""
    return hash_sources(PACKAGE_DIR)


# ----------------------------------------------------------------------------- git
def _git(*args: str, cwd: Path = REPO_ROOT) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout if res.returncode == 0 else None


def git_state(cwd: Path = REPO_ROOT) -> dict:
    """``{"commit", "dirty", "dirty_paths"}``; commit None outside a git checkout. ``dirty_paths``
    lists the first :data:`MAX_DIRTY_PATHS` modified or untracked paths (git status order) so a
    reader can tell a dirty tree whose edits touch the engine from one with a stray notes file."""
    commit = _git("rev-parse", "HEAD", cwd=cwd)
    if commit is None:
        return {"commit": None, "dirty": None, "dirty_paths": []}
    status = _git("status", "--porcelain", "--untracked-files=normal", cwd=cwd) or ""
    paths = [line[3:] for line in status.splitlines() if line.strip()]
    return {"commit": commit.strip(), "dirty": bool(paths), "dirty_paths": paths[:MAX_DIRTY_PATHS],
            "dirty_paths_total": len(paths)}


# ----------------------------------------------------------------------------- record
def _version(dist: str) -> str | None:
    """A distribution's installed version, read from its metadata (importing torch costs seconds)."""
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _cores() -> dict:
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cores": os.cpu_count(), "cores_usable": usable}


def command_line(argv: Sequence[str] | None = None, script: str | Path | None = None) -> str:
    """The command as one would type it again from the repository root: ``python <script> <args>``,
    the script relative to the root when it lies inside it, arguments shell-quoted."""
    script = Path(script if script is not None else sys.argv[0])
    try:
        script_s = script.resolve().relative_to(REPO_ROOT).as_posix()
    except ValueError:
        script_s = str(script)
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(["python", script_s, *args])


def start(argv: Sequence[str] | None = None, script: str | Path | None = None) -> dict:
    """The provenance record at the start of a benchmark (pass it to :func:`finish` before writing)."""
    return {
        **git_state(),
        "command": command_line(argv, script),
        "code_version": code_version(),
        "started_at": _now(),
        **_cores(),
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "torch": _version("torch"),
        "numpy": _version("numpy"),
        "platform": platform.platform(),
    }


def finish(record: dict) -> dict:
    """A copy of ``record`` with the end time and the load average at the end (call it each time the
    results are written: the last write holds the end of the whole invocation)."""
    return {**record, "ended_at": _now(), "load_average_end": [round(x, 2) for x in os.getloadavg()]}


# ----------------------------------------------------------------------------- reuse rule
def _normalised(config: dict) -> dict:
    """A configuration as stored in JSON (tuples → lists), read as this engine's settings
    (hrc.engine.migration.migrate_config: RetiredSetting when it cannot run here)."""
    from hrc.engine.migration import migrate_config

    return migrate_config(json.loads(json.dumps(config)))


def config_differences(want: dict, saved: dict) -> list[str]:
    """The top-level settings whose values differ (the groups and ``env_options`` compared key by key,
    their differing keys named as ``policy.X``)."""
    want, saved = _normalised(want), _normalised(saved)
    out = []
    for key in sorted(set(want) | set(saved)):
        a, b = want.get(key), saved.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{key}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        else:
            out.append(key)
    return out


def run_mismatch(summary: dict | None, want_config: dict, want_code: str | None = None) -> str | None:
    """None when the run recorded in ``summary`` (a summary.json) is the run asked for, else one line
    saying what differs: the configuration (which settings) or the code version (both named; a
    summary without one was written before runs recorded it, so what made it is unknown)."""
    if not summary:
        return "no summary.json"
    want_code = code_version() if want_code is None else want_code
    saved_config = summary.get("config")
    if not isinstance(saved_config, dict):
        return "its summary.json records no configuration"
    from hrc.engine.migration import RetiredSetting

    try:
        diff = config_differences(want_config, saved_config)
    except RetiredSetting as e:
        return str(e)
    if diff:
        return f"its configuration differs ({', '.join(diff)})"
    saved_code = summary.get("code_version")
    if saved_code is None:
        return f"it records no code version (made before runs recorded one; this code is {want_code})"
    if saved_code != want_code:
        return f"it was made by code version {saved_code}, this code is {want_code}"
    return None


def compact_configs(configs: dict[str, dict]) -> dict:
    """Every run's full resolved configuration, losslessly and readably: ``common`` holds the
    top-level settings equal in every run, ``per_run[name]`` the rest of that run's settings.
    ``{**common, **per_run[name]}`` is the run's configuration."""
    configs = {k: json.loads(json.dumps(v)) for k, v in configs.items()}
    if not configs:
        return {"common": {}, "per_run": {}}
    first = next(iter(configs.values()))
    common = {k: v for k, v in first.items() if all(k in c and c[k] == v for c in configs.values())}
    per_run = {name: {k: v for k, v in c.items() if k not in common} for name, c in configs.items()}
    return {"common": common, "per_run": per_run}


def expand_config(compact: dict, name: str) -> dict:
    """The full configuration of run ``name`` from :func:`compact_configs`'s output."""
    return {**compact["common"], **compact["per_run"][name]}


def run_records(summaries: dict[str, dict]) -> dict:
    """The ``runs_provenance`` block of a results JSON, from the run folders' summary.json files
    (name → summary): each run's full configuration (compacted) and code version."""
    return {"configs": compact_configs({n: s.get("config") or {} for n, s in summaries.items()}),
            "code_versions": {n: s.get("code_version") for n, s in summaries.items()}}


def records_for_folders(folders: dict[str, str | Path]) -> dict:
    """:func:`run_records` of the run folders ``name → path`` (a sweep's table rows), plus
    ``other_code``: the runs whose recorded code version is not this process's (a report-only
    call over folders an older engine filled: the reader sees which figures those are)."""
    summaries = {name: read_summary(path) or {} for name, path in folders.items()}
    out = run_records(summaries)
    out["other_code"] = sorted(n for n, s in summaries.items() if s.get("code_version") != code_version())
    return out


def read_summary(directory: str | Path) -> dict | None:
    """A run folder's summary.json as a dict, None when absent or unreadable."""
    try:
        data = json.loads((Path(directory) / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def requested_config(env: str, rule: str | None = None, *, goal: str | None = None, layout: str | None = None,
                     discovery: str | None = None, seed: int | None = None, budget: int | None = None,
                     settings: Sequence[str] = ()) -> dict:
    """``HRCConfig.to_dict()`` of the run ``hrc run --env ENV --rule ... --set ...`` would make (the
    same builder as the CLI), for comparing with a run folder a benchmark finds on disk."""
    import argparse
    from hrc.engine.cli import build_config

    args = argparse.Namespace(config=None, env=env, goal=goal, layout=layout, rule=rule, discovery=discovery,
                              seed=seed, budget=budget, set=list(settings))
    return build_config(args).to_dict()


def prepare_run_folder(directory: str | Path, want_config: dict, log=print) -> str:
    """The benchmarks' reuse rule for a run folder they are about to fill with ``hrc run``.

    Returns "finished" (its summary matches ``want_config`` and this code version: reuse it),
    "resume" (an unfinished run of this configuration and code with a checkpoint: continue it),
    or "new" (nothing usable: the folder's run files are removed, ``log`` is given one line
    saying why when there was a run, and the caller starts the run afresh). Decision: a
    benchmark re-runs what differs rather than refusing, because its job is the figures of the
    code and options it is run with, and its run folders are a git-ignored cache of them; a
    checkpoint without a summary (killed before its first evaluation) is not resumed, since
    nothing records which code made it."""
    d = Path(directory)
    summary = read_summary(d)
    has_checkpoint = (d / "checkpoint" / "state.json").is_file()
    if summary is not None:
        why = run_mismatch(summary, want_config)
        if why is None and summary.get("finished"):
            return "finished"
        if why is None and has_checkpoint:
            return "resume"
        if why is not None:
            log(f"{d}: running again: {why}")
    clear_run_folder(d)
    return "new"


def clear_run_folder(directory: str | Path) -> None:
    """Remove a run folder's run files (the summary first, so a kill midway never leaves a folder
    that looks finished); other files (a benchmark's logs beside them) stay."""
    import shutil

    d = Path(directory)
    for name in ("summary.json", "events.jsonl", "curve.csv"):
        (d / name).unlink(missing_ok=True)
    shutil.rmtree(d / "checkpoint", ignore_errors=True)


def describe(record: dict[str, Any]) -> str:
    """One line for a benchmark's printout."""
    dirty = " (dirty)" if record.get("dirty") else ""
    return (f"commit {str(record.get('commit'))[:12]}{dirty}, code {record.get('code_version')}, "
            f"{record.get('cores')} cores, load {record.get('load_average_start')} → {record.get('load_average_end')}")
