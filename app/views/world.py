"""Pictures of the world: the environment's own render where the replay's layout names its
objects and items, an SVG drawing of a replay step otherwise, and the backpack strip (the EV item bits).

Replay steps come from ``InterventionSampled.replay``: ``{"layout": {height, width, object_names,
objects: [[row, col, name]]}, "steps": [{"agent": [r, c], "items": [names], "action": int}]}``.
"""

from __future__ import annotations

import html
from typing import Sequence

import numpy as np

from app.views.colors import ROLE_COLORS

ACTION_NAMES = ("up", "down", "left", "right", "pickup", "transform")
CELL_PX = 34
_OBJECT_PALETTE = ("#8D6E63", "#90A4AE", "#FFB74D", "#4DB6AC", "#BA68C8", "#F06292", "#AED581", "#4FC3F7",
                   "#FFD54F", "#A1887F", "#7986CB", "#E57373")


def frame_from_replay(layout: dict, step: dict, t: int) -> np.ndarray | None:
    """Draw one replay step with the crafting world's own renderer
    (:func:`hrc.envs.render.render_replay_frame`); its counter shows ``t``, the replay's step.
    None when the layout cannot be drawn that way (the caller falls back to the SVG)."""
    from hrc.envs.render import render_replay_frame

    try:
        return render_replay_frame(layout, step["agent"], step.get("items", []), t)
    except (KeyError, ValueError):
        return None


def replay_svg(layout: dict | None, step: dict, width_px: int = 340) -> str:
    """A crisp SVG of one replay step (objects as labelled tiles, the agent as a dot)."""
    H = int((layout or {}).get("height", 10))
    W = int((layout or {}).get("width", 10))
    cell = max(16, min(CELL_PX, width_px // max(W, 1)))
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W * cell}" height="{H * cell}" '
             f'viewBox="0 0 {W * cell} {H * cell}" style="border-radius:8px">',
             f'<rect width="{W * cell}" height="{H * cell}" fill="#F4F1EA"/>']
    for r in range(H):
        for c in range(W):
            if r in (0, H - 1) or c in (0, W - 1):
                parts.append(f'<rect x="{c * cell}" y="{r * cell}" width="{cell}" height="{cell}" fill="#6D6A64"/>')
    names = list((layout or {}).get("object_names", []))
    for r, c, name in (layout or {}).get("objects", []):
        k = names.index(name) if name in names else 0
        color = _OBJECT_PALETTE[k % len(_OBJECT_PALETTE)]
        parts.append(f'<rect x="{c * cell + 2}" y="{r * cell + 2}" width="{cell - 4}" height="{cell - 4}" rx="5" '
                     f'fill="{color}"><title>{html.escape(name)}</title></rect>')
        parts.append(f'<text x="{c * cell + cell / 2}" y="{r * cell + cell / 2 + 4}" font-size="{cell * 0.36:.0f}" '
                     f'text-anchor="middle" fill="#fff" font-family="sans-serif">{html.escape(name[:2])}</text>')
    ar, ac = step.get("agent", [1, 1])
    parts.append(f'<circle cx="{ac * cell + cell / 2}" cy="{ar * cell + cell / 2}" r="{cell * 0.3:.1f}" '
                 f'fill="{ROLE_COLORS["intervened"]}" stroke="#fff" stroke-width="2"/>')
    parts.append("</svg>")
    return "".join(parts)


def backpack_html(all_items: Sequence[str], held: Sequence[str], goal: str | None = None) -> str:
    """The item bits as a strip of chips: held ones filled."""
    held_set = set(held)
    chips = []
    for name in all_items:
        on = name in held_set
        style = (f"background:{ROLE_COLORS['controllable']};color:#fff;border-color:{ROLE_COLORS['controllable']}"
                 if on else "background:#fff;color:#6B7280")
        if name == goal:
            style += f";box-shadow:0 0 0 2px {ROLE_COLORS['goal']}"
        chips.append(f'<span class="hrc-item" style="{style}">{"✔ " if on else ""}{html.escape(name)}</span>')
    return '<div class="hrc-backpack">' + "".join(chips) + "</div>"


def action_name(a) -> str:
    try:
        return ACTION_NAMES[int(a)]
    except (TypeError, ValueError, IndexError):
        return "—"
