"""Every size bound of the package, in one place.

The CLI commands, the library loaders and the app all read their bounds from here, so a
file one command writes is a file another accepts, and every refusal states the bound
it hit. Each constant's docstring says why it has its value.

The module also holds the guards that need more than a comparison: :func:`loads_json`
(JSON text with a nesting-depth bound, never a ``RecursionError``), :func:`check_npz` (an
``.npz`` archive whose *decompressed* size is bounded before any array is read: a 3 MB
file may expand to gigabytes) and :func:`check_zip_size` (the same for any zip, e.g. a
torch ``.pt`` file).

Decision: each bound is generous for every published setting (2D-Minecraft, trees up to
depth 7, semi-ER up to n = 500, 2 M probes) and stops the runaway inputs that were found to take minutes or gigabytes
(one size that alone runs for minutes or exhausts memory). Several large-but-allowed
settings together can still make a long run: how long a run may be is its budget's
choice, not a bound's.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import zipfile
import zlib
from typing import Any

MiB = 1024 * 1024
GiB = 1024 * MiB

# ----------------------------------------------------------------- files
MAX_GRAPH_FILE_BYTES = 20 * MiB
"""Graph files (``graph:PATH``, ``--truth``): a MAX_GRAPH_NODES-node graph with MAX_GRAPH_EDGES edges fits."""
MAX_RECIPE_FILE_BYTES = 1 * MiB
"""Recipe books: far more than any hand-written book (63 items at most)."""
MAX_CONFIG_FILE_BYTES = 1 * MiB
"""``--config`` JSON files: a configuration is a few hundred bytes."""
MAX_NPZ_FILE_BYTES = 2 * GiB
"""Transition files and checkpoint arrays, as stored (compressed)."""
MAX_NPZ_DECOMPRESSED_BYTES = 2 * GiB
"""Sum of the arrays of one ``.npz`` once decompressed (≈ 45 M transitions over 22 subgoals
as uint8). Checked from the archive's directory before any array is read."""
MAX_NPZ_MEMBERS = 100_000
"""Arrays in one ``.npz``: a transition file has 5; a checkpoint 6 plus about 8 per hierarchy level,
and a hierarchy has at most MAX_GRAPH_NODES levels (6 + 8 × 10,000 < 100,000)."""
MAX_TORCH_STATE_BYTES = 1 * GiB
"""A checkpoint's ``torch.pt`` (networks and optimisers; a few MB at the default sizes), decompressed."""
MAX_EVENTS_FILE_BYTES = 512 * MiB
"""A run's ``events.jsonl`` (replays of a long 2D-Minecraft run stay well below it)."""
MAX_EVENT_LINE_BYTES = 64 * MiB
"""One event, with its replay trajectories."""
MAX_CURVE_FILE_BYTES = 64 * MiB
MAX_SUMMARY_FILE_BYTES = 16 * MiB
MAX_UPLOAD_ZIP_BYTES = 50 * MiB
"""A run zip uploaded to the app. Decision: stricter than a local run folder (a server's memory is
shared); a recorded run is a few MB and checkpoints are not needed to view it."""
MAX_UPLOAD_ZIP_MEMBERS = 2000
MAX_UPLOAD_MEMBER_BYTES = 40 * MiB
"""One file of an uploaded run zip, decompressed."""
MAX_JSON_DEPTH = 64
"""Nesting depth of any JSON document read (graph files, recipe books, configurations);
the real formats need fewer than 6 levels."""

# ----------------------------------------------------------------- worlds and graphs
MAX_GRAPH_NODES = 10_000
"""Subgoals of any graph: generated (``tree:``, ``semi-er:``) or read from a file. A
10,000-node semi-ER graph (c = 1) is written in about 1 s as a 3.4 MB file."""
MAX_GRAPH_EDGES = 100_000
"""Edges of a graph read from a file (semi-ER with n = 10,000 and c = 1 has about 47,000)."""
MAX_TREE_DEPTH = 64
"""Levels of a ``tree:`` world (each level is one level of the policy hierarchy)."""
MAX_EPISODE_STEPS = 100_000
"""``max_steps=`` of any world, synthetic or crafting."""
COST_MAX_TREE_NODES = 100_000
"""The cost study (``hrc cost``) simulates on bitsets, not worlds, so it takes larger trees than a world."""
COST_MAX_SEMI_ER_NODES = 5_000
"""The cost study's semi-ER bound: generation draws n²/2 edge coins and the random rule's cost grows like n²."""
MAX_SPEC_CHARS = 4096
"""Length of an environment spec string (a path plus a few options)."""

# ----------------------------------------------------------------- Crafter
CRAFTER_MIN_SIZE = 16
"""``size=`` of a ``crafter`` world, least: room for the generator's terrain around the 9 × 7 local
view; Crafter's own world is 64 × 64."""
CRAFTER_MAX_SIZE = 128
"""``size=`` of a ``crafter`` world, largest: generation grows with the area (1.5 to 3 s at 64 × 64, four
times that at 128), and every cached map is a size × size array."""
CRAFTER_MAX_WORLDS = 1024
"""``worlds=``: generated maps a ``crafter`` run shares (default 16); each costs seconds to generate."""
CRAFTER_MAX_WORLD_SEED = 2**31 - 2
"""``world_seed=`` and every map seed of a ``crafter`` world: Crafter seeds numpy's RandomState, which
takes 32-bit seeds."""
CRAFTER_MAP_CACHE_SIZE = 256
"""Generated Crafter maps kept per process (each at most 128 × 128 materials plus its creatures)."""
CRAFTER_MAX_STEPS = MAX_EPISODE_STEPS
"""``max_steps=`` of a ``crafter`` world (default 250): the bound of every world."""

# ----------------------------------------------------------------- run sizes
MAX_NUM_ENVS = 4096
"""Worlds stepped in parallel (``--num-envs``, ``num_envs``); 64 is the default."""
MAX_DELTA = 10_000
"""Δ, random steps after an intervention (``--delta``, ``delta``); the reference uses 50."""
MAX_SAMPLES = 100_000
"""Intervention-sampling trajectories per intervened subgoal or iteration (``--samples``,
``samples_per_iteration``); the reference uses 128."""
MAX_ATTEMPTS = 10_000_000
"""Goal attempts (``attempts_per_iteration``, ``train_chunk_attempts``, ``goal_extra_attempts``)."""
MAX_EVAL_EPISODES = 100_000
"""Evaluation episodes (``eval_episodes``); 128 is the default."""
MAX_RANK_ROLLOUTS = 100_000
"""Monte-Carlo rollouts per ECE estimate (``ranking.rollouts``); 256 is the default."""
MAX_RANK_ENUMERATE = 16
"""Exhaustive subset search of the hybrid rule (``ranking.max_enumerate``, the rule's ``max_enumerate``):
2^16 subsets × rollouts is already minutes of numpy per choice."""
MAX_RANK_HORIZON = MAX_DELTA
"""Model steps of one ECE rollout (the rule's ``horizon``; the engine passes Δ)."""
MAX_RANK_BATCH_ELEMENTS = 10**9
"""Rollouts × nodes of one block of the ECE estimator (1 GB of booleans)."""
MAX_TORCH_THREADS = 256
MAX_HIDDEN_UNITS = 8192
"""Width of one hidden layer of a policy network."""
MAX_HIDDEN_LAYERS = 16
MAX_REPLAY_CAPACITY = 1_000_000
"""Transitions of one replay buffer (default 200,000). A checkpoint stores the filled part: at the
largest observation (227 features of a 32-object book, ≈ 1.9 KB a transition) a full buffer is
≈ 1.9 GB, so the checkpoint's arrays.npz stays within MAX_NPZ_DECOMPRESSED_BYTES for the level-0
buffer; the default settings write ≈ 130 MB a level."""
MAX_BATCH_SIZE = 65_536
MAX_PROBES = 10**12
"""``--budget``, ``--max-probes``: system probes of one run."""
MAX_SEED = 2**63 - 1
"""A seed (``--seed``, ``seed``, ``hidden_seed=``): numpy's SeedSequence takes any non-negative
integer, but the checkpoint and the tables store it as a 64-bit integer."""
MAX_SWEEP_RUNS = 100_000
"""Runs of one ``hrc sweep`` (worlds × rules × seeds); also bounds ``--seeds`` before its range
is expanded, so ``--seeds 0-99999999999`` is refused at once instead of filling memory."""
MAX_LEARNING_RATE = 1.0
"""``policy.lr``: Adam at a rate past 1 turns the networks' weights into inf/NaN within a few updates."""
MAX_REPLAY_RATIO = 1024.0
"""``policy.replay_ratio``: gradient samples per stored transition (default 8)."""
MAX_GRAD_CLIP = 1e6
"""``policy.grad_clip``: a norm clip past this clips nothing (the default is 10)."""

MACHINE_MEMORY_BYTES = 24 * GiB
"""Memory of the machine the bounds below are set for (the development and app server)."""
MAX_RUN_REPLAY_BYTES = 8 * GiB
"""Replay buffers of one run, as preallocated (a third of MACHINE_MEMORY_BYTES: room is left for
the discovery data, the networks and a second worker). Checked when the engine knows its world's
observation size, before any buffer is made (:func:`check_replay_memory`)."""
MAX_RUN_SUBGOALS = 2_000
"""Subgoals of a world HRC runs on (``hrc run``, ``hrc sweep``, the app's live runs). At the default
replay capacities a level-0 buffer costs 200,000 × (8 × obs + n + 24) bytes: about 3.6 GB for a
2,000-subgoal synthetic world (obs = n), within MAX_RUN_REPLAY_BYTES with one higher level; a
9,999-subgoal world would ask for 18 GB at level 0 alone. ``hrc graph`` and ``hrc cost`` build no
policies and keep MAX_GRAPH_NODES."""
MAX_UPLOAD_SUBGOALS = 500
"""Subgoals of a world or run uploaded to the app (the Explore sidebar's largest semi-ER world)."""

CONFIG_MAXIMA: dict[str, int] = {
    "num_envs": MAX_NUM_ENVS, "delta": MAX_DELTA, "samples_per_iteration": MAX_SAMPLES,
    "attempts_per_iteration": MAX_ATTEMPTS, "train_chunk_attempts": MAX_ATTEMPTS,
    "goal_extra_attempts": MAX_ATTEMPTS, "eval_episodes": MAX_EVAL_EPISODES,
    "torch_threads": MAX_TORCH_THREADS, "budget": MAX_PROBES,
    "n_replay": MAX_SAMPLES, "success_window": MAX_ATTEMPTS, "min_attempts": MAX_ATTEMPTS, "seed": MAX_SEED,
}
"""Upper bounds of the integer top-level fields of :class:`~hrc.engine.config.HRCConfig`."""
RANKING_MAXIMA: dict[str, int] = {"rollouts": MAX_RANK_ROLLOUTS, "max_enumerate": MAX_RANK_ENUMERATE, "blind_samplings": 1000}
"""Upper bounds of fields of :class:`~hrc.engine.config.RankingConfig` (``ranking.X``)."""
RECOVERY_MAXIMA: dict[str, int] = {
    "rounds": 1000, "goal_first_rounds": 1000, "max_stall_rounds": 1000, "empty_rounds": 1000,
    "empty_min_positives": MAX_SAMPLES, "empty_max_rounds": 1000, "empty_delta": MAX_EPISODE_STEPS,
    "step_limit_growths": 6,
}
"""Upper bounds of fields of :class:`~hrc.engine.config.RecoveryConfig` (``recovery.X``)."""
POLICY_MAXIMA: dict[str, int | float] = {
    "batch_size": MAX_BATCH_SIZE, "replay_capacity": MAX_REPLAY_CAPACITY,
    "replay_capacity_high": MAX_REPLAY_CAPACITY, "step_limit": MAX_EPISODE_STEPS,
    "step_limit_high": MAX_EPISODE_STEPS,
    "lr": MAX_LEARNING_RATE, "replay_ratio": MAX_REPLAY_RATIO, "grad_clip": MAX_GRAD_CLIP,
    "learning_starts": MAX_REPLAY_CAPACITY, "target_period": MAX_ATTEMPTS,
}
"""Upper bounds of fields of :class:`~hrc.policies.config.PolicyConfig` (``policy.X``)."""


def check_at_most(value: Any, limit: int | float, what: str) -> None:
    """Refuse ``value > limit`` with one line naming ``what`` and the bound."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value > limit:
        raise ValueError(f"{what} is {value:,}; the limit is {limit:,}")


def check_count(value: Any, what: str, limit: int, minimum: int = 1) -> int:
    """An integer in ``minimum..limit`` (bools refused), else one line naming ``what``."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{what} must be ≥ {minimum}, got {value:,}")
    if value > limit:
        raise ValueError(f"{what} is {value:,}; the limit is {limit:,}")
    return value


def check_replay_memory(n_subgoals: int, obs_dim: int, capacity: int, capacity_high: int) -> None:
    """Refuse a run whose level-0 and first higher-level replay buffers would pass the bounds.

    The sizes come from the world's declared shape (its subgoals and observation width) and the
    policy settings, before any buffer is allocated: one line naming the setting and the bound."""
    check_count(n_subgoals, "the world's number of subgoals", MAX_RUN_SUBGOALS)
    per_transition = 8 * int(obs_dim) + int(n_subgoals) + 24   # obs + next_obs (float32), items, goal/action/...
    need = per_transition * (int(capacity) + int(capacity_high))
    if need > MAX_RUN_REPLAY_BYTES:
        raise ValueError(f"the replay buffers of this run would take {need:,} bytes ({n_subgoals:,} subgoals, "
                         f"{obs_dim:,} observation features, policy.replay_capacity={capacity:,}, "
                         f"policy.replay_capacity_high={capacity_high:,}); the limit is {MAX_RUN_REPLAY_BYTES:,}")


# ----------------------------------------------------------------- file sizes
def check_size(size: int, limit: int, label: str, error: type[Exception] = ValueError) -> int:
    """Refuse ``size`` bytes over ``limit`` with one ``error`` naming ``label`` (the file or upload)."""
    if size > limit:
        raise error(f"{label} is too large ({size:,} bytes; the limit is {limit:,})")
    return size


def check_file_size(path: Any, limit: int, label: str, error: type[Exception] = ValueError) -> int:
    """The size of the file at ``path`` (from its metadata, before reading it), refused over ``limit``."""
    return check_size(os.stat(path).st_size, limit, label, error)


# ----------------------------------------------------------------- JSON
def json_depth(value: Any) -> int:
    """Nesting depth of parsed JSON (a scalar is 0), without recursion."""
    depth, stack = 0, [(value, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            v = list(v.values())
        if isinstance(v, list):
            depth = max(depth, d)
            stack.extend((x, d + 1) for x in v if isinstance(x, (list, dict)))
    return depth


def _refuse_constant(token: str) -> None:
    raise ValueError(f"{token} is not a number JSON allows")


def loads_json(text: str, label: str, error: type[Exception] = ValueError) -> Any:
    """Parse JSON text; any problem is one ``error`` naming ``label``.

    Refuses nesting deeper than :data:`MAX_JSON_DEPTH` (instead of a ``RecursionError``)
    and the non-standard constants ``NaN``/``Infinity`` (never a valid setting or size).
    """
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as e:
        raise error(f"{label} is not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    except RecursionError:
        raise error(f"{label} is nested more than {MAX_JSON_DEPTH} levels deep (the limit)") from None
    except ValueError as e:  # NaN / Infinity, or an integer with too many digits
        raise error(f"{label} is not valid JSON: {e}") from None
    if json_depth(data) > MAX_JSON_DEPTH:
        raise error(f"{label} is nested more than {MAX_JSON_DEPTH} levels deep (the limit)")
    return data


def is_finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# ----------------------------------------------------------------- npz
def check_npz(path: Any, label: str) -> None:
    """Refuse an ``.npz`` whose arrays would decompress past the bounds, before reading any.

    Reads only the zip directory and each member's ``.npy`` header: the declared sizes
    are what ``zipfile`` will ever return (it stops at ``file_size``), and a header must
    not describe more bytes than its member holds (numpy would allocate the header's
    shape first). Raises ValueError naming ``label``.
    """
    import numpy as np
    from numpy.lib import format as npformat

    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            if len(infos) > MAX_NPZ_MEMBERS:
                raise ValueError(f"{label} holds {len(infos):,} arrays; the limit is {MAX_NPZ_MEMBERS}")
            total = sum(i.file_size for i in infos)
            if total > MAX_NPZ_DECOMPRESSED_BYTES:
                raise ValueError(f"{label} decompresses to {total:,} bytes; the limit is "
                                 f"{MAX_NPZ_DECOMPRESSED_BYTES:,}")
            for info in infos:
                # numpy reads a member as an array when its bytes start with the .npy magic, whatever
                # its name (``X_t`` as well as ``X_t.npy``), so every member gets the header check.
                with zf.open(info) as f:
                    if f.read(len(npformat.MAGIC_PREFIX)) != npformat.MAGIC_PREFIX:
                        continue
                with zf.open(info) as f:
                    version = npformat.read_magic(f)
                    if version == (1, 0):
                        shape, _, dtype = npformat.read_array_header_1_0(f)
                    else:
                        shape, _, dtype = npformat.read_array_header_2_0(f)
                declared = math.prod(shape) * np.dtype(dtype).itemsize
                if declared > info.file_size:
                    raise ValueError(f"{label}: array {info.filename.removesuffix('.npy')!r} claims shape {shape} "
                                     f"({declared:,} bytes) but holds only {info.file_size:,} bytes")
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, NotImplementedError) as e:
        raise ValueError(f"{label} is not a valid .npz archive: {e}") from None
    except ValueError as e:
        if str(e).startswith(label):
            raise
        raise ValueError(f"{label} is not a valid .npz archive: {e}") from None


def check_zip_size(path: Any, label: str, limit: int) -> None:
    """Refuse a zip (e.g. a torch ``.pt`` file) whose members declare more than ``limit`` bytes in all."""
    try:
        with zipfile.ZipFile(path) as zf:
            total = sum(i.file_size for i in zf.infolist())
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError) as e:
        raise ValueError(f"{label} is not a valid archive: {e}") from None
    if total > limit:
        raise ValueError(f"{label} decompresses to {total:,} bytes; the limit is {limit:,}")
