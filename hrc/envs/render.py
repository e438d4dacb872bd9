"""Numpy rasteriser for the worlds (``render_mode="rgb_array"``).

Crafting worlds: the grid (one sprite tile per cell: wall, floor, object, object with the
agent), then the backpack strip (every item of the book; held items in full colour,
missing ones faded; the goal framed in gold), then the step count "t/max". Tiles are
built once per (book, tile size) and cached; a frame is a single gather
``tiles[tile_index_grid]`` plus a reshape.

Synthetic world: one coloured cell per node (on green, off grey, goal framed in gold,
the node of the last action framed in blue), wrapped into rows, and the step count.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from hrc.envs.sprites import FLOOR, SIZE, agent_sprite, sprite

SCALE = 2
TILE = SIZE * SCALE                       # 32-pixel cells
SLOT = TILE                               # backpack slot
TEXT_SCALE = 3
MARGIN = 4
BACKGROUND = (250, 248, 240)
GOLD = (230, 170, 20)
BLUE = (40, 90, 220)
FADE = 0.3
NODE_CELL = 14
NODES_PER_ROW = 25
ON_COLOUR = (60, 170, 80)
OFF_COLOUR = (200, 200, 200)
TEXT_COLOUR = (40, 40, 40)

# 3×5 digit font ("/" included) for the step counter
_FONT = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001010010010",
    "8": "111101111101111", "9": "111101111001111", "/": "001001010100100", " ": "000000000000000",
}


def step_counter(t: int, max_steps: int) -> str:
    """"t/limit" while the episode is within its step limit; past it (HRC's sampling keeps a world
    stepping after the limit) only "t", so a frame never shows a count beyond its limit."""
    t, max_steps = int(t), int(max_steps)
    return f"{t}/{max_steps}" if 0 < max_steps and t <= max_steps else str(t)


def text_image(text: str, scale: int = TEXT_SCALE, colour=TEXT_COLOUR) -> np.ndarray:
    """Digits, spaces and '/' as an RGB image on the background colour."""
    glyphs = [np.array([c == "1" for c in _FONT[ch]], dtype=bool).reshape(5, 3) for ch in text]
    gap = np.zeros((5, 1), dtype=bool)
    mask = np.concatenate([m for g in glyphs for m in (g, gap)][:-1] or [gap], axis=1)
    mask = np.kron(mask, np.ones((scale, scale), dtype=bool))
    img = np.empty(mask.shape + (3,), dtype=np.uint8)
    img[:] = BACKGROUND
    img[mask] = colour
    return img


def _upscale(img: np.ndarray, scale: int = SCALE) -> np.ndarray:
    return np.kron(img, np.ones((scale, scale, 1), dtype=np.uint8))


def _frame(img: np.ndarray, colour, width: int = 2) -> np.ndarray:
    out = img.copy()
    out[:width], out[-width:], out[:, :width], out[:, -width:] = colour, colour, colour, colour
    return out


@lru_cache(maxsize=32)
def crafting_tiles(object_names: tuple[str, ...]) -> np.ndarray:
    """(2K + 3, TILE, TILE, 3): floor, wall, floor+agent, then each object, then object+agent."""
    rgb, mask = agent_sprite()

    def with_agent(img):
        out = img.copy()
        out[mask] = rgb[mask]
        return out

    floor = np.empty((SIZE, SIZE, 3), dtype=np.uint8)
    floor[:] = FLOOR
    base = [floor, sprite("wall"), with_agent(floor)]
    objs = [sprite(o) for o in object_names]
    tiles = np.stack([_upscale(t) for t in base + objs + [with_agent(o) for o in objs]])
    tiles.setflags(write=False)
    return tiles


@lru_cache(maxsize=32)
def _item_slots(item_names: tuple[str, ...], goal: int) -> tuple[np.ndarray, np.ndarray]:
    held = np.stack([_upscale(sprite(n)) for n in item_names])
    faded = (held * FADE + np.array(BACKGROUND) * (1 - FADE)).astype(np.uint8)
    held[goal], faded[goal] = _frame(held[goal], GOLD), _frame(faded[goal], GOLD)
    return held, faded


def _compose(rows: list[np.ndarray]) -> np.ndarray:
    width = max(r.shape[1] for r in rows) + 2 * MARGIN
    parts = []
    for r in rows:
        pad = np.empty((r.shape[0], width, 3), dtype=np.uint8)
        pad[:] = BACKGROUND
        pad[:, MARGIN: MARGIN + r.shape[1]] = r
        gap = np.empty((MARGIN, width, 3), dtype=np.uint8)
        gap[:] = BACKGROUND
        parts += [gap, pad]
    parts.append(parts[0])
    return np.concatenate(parts, axis=0)


def render_crafting_arrays(object_names: tuple[str, ...], item_names: tuple[str, ...], goal: int,
                           height: int, width: int, objects: np.ndarray, pos: int,
                           items: np.ndarray, t: int, max_steps: int) -> np.ndarray:
    """Draw one crafting world from plain arrays (objects: (H·W,) type per cell, -1 empty)."""
    K = len(object_names)
    tiles = crafting_tiles(tuple(object_names))
    cells = np.asarray(objects, dtype=np.int64).reshape(-1)
    index = np.where(cells >= 0, cells + 3, 0)
    wall = np.zeros((height, width), dtype=bool)
    wall[0, :], wall[-1, :], wall[:, 0], wall[:, -1] = True, True, True, True
    index[wall.reshape(-1)] = 1
    index[pos] = 2 if cells[pos] < 0 else cells[pos] + 3 + K
    grid = tiles[index].reshape(height, width, TILE, TILE, 3).transpose(0, 2, 1, 3, 4)
    grid = grid.reshape(height * TILE, width * TILE, 3)
    held, faded = _item_slots(tuple(item_names), goal)
    per_row = max(1, (width * TILE) // SLOT)
    slots = np.where(np.asarray(items, dtype=bool)[:, None, None, None], held, faded)
    n = len(item_names)
    n_rows = -(-n // per_row)
    strip = np.empty((n_rows * SLOT, per_row * SLOT, 3), dtype=np.uint8)
    strip[:] = BACKGROUND
    for k in range(n):
        r, c = divmod(k, per_row)
        strip[r * SLOT:(r + 1) * SLOT, c * SLOT:(c + 1) * SLOT] = slots[k]
    return _compose([grid, strip, text_image(step_counter(t, max_steps))])


def render_crafting(world, i: int = 0) -> np.ndarray:
    """Frame of world ``i`` of a :class:`~hrc.envs.crafting.BatchedCraftingWorld`."""
    return render_crafting_arrays(world.object_names, world.ev_names, world.goal, world.height, world.width,
                                  world.object_grid(i), int(world.agent_cells[i]), world.items[i], int(world.t[i]),
                                  world.max_steps)


def render_replay_frame(layout: dict, agent, items, t: int) -> np.ndarray:
    """Draw one replay step: ``layout`` from ``BatchedCraftingWorld.describe_layout``, the agent's
    [row, col], the held items (names or a bool vector over ``layout["item_names"]``) and t."""
    try:
        H, W = int(layout["height"]), int(layout["width"])
        object_names = tuple(layout["object_names"])
        item_names = tuple(layout["item_names"])
        goal = item_names.index(layout["goal"])
        cells = np.full(H * W, -1, dtype=np.int64)
        for r, c, name in layout["objects"]:
            cells[int(r) * W + int(c)] = object_names.index(name)
        r, c = (int(v) for v in agent)
    except (KeyError, ValueError, TypeError) as e:
        raise ValueError(f"not a crafting-world replay layout: {e}") from None
    if not (0 < r < H - 1 and 0 < c < W - 1):
        raise ValueError(f"agent cell {[r, c]} is outside the grid interior")
    if isinstance(items, (list, tuple, set, frozenset)) and all(isinstance(n, str) for n in items):
        unknown = [n for n in items if n not in item_names]
        if unknown:
            raise ValueError(f"replay step holds unknown item {unknown[0]!r}")
        held = np.array([n in set(items) for n in item_names], dtype=bool)
    else:
        held = np.asarray(items, dtype=bool).reshape(len(item_names))
    return render_crafting_arrays(object_names, item_names, goal, H, W, cells, r * W + c, held, t,
                                  int(layout.get("max_steps", 0)))


def render_synthetic_arrays(items: np.ndarray, goal: int, last_action: int, t: int, max_steps: int) -> np.ndarray:
    items = np.asarray(items, dtype=bool)
    n = items.size
    per_row = min(n, NODES_PER_ROW)
    n_rows = -(-n // per_row)
    img = np.empty((n_rows * NODE_CELL, per_row * NODE_CELL, 3), dtype=np.uint8)
    img[:] = BACKGROUND
    for k in range(n):
        r, c = divmod(k, per_row)
        cell = np.empty((NODE_CELL, NODE_CELL, 3), dtype=np.uint8)
        cell[:] = BACKGROUND
        cell[1:-1, 1:-1] = ON_COLOUR if items[k] else OFF_COLOUR
        if k == goal:
            cell = _frame(cell, GOLD)
        elif k == last_action:
            cell = _frame(cell, BLUE)
        img[r * NODE_CELL:(r + 1) * NODE_CELL, c * NODE_CELL:(c + 1) * NODE_CELL] = cell
    return _compose([img, text_image(step_counter(t, max_steps))])


def render_synthetic(world, i: int = 0) -> np.ndarray:
    return render_synthetic_arrays(world.items[i], world.goal, int(world.last_action[i]), int(world.t[i]),
                                   world.max_steps)
