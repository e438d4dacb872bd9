"""What an uploaded run may name: its world specs made upload-safe, its configuration validated.

Uploads never name server paths. A run's world is rebuilt from a spec that needs no file
(``minecraft``, ``minicraft``, ``tree:``, ``semi-er:``), or from a world file inside the upload: a
``graph:PATH`` / ``recipes:PATH`` spec is read only from the upload's member with PATH's file name
(kept in the :data:`WORLD_DIR` sub-folder of the extracted run); the path itself is never opened.
Synthetic specs and stored graphs are limited to :data:`MAX_UPLOAD_SUBGOALS` subgoals, so an upload
cannot cost seconds of server CPU. Every check here raises RunError with one message for a refused
path (:data:`SERVER_PATH_REFUSED`), which names neither the path nor whether it exists.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path, PurePosixPath

import hrc.limits as limits
from hrc.engine.runs import RunError  # the project's one run error (no torch: hrc.engine loads lazily)
from hrc.graphs import GraphError

MAX_UPLOAD_SUBGOALS = limits.MAX_UPLOAD_SUBGOALS
"""Largest world an uploaded run may name or store (the Explore sidebar's largest semi-ER world)."""
SERVER_PATH_REFUSED = ("its world is read from a file, and an uploaded run cannot name files on the server; put "
                       "the file in the zip next to events.jsonl, or store the graph in summary.json ('true_graph')")
"""The one message for a refused path: it names neither the path nor whether it exists."""
WORLD_DIR = "world"
"""Sub-folder of an extracted upload holding the world file its spec names (if the zip has it)."""


def upload_safe_spec(spec, name: str, world_dir: Path | None):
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


def shown_spec(spec) -> str:
    from hrc.envs.specs import PATH_KINDS

    if spec.kind in PATH_KINDS:
        return f"{spec.kind}:{Path(str(spec.params['path'])).name}"
    return str(spec)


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
            upload_safe_spec(spec, label, folder)    # the subgoal bound of uploads, before any world is built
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
            raise RunError(f"{label}: {path.name}: {scrub_paths(str(e), path.parent)}") from None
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


def scrub_paths(message: str, *folders: Path | None) -> str:
    """A message without the server's temporary paths (the user knows the upload by its own name)."""
    for f in folders:
        if f is not None:
            for prefix in (str(f) + os.sep, str(f)):
                message = message.replace(prefix, "")
    return message
