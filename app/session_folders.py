"""The app's per-session temporary folders, and the pruning of folders a killed server left behind."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
import weakref
from pathlib import Path
from typing import MutableMapping

SESSION_PREFIX = "hrc-session-"
SESSION_KEY = "hrc_session_tmp"
MAX_SESSION_FOLDERS = 64
"""At most this many session folders are kept in the temp dir (oldest removed first), and none older
than SESSION_MAX_AGE_S: a backstop for servers that were killed before their sessions ended."""
SESSION_MAX_AGE_S = 24 * 3600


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
