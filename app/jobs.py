"""A background job for long work that is not the engine (the cost sweep): a thread that makes no
Streamlit calls, a lock-guarded progress record that a polling fragment reads, a stop Event."""

from __future__ import annotations

import threading
from typing import Any, Callable


class Stopped(Exception):
    """Raised inside the job's progress callback when the user pressed Stop."""


class BackgroundJob:
    """Run ``work(report)`` in a daemon thread; ``report(done, total)`` updates the progress and
    raises :class:`Stopped` once :meth:`stop` was called."""

    def __init__(self, work: Callable[[Callable[[int, int], None]], Any], name: str = "hrc-job"):
        self._work = work
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._done, self._total = 0, 0
        self.result: Any = None
        self.error: str | None = None
        self.stopped = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "BackgroundJob":
        self._thread.start()
        return self

    def _report(self, done: int, total: int) -> None:
        with self._lock:
            self._done, self._total = int(done), int(total)
        if self._stop.is_set():
            raise Stopped()

    def _run(self) -> None:
        try:
            out = self._work(self._report)
            with self._lock:
                self.result = out
        except Stopped:
            with self._lock:
                self.stopped = True
        except Exception as e:  # shown on the page; the thread must not die silently
            with self._lock:
                self.error = f"{type(e).__name__}: {e}"

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def progress(self) -> tuple[int, int]:
        with self._lock:
            return self._done, self._total

    def stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)
