"""The shipped recorded runs, cached once per server: loaded runs and their ground truths."""

from __future__ import annotations

import streamlit as st

from app.runs import LoadedRun, RunError, load_default_run, load_shipped, true_graph_of


@st.cache_data(show_spinner=False, max_entries=8)
def shipped_run(name: str) -> LoadedRun:
    return load_shipped(name)


@st.cache_data(show_spinner=False, max_entries=4)
def _cached_default_run() -> LoadedRun:
    return load_default_run()


def default_run() -> LoadedRun | None:
    """The first shipped run, or None when none ships (the page then says how to record one)."""
    try:
        return _cached_default_run()
    except RunError:
        return None


@st.cache_resource(show_spinner=False, max_entries=16)
def truth_for_shipped(name: str):
    """Ground truth of a shipped run; SubgoalGraph is immutable, so sharing it is safe."""
    from hrc.graphs import discoverable_parents
    true = true_graph_of(shipped_run(name))
    return true, discoverable_parents(true)
