"""Helpers for the app tests: AppTest scripts of the whole app, of one page or of the router, and the
few elements the tests read (markdown text, the status strip, the Moment slider).

AppTest runs no JavaScript: a browser's own reports are imitated by setting a widget to the value a
browser would send."""

from __future__ import annotations

from pathlib import Path

from streamlit.testing.v1 import AppTest

REPO = Path(__file__).resolve().parent.parent
MAIN = str(REPO / "app" / "main.py")
TIMEOUT = 120  # seconds: the first Step imports torch and builds the engine, on a loaded 2-core machine
SMALL_TREE = {"ex_world": "Synthetic tree", "ex_tree_b": 2, "ex_tree_d": 3}


def whole_app(timeout: float = TIMEOUT) -> AppTest:
    """The app as ``make run`` starts it (app/main.py), run once."""
    return AppTest.from_file(MAIN, default_timeout=timeout).run()


def script(body: str, timeout: float = TIMEOUT) -> AppTest:
    """An AppTest of ``body`` (Python that draws a page), with the repository importable and
    streamlit imported as ``st``."""
    # Run to end's worker processes import the main script again as "__mp_main__" (multiprocessing's
    # forkserver); there it must draw nothing, as app/main.py does, or a page's callback would run
    # in the fork server of every later test of this process.
    text = f"""
import sys
if __name__ != "__mp_main__":
    sys.path.insert(0, {str(REPO)!r})
    import streamlit as st
    exec(compile({body!r}, "<page>", "exec"))
"""
    return AppTest.from_string(text, default_timeout=timeout)


def page(module: str, before: str = "", timeout: float = TIMEOUT) -> AppTest:
    """An AppTest of one page module of app/screens, imported as ``page``; ``before`` runs between
    the import and ``page.render()``."""
    return script(f"from app.screens import {module} as page\n{before}\npage.render()", timeout)


def page_then(module: str, action: str, timeout: float = TIMEOUT) -> AppTest:
    """An AppTest of one page as it first opens, then drawn again with ``action`` (Python, e.g. an
    upload handler's call) run once before it, as a widget's callback runs before the page."""
    body = "\n".join("    " + line for line in action.strip().splitlines())
    at = page(module, f"if st.session_state.pop('page_then_act', False):\n{body}", timeout).run()
    at.session_state["page_then_act"] = True
    return at.run()


def router(before: str = "") -> AppTest:
    """The router's job for four pages (the app's own main.py picks pages by URL, which AppTest
    cannot set): keep the Explore sidebar's state, then draw the page named in session state;
    ``before`` runs after the pages are imported."""
    return script(f"""from app.screens import compare, draw, explore, tour
{before}
explore.keep_sidebar_state()
pages = {{"explore": explore, "compare": compare, "draw": draw, "tour": tour}}
pages[st.session_state.get("page", "explore")].render()""")


def markdown(at: AppTest) -> str:
    return "\n".join(m.value for m in at.markdown)


def status(at: AppTest) -> str:
    """The status strip above the panels."""
    return next(m.value for m in at.markdown if m.value.startswith('<div class="hrc-strip">'))


def moment(at: AppTest):
    """The Moment slider (its widget key carries the run, so it is found by its label)."""
    return next(s for s in at.slider if s.label == "Moment (event)")


def with_small_tree(at: AppTest, reset: bool = True) -> AppTest:
    """The sidebar set to the small tree (:data:`SMALL_TREE`); with ``reset``, Reset applies it (a new
    live run on screen)."""
    for k, v in SMALL_TREE.items():
        at.session_state[k] = v
    at.run()
    if reset:
        at.button(key="btn_reset").click().run()
    return at
