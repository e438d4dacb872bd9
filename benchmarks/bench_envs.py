"""Environment speed (issue 2): random-action steps per second and reset cost.

Targets on the project's 2-core machine: one Minecraft2D Gymnasium env ≥ 50,000 steps/s;
the batched world with 1,024 worlds ≥ 1,000,000 env-steps/s. Actions are drawn before
timing so the figures measure the environment, not the random generator. Each figure is
the best of REPEATS runs (the least disturbed by other processes on the machine).

Writes benchmarks/results/envs.json and prints the figures.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from hrc.envs import make_batched, make_env

SINGLE_STEPS = 200_000
BATCH_WORLDS = 1024
BATCH_STEPS = 300
RESET_REPEATS = 200
REPEATS = 3
RESULTS = Path(__file__).resolve().parent / "results" / "envs.json"


def best(fn) -> float:
    return min(fn() for _ in range(REPEATS))


def single_env_seconds(env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    step, reset = env.step, env.reset
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = step(a)
        if term or trunc:
            reset()
    return time.perf_counter() - t0


def batched_seconds(world, actions: np.ndarray, auto_reset: bool) -> float:
    world.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, t = world.step(a)
        if auto_reset:
            done = np.flatnonzero(t >= world.max_steps)
            if done.size:
                world.reset(idx=done)
    return time.perf_counter() - t0


def main() -> dict:
    rng = np.random.default_rng(0)
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                                 "numpy": np.__version__, "platform": platform.platform()}}

    acts = [int(a) for a in rng.integers(0, 6, SINGLE_STEPS)]
    env = make_env("minecraft")
    s = best(lambda: single_env_seconds(env, acts))
    results["minecraft_gym_env_steps_per_s"] = SINGLE_STEPS / s
    s = best(lambda: single_env_seconds(env.unwrapped, acts))
    results["minecraft_unwrapped_env_steps_per_s"] = SINGLE_STEPS / s

    t0 = time.perf_counter()
    for k in range(RESET_REPEATS):
        env.reset(seed=k)
    results["minecraft_gym_env_reset_us"] = (time.perf_counter() - t0) / RESET_REPEATS * 1e6

    world = make_batched("minecraft", BATCH_WORLDS, seed=0)
    batch_acts = rng.integers(0, 6, (BATCH_STEPS, BATCH_WORLDS))
    s = best(lambda: batched_seconds(world, batch_acts, auto_reset=False))
    results["minecraft_batched_1024_env_steps_per_s"] = BATCH_STEPS * BATCH_WORLDS / s
    s = best(lambda: batched_seconds(world, batch_acts, auto_reset=True))
    results["minecraft_batched_1024_with_resets_env_steps_per_s"] = BATCH_STEPS * BATCH_WORLDS / s

    t0 = time.perf_counter()
    for _ in range(20):
        world.reset()
    full_reset = (time.perf_counter() - t0) / 20
    results["minecraft_batched_1024_full_reset_ms"] = full_reset * 1e3
    results["minecraft_batched_reset_us_per_world"] = full_reset / BATCH_WORLDS * 1e6

    for spec in ("tree:b=3,d=4", "semi-er:n=500,c=0.5"):
        w = make_batched(spec, BATCH_WORLDS, seed=0)
        a = rng.integers(0, w.n_actions, (BATCH_STEPS, BATCH_WORLDS))
        s = best(lambda: batched_seconds(w, a, auto_reset=False))
        results[f"synthetic_{spec}_batched_1024_env_steps_per_s"] = BATCH_STEPS * BATCH_WORLDS / s

    sacts = [int(a) for a in rng.integers(0, 40, SINGLE_STEPS // 4)]
    senv = make_env("tree:b=3,d=4")
    s = best(lambda: single_env_seconds(senv, sacts))
    results["synthetic_tree_gym_env_steps_per_s"] = len(sacts) / s

    results["targets"] = {"minecraft_gym_env_steps_per_s": 50_000,
                          "minecraft_batched_1024_env_steps_per_s": 1_000_000}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1), encoding="utf-8")
    for key, val in results.items():
        if isinstance(val, float):
            print(f"{key:<58} {val:>14,.1f}")
    print(f"wrote {RESULTS}")
    return results


if __name__ == "__main__":
    main()
