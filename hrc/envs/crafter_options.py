"""The options of the ``crafter`` spec: names, defaults and value checks, and the package's import.

Kept apart from the world so that a spec can be parsed and checked (``hrc graph``, ``hrc run``'s
argument checks, the app's sidebar) without importing the ``crafter`` package; the bounds are
``hrc/limits.py``'s (docs/limits.md).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from hrc.limits import CRAFTER_MAX_SIZE, CRAFTER_MAX_WORLD_SEED, CRAFTER_MAX_WORLDS, CRAFTER_MIN_SIZE

CRAFTER_VERSION = "1.8.3"
INSTALL_HINT = "pip install 'hrc[crafter]' (crafter==1.8.3)"
KEYS = ("goal", "max_steps", "size", "world_seed", "creatures", "worlds")
DEFAULT_GOAL = "collect_diamond"
DEFAULT_MAX_STEPS = 250
DEFAULT_SIZE = 64            # Crafter's own area
DEFAULT_WORLDS = 16
MIN_SIZE, MAX_SIZE = CRAFTER_MIN_SIZE, CRAFTER_MAX_SIZE
MAX_WORLDS = CRAFTER_MAX_WORLDS
MAX_WORLD_SEED = CRAFTER_MAX_WORLD_SEED
CREATURES = ("on", "off")
DEFAULT_OPTIONS = {"goal": DEFAULT_GOAL, "max_steps": DEFAULT_MAX_STEPS, "size": DEFAULT_SIZE, "world_seed": None,
                   "creatures": "on", "worlds": DEFAULT_WORLDS}


def check_params(params: Mapping[str, Any]) -> None:
    """The value checks of a ``crafter`` spec's options, made before the package is imported."""
    if "size" in params:
        s = params["size"]
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not MIN_SIZE <= s <= MAX_SIZE:
            raise ValueError(f"crafter size= must be an integer from {MIN_SIZE} to {MAX_SIZE} (the world is "
                             f"size x size cells; Crafter's own is {DEFAULT_SIZE}), got {s!r}")
    if "creatures" in params and params["creatures"] not in CREATURES:
        raise ValueError(f"crafter creatures= must be on or off, got {params['creatures']!r}")
    if "world_seed" in params:
        s = params["world_seed"]
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s <= MAX_WORLD_SEED:
            raise ValueError(f"crafter world_seed= must be an integer from 0 to {MAX_WORLD_SEED}, got {s!r}")
    if "worlds" in params:
        w = params["worlds"]
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or not 0 <= w <= MAX_WORLDS:
            raise ValueError(f"crafter worlds= must be an integer from 0 (a new world every reset) to "
                             f"{MAX_WORLDS}, got {w!r}")


def crafter_modules():
    """The ``crafter`` package, or a one-line error naming the extra that installs it."""
    try:
        import crafter  # noqa: F401
        from crafter import constants, engine, objects, worldgen
    except ImportError:
        raise ValueError(f"the crafter world needs the crafter package: {INSTALL_HINT}") from None
    return constants, engine, objects, worldgen


__all__ = ["CRAFTER_VERSION", "INSTALL_HINT", "KEYS", "DEFAULT_GOAL", "DEFAULT_MAX_STEPS", "DEFAULT_SIZE",
           "DEFAULT_WORLDS", "DEFAULT_OPTIONS", "CREATURES", "check_params", "crafter_modules"]
