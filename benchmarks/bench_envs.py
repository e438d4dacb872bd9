"""Environment speed: random-action steps per second and reset cost.

Targets on the project's 2-core machine: one Minecraft2D Gymnasium env ≥ 50,000 steps/s;
the batched world with 1,024 worlds ≥ 1,000,000 env-steps/s. Actions are drawn before
timing so the figures measure the environment, not the random generator. Each figure is
the best of REPEATS runs (the least disturbed by other processes on the machine); every
repeat is kept beside it (``*_repeats``: [per wall second, per CPU second] of each repeat). Because
the machine is shared, every rate is given twice: per wall-clock second and per second of
this process's CPU time (``*_cpu``), and the load average is recorded.

Writes benchmarks/results/envs.json and prints the figures.
"""

from __future__ import annotations

import json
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


class Clock:
    """Wall-clock and process-CPU seconds of a block."""

    def __enter__(self):
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.wall0
        self.cpu = time.process_time() - self.cpu0


def best(fn) -> tuple[float, float, list[list[float]]]:
    """The least wall and CPU seconds over REPEATS runs of ``fn``, and every run's [wall, cpu]."""
    runs = [list(fn()) for _ in range(REPEATS)]
    return min(r[0] for r in runs), min(r[1] for r in runs), runs


def record(results: dict, key: str, work: float, seconds: tuple) -> None:
    results[key] = work / seconds[0]
    results[key + "_cpu"] = work / seconds[1]
    if len(seconds) > 2:   # every repeat, as rates, so the spread can be checked
        results[key + "_repeats"] = [[work / w, work / c] for w, c in seconds[2]]


def single_env_seconds(env, actions: np.ndarray) -> tuple[float, float]:
    env.reset(seed=0)
    step, reset = env.step, env.reset
    with Clock() as c:
        for a in actions:
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                reset()
    return c.wall, c.cpu


def batched_seconds(world, actions: np.ndarray, auto_reset: bool) -> tuple[float, float]:
    world.reset(seed=0)
    with Clock() as c:
        for a in actions:
            _, _, t = world.step(a)
            if auto_reset:
                done = np.flatnonzero(t >= world.max_steps)
                if done.size:
                    world.reset(idx=done)
    return c.wall, c.cpu


def main() -> dict:
    from hrc import provenance
    record = provenance.start()
    rng = np.random.default_rng(0)
    results: dict = {"provenance": record}

    acts = [int(a) for a in rng.integers(0, 6, SINGLE_STEPS)]
    env = make_env("minecraft")
    record(results, "minecraft_gym_env_steps_per_s", SINGLE_STEPS, best(lambda: single_env_seconds(env, acts)))
    record(results, "minecraft_unwrapped_env_steps_per_s", SINGLE_STEPS,
           best(lambda: single_env_seconds(env.unwrapped, acts)))

    def resets():
        with Clock() as c:
            for k in range(RESET_REPEATS):
                env.reset(seed=k)
        return c.wall, c.cpu
    wall, cpu, _ = best(resets)
    results["minecraft_gym_env_reset_us"] = wall / RESET_REPEATS * 1e6
    results["minecraft_gym_env_reset_us_cpu"] = cpu / RESET_REPEATS * 1e6

    world = make_batched("minecraft", BATCH_WORLDS, seed=0)
    batch_acts = rng.integers(0, 6, (BATCH_STEPS, BATCH_WORLDS))
    work = BATCH_STEPS * BATCH_WORLDS
    record(results, "minecraft_batched_1024_env_steps_per_s", work,
           best(lambda: batched_seconds(world, batch_acts, auto_reset=False)))
    record(results, "minecraft_batched_1024_with_resets_env_steps_per_s", work,
           best(lambda: batched_seconds(world, batch_acts, auto_reset=True)))

    def full_resets():
        with Clock() as c:
            for _ in range(20):
                world.reset()
        return c.wall / 20, c.cpu / 20
    wall, cpu, _ = best(full_resets)
    results["minecraft_batched_1024_full_reset_ms"] = wall * 1e3
    results["minecraft_batched_1024_full_reset_ms_cpu"] = cpu * 1e3
    results["minecraft_batched_reset_us_per_world"] = wall / BATCH_WORLDS * 1e6

    for spec in ("tree:b=3,d=4", "semi-er:n=500,c=0.5"):
        w = make_batched(spec, BATCH_WORLDS, seed=0)
        a = rng.integers(0, w.n_actions, (BATCH_STEPS, BATCH_WORLDS))
        record(results, f"synthetic_{spec}_batched_1024_env_steps_per_s", work,
               best(lambda: batched_seconds(w, a, auto_reset=False)))

    sacts = [int(a) for a in rng.integers(0, 40, SINGLE_STEPS // 4)]
    senv = make_env("tree:b=3,d=4")
    record(results, "synthetic_tree_gym_env_steps_per_s", len(sacts), best(lambda: single_env_seconds(senv, sacts)))
    results["provenance"] = provenance.finish(record)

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
