"""The app's small stylesheet (chips, status strip, legend) and the HTML snippets that use it."""

from __future__ import annotations

import html
from typing import Sequence

from app.views.colors import ROLE_COLORS

CSS = """
<style>
.block-container { padding-top: 2.2rem; padding-bottom: 2rem; max-width: 1500px; }
.hrc-strip { display: flex; flex-wrap: wrap; gap: 10px; margin: 4px 0 10px 0; }
.hrc-card { background: #F8F9FB; border: 1px solid #E6E9EF; border-radius: 10px; padding: 8px 12px;
            min-width: 120px; }
.hrc-card .lbl { font-size: 0.72rem; color: #6B7280; text-transform: uppercase; letter-spacing: .04em; }
.hrc-card .val { font-size: 1.15rem; font-weight: 600; color: #1F2937; line-height: 1.35; }
.hrc-card .sub { font-size: 0.75rem; color: #6B7280; }
.hrc-sets > div { margin: 1px 0 3px 0; }
.hrc-sets .lbl { display: inline-block; min-width: 150px; font-size: 0.72rem; color: #6B7280; text-transform: uppercase;
                 letter-spacing: .04em; }
.hrc-card { flex: 1 1 130px; }
.hrc-chip { display: inline-flex; align-items: center; gap: 5px; font-size: 0.8rem; margin: 2px 8px 2px 0;
            color: #374151; }
.hrc-dot { width: 12px; height: 12px; border-radius: 3px; display: inline-block; }
.hrc-line { width: 22px; height: 0; display: inline-block; }
.hrc-legend { margin: 2px 0 6px 0; }
.hrc-set { display: inline-block; padding: 1px 8px; border-radius: 999px; font-size: 0.8rem; margin: 2px 3px 2px 0;
           color: #fff; font-weight: 500; }
.hrc-backpack { display: flex; flex-wrap: wrap; gap: 5px; margin: 6px 0; }
.hrc-item { border: 1px solid #D1D5DB; border-radius: 6px; padding: 1px 7px; font-size: 0.78rem; }
.hrc-explain { color: #4B5563; font-size: 0.86rem; margin: -4px 0 8px 0; }
.hrc-badge { display: inline-block; padding: 2px 10px; border-radius: 999px; font-size: 0.78rem;
             font-weight: 600; margin-left: 6px; vertical-align: middle; }
.hrc-tie { background: #FFF8E1; border-left: 4px solid #F0C419; padding: 6px 10px; border-radius: 4px;
           font-size: 0.86rem; color: #4B5563; margin: 6px 0; }
</style>
"""

EXPLAIN = {
    "intervention": "An **intervention** do(X=1) achieves a subgoal with its trained policy and then explores "
                    "randomly; the transitions that follow show which new subgoals that subgoal unlocks.",
    "ece": "**ECE** (expected causal effect) = how much more likely the final goal is within Δ steps when the "
           "subgoal is forced on than when it is off, estimated by rollouts of the learned model.",
    "undiscoverable": "An edge is **not discoverable** when, because achieved subgoals stay achieved "
                      "(persistence), no data can show that parent mattering; no method can recover it.",
    "probes": "A **system probe** is one environment step; every cost in HRC is counted in probes.",
    "hierarchy": "Rows are hierarchy levels: a subgoal's level is 1 + the highest level of its parents; A (the "
                 "random actions) is on top.",
}


def set_chips(names: Sequence[str], role: str, empty: str = "∅", limit: int = 12) -> str:
    if not names:
        return f'<span class="sub">{empty}</span>'
    color = ROLE_COLORS[role]
    fg = "#1B1B1B" if role in ("reachable", "untouched") else "#fff"
    shown = "".join(f'<span class="hrc-set" style="background:{color};color:{fg}">{html.escape(n)}</span>'
                    for n in list(names)[:limit])
    if len(names) > limit:
        shown += f'<span class="sub"> +{len(names) - limit} more</span>'
    return shown


def card(label: str, value: str, sub: str = "", grow: int = 0) -> str:
    style = f' style="flex-grow:{grow}"' if grow else ""
    return (f'<div class="hrc-card"{style}><div class="lbl">{label}</div><div class="val">{value}</div>'
            + (f'<div class="sub">{sub}</div>' if sub else "") + "</div>")


def fmt_int(x) -> str:
    try:
        x = int(x)
    except (TypeError, ValueError):
        return "—"
    if x >= 1_000_000:
        return f"{x / 1e6:.2f} M"
    if x >= 10_000:
        return f"{x / 1e3:.1f} k"
    return f"{x:,}"
