"""Helpers shared by the engine and ranking tests (each was written twice before)."""

from __future__ import annotations

import numpy as np

from hrc.engine import HRCEngine
from tests.test_engine_loop import stream


def transitions_from_rows(rows, names, actions=None):
    """(X_t, X_{t+1}, actions) of a hand-made transition table.

    ``rows`` are ``(items before, items after, count)``: ``count`` copies of one transition, the
    items named by ``names``; the actions are all 0 unless given."""
    x, xn = [], []
    for before, after, count in rows:
        for _ in range(count):
            x.append([n in before for n in names])
            xn.append([n in after for n in names])
    x, xn = np.array(x, dtype=np.uint8), np.array(xn, dtype=np.uint8)
    a = np.zeros(len(x), dtype=np.int64) if actions is None else actions
    return x, xn, a


def assert_resume_is_exact(cfg, tmp_path) -> HRCEngine:
    """A run stopped after two interventions, saved and loaded, ends exactly as the run made in one
    go (same config, same state at the stop, same event stream); returns the whole run."""
    whole = HRCEngine(cfg)
    whole.run("end")
    part = HRCEngine(cfg)
    part.run("intervention")
    part.run("intervention")
    part.save(tmp_path / "ck")
    resumed = HRCEngine.load(tmp_path / "ck")
    assert resumed.config == cfg and resumed.state == part.state
    resumed.run("end")
    assert stream(resumed.events) == stream(whole.events)
    return whole
