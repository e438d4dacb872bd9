"""Shared fixtures. The repository root is put on sys.path once here, so every test can import
``app`` and ``tests`` helpers (tests/app_helpers.py, tests/engine_fixtures.py) as plain modules."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
if sys.path[:1] != [str(REPO)]:
    sys.path.insert(0, str(REPO))   # first: this repository's ``tests`` and ``app`` before any installed one


@pytest.fixture
def fresh_caches():
    """Streamlit's caches emptied before the test, so one test's cached runs and worlds cannot leak
    into another (AppTest runs every script in this process)."""
    import streamlit as st

    st.cache_data.clear()
    st.cache_resource.clear()
    yield
