"""Uploaded run zips: validated member by member and extracted into a temporary folder.

A zip is checked for size, member count, member sizes and names (no paths outside the folder);
only JSON / CSV text is extracted: nothing is unpickled, and checkpoint files in an upload are
ignored. The world file a ``graph:`` / ``recipes:`` spec names is taken from the zip's own member
(:mod:`app.upload_safety`). The caller removes the folder when it is done (:func:`remove_upload`):
as soon as the run is read (Explore), or when the session ends (Compare keeps its uploads in the
session's folder, :func:`app.session_folders.session_temp`).
"""

from __future__ import annotations

import io
import json
import logging
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path, PurePosixPath
from typing import Any

import hrc.limits as limits
from app.run_downloads import slug
from app.upload_safety import WORLD_DIR, safe_upload_summary, scrub_paths
from hrc.engine.runs import RunError  # the project's one run error (no torch: hrc.engine loads lazily)

RUN_FILES = ("events.jsonl", "curve.csv", "summary.json")
MAX_ZIP_BYTES = limits.MAX_UPLOAD_ZIP_BYTES
"""Largest accepted run zip (a recorded run is a few MB; checkpoints are not needed to view)."""
MAX_ZIP_MEMBERS = limits.MAX_UPLOAD_ZIP_MEMBERS
MAX_MEMBER_BYTES = limits.MAX_UPLOAD_MEMBER_BYTES
MAX_WORLD_FILE_BYTES = 20 * 1024 * 1024
"""A world file inside an uploaded run zip (the same limit as an uploaded world file)."""
WORLD_FILE_SUFFIXES = (".json", ".graphml")


def _safe_member(name: str) -> PurePosixPath | None:
    p = PurePosixPath(name)
    if p.is_absolute() or ".." in p.parts or any(":" in part for part in p.parts):
        raise RunError(f"the zip holds an unsafe path {name!r}")
    return p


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
    msg = scrub_paths(msg.strip().splitlines()[0] if msg.strip() else type(exc).__name__,
                 *folders, Path(tempfile.gettempdir()))
    return msg if msg.startswith(label) else f"{label}: {msg}"
