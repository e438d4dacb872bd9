""""Run to end" in a worker process: the engine steps on its own interpreter, the page only reads.

Decision: a worker *process* (multiprocessing's forkserver, with ``hrc.engine`` preloaded once
per server process), not a thread in the server. The engine's stepping is Python and numpy that
holds the GIL; in a thread it shares one interpreter with Streamlit's script runs (every panel
refresh, every other browser session), and a run measured 7-12x slower there than in plain
Python. In its own process it runs at plain-Python speed on its own core, and the page can
redraw every panel every couple of seconds without slowing it. Forkserver, not fork: the
Streamlit server is multi-threaded (forking it can copy held locks); the fork server is a
clean single-threaded process that imported torch once, so a worker starts in milliseconds
instead of re-importing torch (about 2 s) for every run.

The protocol is JSON only (no pickled data crosses it, beside multiprocessing's own start-up of
the worker function): the worker sends each event's ``to_dict()`` as one JSON message, and at
the end one ``{"__worker__": ...}`` control message naming the checkpoint it wrote. The engine
comes back to the page through that checkpoint (``HRCEngine.save`` / ``HRCEngine.load``, the
same exact-resume path as ``hrc resume``), so Step, Save and the other engine features keep
working on the page's own engine after the run.

Stop: a ``multiprocessing.Event``. The worker checks it after every event and, inside the long
phases, the runner checks it every primitive step (``HierarchicalRunner.interrupt``): a training
chunk ends early (exactly as when the budget runs out), an intervention sampling in flight is
abandoned (its data is dropped; the policy updates its steps made stay) and done again by the next
step; an evaluation is not cut (its success figure would change). Decision: so a stopped run is a
valid run that continues deterministically from where it stopped, but it is not the same run as
one never stopped.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import threading
from pathlib import Path

ENGINE_MODULES = ["hrc.engine.engine", "hrc.engine.checkpoint", "hrc.envs", "hrc.discovery", "hrc.discovery.ssd",
                  "hrc.ranking", "app.engine_preload"]
"""What a run imports (``hrc.engine`` itself imports lazily, PEP 562: naming it imports nothing);
``app.engine_preload`` builds a throwaway engine, which loads the rest (torch.optim, sklearn)."""
PRELOAD = ["__main__", *ENGINE_MODULES, "app.live_worker"]
"""Imported once by the fork server, so each worker starts with torch and the engine loaded
("__main__": the server's main script, e.g. Streamlit's CLI, is then not re-imported by every worker)."""
_ctx_lock = threading.Lock()
_ctx = None


def context():
    """The multiprocessing context of the workers (forkserver where the platform has it)."""
    global _ctx
    with _ctx_lock:
        if _ctx is None:
            if "forkserver" in mp.get_all_start_methods():
                _ctx = mp.get_context("forkserver")
                _ctx.set_forkserver_preload(PRELOAD)
            else:  # no fork server on this platform: plain spawn (each run imports torch)
                _ctx = mp.get_context("spawn")
        return _ctx


def warm() -> None:
    """Start the fork server now (it imports the engine), so the first Run to end finds it ready."""
    ctx = context()
    if ctx.get_start_method() == "forkserver":
        from multiprocessing import forkserver
        forkserver.ensure_running()


def control(message: dict) -> bytes:
    return json.dumps({"__worker__": message}).encode()


def worker_main(conn, stop, config: dict, checkpoint_in: str | None, checkpoint_out: str,
                max_steps: int | None) -> None:
    """The worker process: build (or load) the engine, step it to the end or to Stop, save it."""
    from hrc.engine import HRCConfig, HRCEngine
    from hrc.policies.runner import PhaseInterrupted

    try:
        engine = HRCEngine.load(checkpoint_in) if checkpoint_in else HRCEngine(HRCConfig.from_dict(config))
    except Exception as e:  # reported on the page; nothing to save
        conn.send_bytes(control({"error": f"{type(e).__name__}: {e}", "checkpoint": None}))
        conn.close()
        return
    engine.runner.interrupt = stop.is_set
    error, done = None, 0
    try:
        while not engine.finished and not stop.is_set():
            if max_steps is not None and done >= max_steps:
                break
            ev = engine.step()
            done += 1
            conn.send_bytes(json.dumps(ev.to_dict()).encode())
    except PhaseInterrupted:
        pass  # Stop inside a sampling phase: the engine is still at the last event
    except Exception as e:  # the page shows it; the engine state before the failing phase is saved
        error = f"{type(e).__name__}: {e}"
    engine.runner.interrupt = None
    try:
        engine.save(Path(checkpoint_out))
        saved = checkpoint_out
    except Exception as e:
        saved, error = None, error or f"could not hand the engine back: {type(e).__name__}: {e}"
    conn.send_bytes(control({"error": error, "checkpoint": saved, "stopped": stop.is_set()}))
    conn.close()
