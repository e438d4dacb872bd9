"""One colour vocabulary for the whole app: node roles, edge statuses, rules, probe phases.

Role and edge colours are the app's own; rule colours come from the engine's ``RULE_COLORS``
(``hrc.engine.compare``) when it exists, so every chart in the project agrees."""

from __future__ import annotations

import zlib

# Node roles (HRC.md §2–3). Colour-blind-friendly hues (Okabe–Ito based).
ROLE_COLORS = {
    "intervened": "#7B3FA0",     # purple: in the intervention set IS
    "controllable": "#009E73",   # green: trained, in the controllable set CS
    "reachable": "#E69F00",      # orange: parents all intervened on, being trained
    "untouched": "#D5D8DC",      # light grey: nothing known yet
    "goal": "#F0C419",           # gold ring: the final goal
    "action": "#4A4A4A",         # the action variable A
}
ROLE_LABELS = {
    "intervened": "intervened (IS)",
    "controllable": "controllable (CS)",
    "reachable": "reachable",
    "untouched": "untouched",
    "goal": "final goal",
}
ROLE_FONT = {"intervened": "#FFFFFF", "controllable": "#FFFFFF", "reachable": "#1B1B1B",
             "untouched": "#1B1B1B", "action": "#FFFFFF"}

# Edge statuses in the discovered-vs-truth overlay.
EDGE_COLORS = {
    "correct": "#2E4057",         # estimated and true
    "missing": "#3A86FF",         # true and discoverable, not (yet) estimated
    "extra": "#E63946",           # estimated, not true
    "undiscoverable": "#B0B0B0",  # true but no method can recover it under persistence
}
EDGE_LABELS = {
    "correct": "correct",
    "missing": "missing",
    "extra": "extra",
    "undiscoverable": "not discoverable",
}

PHASE_COLORS = {
    "sampling": "#7B3FA0",
    "exploration": "#56B4E9",
    "training": "#009E73",
    "evaluation": "#E69F00",
}

_FALLBACK_RULE_COLORS = {
    "random": "#7F7F7F",
    "ece": "#0072B2",
    "shortest-path": "#D55E00",
    "hybrid": "#009E73",
    "oracle-ece": "#56B4E9",
    "oracle-shortest-path": "#E69F00",
    "oracle-hybrid": "#CC79A7",
    "oracle-random": "#BBBBBB",
}
_EXTRA_PALETTE = ("#332288", "#88CCEE", "#44AA99", "#117733", "#999933", "#DDCC77", "#CC6677", "#882255")


def rule_colors() -> dict[str, str]:
    """The project's rule → colour map (the engine's when available, else the app's fallback)."""
    try:
        from hrc.engine.compare import RULE_COLORS  # the single source of truth once it exists
        merged = dict(_FALLBACK_RULE_COLORS)
        merged.update(RULE_COLORS)
        return merged
    except Exception:  # the engine package is not built yet, or failed to import
        return dict(_FALLBACK_RULE_COLORS)


def rule_color(rule: str | None) -> str:
    colors = rule_colors()
    if rule in colors:
        return colors[rule]
    if not rule:
        return "#7F7F7F"
    return _EXTRA_PALETTE[zlib.crc32(str(rule).encode()) % len(_EXTRA_PALETTE)]  # stable across processes
