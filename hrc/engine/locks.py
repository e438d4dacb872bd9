"""Folder locks: one writer per run folder (``hrc run``, ``--resume``, the baselines, ``hrc cost``).

A writer holds an exclusive ``fcntl.flock`` on ``DIR/.lock`` for as long as it writes the
folder. The kernel drops the lock when the process ends, however it ends (SIGKILL and power
loss included), so a lock never has to be cleaned up by hand and never outlives its writer. A
second writer gets one line naming the folder and the holder's pid, and writes nothing.

Decision: ``.lock`` is never deleted. Unlinking a lock file races with a second writer that
has already opened it (both would then "hold" a lock, on two different files). The file holds
the pid of the last process that locked it; it is not part of the run's data and readers
ignore it.

Decision: a process may take the same folder's lock more than once (``hrc run`` locks the
folder, then its RunWriter locks it again): the lock is counted per process and released
when the last holder lets go. Other processes are always refused.

Decision: on a platform without ``fcntl`` (Windows) folders are not locked.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

LOCK_FILE = ".lock"

_held: dict[str, list] = {}   # real path of the lock file -> [fd, count]
_guard = threading.Lock()


class FolderLockedError(ValueError):
    """Another process is writing the folder; the message names the folder and the holder's pid."""


class FolderLock:
    """An exclusive, process-lifetime lock on a folder (created if needed). Use as a context manager."""

    def __init__(self, directory: str | os.PathLike, what: str = "run folder") -> None:
        self.dir = Path(directory)
        self.what = what
        self._key: str | None = None

    def acquire(self) -> "FolderLock":
        if self._key is not None:
            return self
        if self.dir.exists() and not self.dir.is_dir():
            raise FolderLockedError(f"{self.what} {str(self.dir)!r} exists and is not a folder")
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / LOCK_FILE
        key = os.path.realpath(path)
        with _guard:
            if key in _held:
                _held[key][1] += 1
                self._key = key
                return self
            if fcntl is None:  # pragma: no cover
                _held[key] = [None, 1]
                self._key = key
                return self
            flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0)
            try:
                fd = os.open(path, flags, 0o644)
            except OSError as e:
                raise FolderLockedError(f"cannot lock {self.what} {str(self.dir)!r}: {e.strerror or e}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _read_pid(fd)
                os.close(fd)
                who = f"pid {holder}" if holder else "another process"
                raise FolderLockedError(
                    f"{self.what} {str(self.dir)!r} is being written by another process ({who}); "
                    "wait for it to finish or stop it, then try again") from None
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            _held[key] = [fd, 1]
            self._key = key
        return self

    def release(self) -> None:
        if self._key is None:
            return
        with _guard:
            entry = _held.get(self._key)
            if entry is not None:
                entry[1] -= 1
                if entry[1] <= 0:
                    del _held[self._key]
                    if entry[0] is not None:
                        os.close(entry[0])  # closing the descriptor drops the flock
        self._key = None

    @property
    def held(self) -> bool:
        return self._key is not None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except OSError:
        return None


def is_locked_here(directory: str | os.PathLike) -> bool:
    """Whether this process holds ``directory``'s lock."""
    return os.path.realpath(Path(directory) / LOCK_FILE) in _held
