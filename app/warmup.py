"""Warm the engine's imports (torch, the policies) and the fork server of "Run to end" in the
background, once per server process.

The Explore page opens on a recorded run and needs no engine, so it renders first; right after the
first render a daemon thread imports ``hrc.engine`` so that the first Step does not wait for torch.
The thread makes no Streamlit calls and changes no shared state besides Python's module cache.
"""

from __future__ import annotations

import threading
import time

WARMUP_DELAY_S = 3.0
"""Wait this long after the first render before importing: the server is still sending that
render to the browser, and an import holding the GIL would delay it."""
_lock = threading.Lock()
_started = False


def start_engine_warmup() -> bool:
    """Start the import thread unless it already ran in this process; True if started now."""
    global _started
    with _lock:
        if _started:
            return False
        _started = True
    threading.Thread(target=_import_engine, name="hrc-engine-warmup", daemon=True).start()
    return True


def _import_engine() -> None:
    time.sleep(WARMUP_DELAY_S)
    try:
        import importlib

        from app import live_worker
        # The fork server of "Run to end" first: it imports the engine in its own process (measured:
        # 8 s at load 4, during which a first Run to end waits), beside the imports below.
        live_worker.warm()
        # hrc.engine imports lazily (PEP 562): name the modules a Step uses, or nothing is imported.
        for name in live_worker.ENGINE_MODULES + ["hrc.engine.compare"]:
            importlib.import_module(name)
    except Exception:  # a broken engine shows its error when the user steps, not here
        pass
