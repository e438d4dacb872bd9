"""One live HRC engine per browser session, and the background worker behind "Run to end".

Nothing here calls Streamlit. The page keeps a :class:`LiveRun` in ``st.session_state``. "Run to end"
of a real :class:`~hrc.engine.HRCEngine` runs in a worker process (see :mod:`app.live_worker` for
why); a supervisor thread of this process receives its events, appends them to the run and writes a
lock-guarded :class:`Progress`, which auto-refreshing fragments read; at the end the engine comes
back through its checkpoint. Any other engine object (the tests' stand-ins) is stepped by a thread.
Stop is a ``threading.Event``; :meth:`LiveRun.start_worker` refuses to start a second worker. A
refreshed browser tab is a new session and cannot reach the old worker, so the worker also stops
itself when nobody has polled it for :data:`ORPHAN_TIMEOUT_S` seconds.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import threading
import time
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any

ORPHAN_TIMEOUT_S = 60.0
"""A worker whose progress nobody has read for this long belongs to a closed tab and stops."""
SUPERVISOR_POLL_S = 0.1
"""How often the supervisor thread looks at Stop while it waits for the worker's next event."""
MAX_STEPS_PER_INTERVENTION = 50
"""Safety bound for "Next intervention": events stepped before giving up waiting for a sampling event."""


@dataclass
class Progress:
    """What the worker reports; read and written only under ``lock``."""

    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    running: bool = False
    steps: int = 0
    probes: int = 0
    budget: int = 1
    last_event: str = ""
    error: str | None = None
    stopped: bool = False
    started: float = 0.0
    """``time.monotonic()`` when the run's worker was started."""
    handing_back: bool = False
    """The worker has ended and the engine is on its way back to the page (its checkpoint being read)."""
    heartbeat: float = field(default_factory=time.monotonic)

    def read(self) -> dict:
        with self.lock:
            self.heartbeat = time.monotonic()
            return {"running": self.running, "steps": self.steps, "probes": self.probes, "budget": self.budget,
                    "last_event": self.last_event, "error": self.error, "stopped": self.stopped,
                    "handing_back": self.handing_back, "started": self.started}


def engine_config_kwargs(settings: dict) -> dict:
    """Map the sidebar settings to HRCConfig keyword arguments, keeping only fields HRCConfig has."""
    from dataclasses import fields

    from hrc.engine import HRCConfig

    known = {f.name for f in fields(HRCConfig)}
    out = {k: v for k, v in settings.items() if k in known and v is not None}
    if isinstance(out.get("policy"), dict):  # a world's own policy settings (Crafter's replay capacity)
        out["policy"] = HRCConfig.from_dict({"policy": out["policy"]}).policy
    return out


class LiveRun:
    """A live engine and the event dicts it has emitted (the page renders only these dicts)."""

    def __init__(self, settings: dict, engine: Any | None = None):
        self.settings = dict(settings)
        if engine is None:
            from hrc.engine import HRCConfig, HRCEngine

            engine = HRCEngine(HRCConfig(**engine_config_kwargs(settings)))
        self.engine = engine
        self._events: list[dict] = [self._as_dict(e) for e in getattr(engine, "events", []) or []]
        self.lock = threading.Lock()
        self.progress = Progress(budget=int(settings.get("budget") or 1))
        self._stop = threading.Event()
        self._worker: threading.Thread | None = None

    # ------------------------------------------------------------------ reading
    @staticmethod
    def _as_dict(event: Any) -> dict:
        return event.to_dict() if hasattr(event, "to_dict") else dict(event)

    @property
    def events(self) -> list[dict]:
        with self.lock:
            return list(self._events)

    @property
    def n_events(self) -> int:
        with self.lock:
            return len(self._events)

    @property
    def phase(self) -> str | None:
        """The engine's next phase (its EngineState's), None for an engine object without one."""
        return getattr(getattr(self.engine, "state", None), "phase", None)

    @property
    def finished(self) -> bool:
        done = getattr(self.engine, "finished", None)
        if isinstance(done, bool):
            return done
        with self.lock:
            return bool(self._events) and self._events[-1].get("kind") == "Finished"

    @property
    def running(self) -> bool:
        return self._worker is not None and self._worker.is_alive()

    # ------------------------------------------------------------------ stepping (main thread)
    def step(self, choice: str | None = None) -> dict | None:
        """One engine event; None when the run is finished or the worker owns the engine.
        ``choice``: the user's intervention at a choice point (``HRCEngine.step(choice=...)``)."""
        if self.running or self.finished:
            return None
        ev = self._as_dict(self.engine.step() if choice is None else self.engine.step(choice=choice))
        with self.lock:
            self._events.append(ev)
        return ev

    def next_intervention(self) -> list[dict]:
        """Step until the next intervention has been sampled (or the run ends)."""
        out: list[dict] = []
        for _ in range(MAX_STEPS_PER_INTERVENTION):
            ev = self.step()
            if ev is None:
                break
            out.append(ev)
            if ev.get("kind") in ("InterventionSampled", "Finished"):
                break
        return out

    def render_frame(self):
        """The environment's current frame (rgb array) or None; never while the worker runs."""
        if self.running or not hasattr(self.engine, "render"):
            return None
        try:
            return self.engine.render()
        except Exception:  # rendering is a nicety: a world without a picture still runs
            return None

    # ------------------------------------------------------------------ the worker
    def start_worker(self, max_steps: int | None = None) -> bool:
        """Start "Run to end" in a background thread; False if one is already running or nothing is left."""
        if self.running or self.finished:
            return False
        self._stop.clear()
        with self.progress.lock:
            self.progress.running = True
            self.progress.error = None
            self.progress.stopped = False
            self.progress.handing_back = False
            self.progress.steps = 0
            self.progress.probes = self.probes_spent()  # the run goes on from what it has spent
            self.progress.budget = int(self.settings.get("budget") or self.progress.budget)
            self.progress.heartbeat = self.progress.started = time.monotonic()
        target = self._supervise if self._in_process_worker() else self._work
        self._worker = threading.Thread(target=target, args=(max_steps,), name="hrc-run-to-end", daemon=True)
        self._worker.start()
        return True

    def probes_spent(self) -> int:
        """System probes the run has spent so far (the engine's count, else the last event's)."""
        total = getattr(self.engine, "total_probes", None)
        if isinstance(total, int):
            return total
        with self.lock:
            return int(self._events[-1].get("probes", 0) or 0) if self._events else 0

    def _in_process_worker(self) -> bool:
        """A real engine runs in a worker process; stand-ins (no checkpoints) in a thread."""
        from hrc.engine import HRCEngine  # a required part of the package: no fallback

        return isinstance(self.engine, HRCEngine)

    def stop(self) -> None:
        self._stop.set()

    @property
    def stop_requested(self) -> bool:
        return self._stop.is_set()

    def join(self, timeout: float | None = None) -> None:
        if self._worker is not None:
            self._worker.join(timeout)

    def _work(self, max_steps: int | None) -> None:
        done = 0
        try:
            while not self._stop.is_set() and not self.finished:
                if max_steps is not None and done >= max_steps:
                    break
                with self.progress.lock:
                    if time.monotonic() - self.progress.heartbeat > ORPHAN_TIMEOUT_S:
                        self.progress.stopped = True
                        break
                self._record(self._as_dict(self.engine.step()))
                done += 1
            if self._stop.is_set():
                with self.progress.lock:
                    self.progress.stopped = True
        except Exception as e:  # the page shows the message; the worker must not die silently
            with self.progress.lock:
                self.progress.error = f"{type(e).__name__}: {e}"
        finally:
            with self.progress.lock:
                self.progress.running = False

    def _record(self, ev: dict) -> None:
        with self.lock:
            self._events.append(ev)
        with self.progress.lock:
            self.progress.steps += 1
            self.progress.probes = int(ev.get("probes", self.progress.probes) or 0)
            self.progress.last_event = str(ev.get("kind", ""))

    def _orphaned(self) -> bool:
        with self.progress.lock:
            return time.monotonic() - self.progress.heartbeat > ORPHAN_TIMEOUT_S

    def _supervise(self, max_steps: int | None) -> None:
        """Run the engine to the end in a worker process, stream its events in, take the engine back."""
        from app import live_worker as LW

        ctx = LW.context()
        tmp = Path(tempfile.mkdtemp(prefix="hrc-live-"))
        error: str | None = None
        try:
            checkpoint_in = None
            if getattr(self.engine, "events", None):  # a run in progress: hand over its exact state
                checkpoint_in = str(self.engine.save(tmp / "in"))
            receive, send = ctx.Pipe(duplex=False)
            stop = ctx.Event()
            proc = ctx.Process(target=LW.worker_main, name="hrc-run-to-end", daemon=True,
                               args=(send, stop, self.engine.config.to_dict(), checkpoint_in, str(tmp / "out"),
                                     max_steps))
            proc.start()
            send.close()
            result = None
            while result is None:
                if not stop.is_set() and (self._stop.is_set() or self._orphaned()):
                    stop.set()
                if receive.poll(SUPERVISOR_POLL_S):
                    try:
                        msg = json.loads(receive.recv_bytes())
                    except EOFError:
                        break
                    if "__worker__" in msg:
                        result = msg["__worker__"]
                        with self.progress.lock:
                            self.progress.handing_back = True
                    else:
                        self._record(msg)
                elif not proc.is_alive() and not receive.poll():
                    break
            proc.join(10)
            if result is None:
                error = f"the run's worker process ended without handing the engine back (exit code {proc.exitcode})"
            else:
                error = result.get("error")
                if result.get("checkpoint"):
                    engine = type(self.engine).load(result["checkpoint"])
                    with self.lock:  # the engine's own log is the truth (it equals what was streamed)
                        self._events = [self._as_dict(e) for e in engine.events]
                    self.engine = engine
            with self.progress.lock:
                self.progress.stopped = stop.is_set()
                self.progress.probes = self.probes_spent()
        except Exception as e:  # the page shows the message; the supervisor must not die silently
            error = f"{type(e).__name__}: {e}"
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            with self.progress.lock:
                self.progress.error = error
                self.progress.handing_back = False
                self.progress.running = False

    # ------------------------------------------------------------------ save
    def save(self, directory) -> Path:
        """Write the engine's run directory: events.jsonl, curve.csv, summary.json (through
        :func:`hrc.engine.recording.write_run`, the layout of every HRC run) and checkpoint/."""
        from hrc.engine.recording import write_run

        out = Path(directory)
        write_run(self.engine, out)  # the engine's own log: it equals the events streamed to this page
        self.engine.save(out / "checkpoint")
        return out
