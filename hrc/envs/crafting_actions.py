"""The six actions of a crafting world: four moves, pickup and transform (rules in :mod:`hrc.envs.crafting`)."""

from __future__ import annotations

UP, DOWN, LEFT, RIGHT, PICKUP_ACTION, TRANSFORM_ACTION = range(6)
ACTION_NAMES = ("up", "down", "left", "right", "pickup", "transform")
N_ACTIONS = len(ACTION_NAMES)
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""(d_row, d_col) for up, down, left, right."""
