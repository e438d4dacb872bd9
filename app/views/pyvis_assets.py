"""Where a graph page's vis-network comes from: the app's own server, or in line; never outside the machine."""

from __future__ import annotations

import re
from pathlib import Path

_EXTERNAL_TAGS = re.compile(
    r"<link\b[^>]*href=\"(?:https?:)?//[^\"]*\"[^>]*/?>|"
    r"<link\b[^>]*href=\"\.\./[^\"]*\"[^>]*/?>|"
    r"<script\b[^>]*src=\"[^\"]*\"[^>]*>\s*</script>",
    re.S,
)


def strip_external(html: str) -> str:
    """Remove every tag that loads something from outside the page (CDN or relative path)."""
    return _EXTERNAL_TAGS.sub("", html)


STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
"""Streamlit's static folder of the app (``server.enableStaticServing``), served at ``/app/static/``."""
SERVED_FILES = ("vis-9.0.4/vis-network.min.js", "vis-9.0.4/vis-network.css", "bindings/utils.js")
"""pyvis's own copies of vis-network and its helper script, as the app's server serves them."""
_SERVED: dict[Path, str | None] = {}


def served_assets(static_dir: Path = STATIC_DIR) -> str | None:
    """The URL folder from which the app's server serves vis-network, or None (then each page carries it in line).

    Decision: a graph page in line carries 0.7 MB of vis-network; every Explore redraw sent it twice
    (discovered and truth) over the websocket and Chromium compiled it again in each pane. Served
    from the app's own server (never a CDN: the app works offline), a page is a few kB and the
    browser compiles the script once and keeps it. The files are copied from the installed pyvis
    (so they always match it) into ``app/static/pyvis/``, once per process; where the folder cannot
    be written, pages stay self-contained."""
    if static_dir not in _SERVED:
        _SERVED[static_dir] = _copy_pyvis_assets(static_dir)
    return _SERVED[static_dir]


def _copy_pyvis_assets(static_dir: Path) -> str | None:
    from importlib.util import find_spec

    from hrc.atomic import write_bytes_atomic

    # Found, not imported: a restarted server draws its cached pages without loading pyvis.
    spec = find_spec("pyvis")
    if spec is None or not spec.origin:
        return None
    lib = Path(spec.origin).resolve().parent / "lib"
    out = static_dir / "pyvis"
    try:
        for rel in SERVED_FILES:
            src, dst = lib / rel, out / rel
            raw = src.read_bytes()
            if not dst.is_file() or dst.read_bytes() != raw:
                dst.parent.mkdir(parents=True, exist_ok=True)
                write_bytes_atomic(dst, raw)   # a server reading the file sees the old one or the new one
    except OSError:
        return None
    return "/app/static/pyvis"


def served_tags(url: str) -> str:
    js, css, utils = (f"{url}/{rel}" for rel in SERVED_FILES)
    return (f'<link rel="stylesheet" href="{css}" type="text/css" />'
            f'<script src="{js}"></script><script src="{utils}"></script>')
