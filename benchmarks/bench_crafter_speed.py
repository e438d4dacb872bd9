"""Crafter stepping speed: the package's own ``crafter.Env`` against the project's render-free batched world.

    .venv/bin/python benchmarks/bench_crafter_speed.py            # about 2 minutes on 2 cores
    .venv/bin/python benchmarks/bench_crafter_speed.py --quick    # smaller counts (about 40 s)

Both sides play uniformly random actions (drawn from one seeded generator per side) on Crafter's
64 × 64 world with creatures, 250-step episodes (the ``crafter`` spec's default), one after another:

* ``raw``: ``crafter.Env(area=(64, 64), length=250)``, ``step`` as the package does it (it draws the
  64 × 64 picture every step) and ``reset`` (a new world) at every episode end;
* ``batched``: :class:`hrc.envs.crafter_world.CrafterWorld` with B worlds stepped together, no picture,
  episodes restarted from a pool of generated maps (``worlds=``), as the engine steps it;
* ``pool``: the batched world in a process pool of 2 workers, each with B/2 worlds (throughput of both
  cores together; the engine itself steps in one process).

Steps per second count steps only; resets and world generation are timed apart, and "with resets" is
the rate of whole 250-step episodes. A cProfile of the batched stepping says where its time goes.
Writes benchmarks/results/crafter_speed.json (with the provenance record: commit, command, cores, load).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

RESULTS = ROOT / "benchmarks" / "results"
SIZE = 64
MAX_STEPS = 250
SEED = 0
FULL = {"raw_steps": 2000, "batched_worlds": 16, "batched_rounds": 500, "pool_worlds": 8, "maps": 8,
        "profile_rounds": 150}
QUICK = {"raw_steps": 600, "batched_worlds": 8, "batched_rounds": 200, "pool_worlds": 4, "maps": 2,
         "profile_rounds": 60}


def raw(steps: int, seed: int) -> dict:
    import crafter

    env = crafter.Env(area=(SIZE, SIZE), length=MAX_STEPS, seed=seed)
    rng = np.random.default_rng(seed)
    t_reset = time.perf_counter()
    env.reset()
    reset_s, resets = time.perf_counter() - t_reset, 1
    step_s, done_count = 0.0, 0
    for _ in range(steps):
        a = int(rng.integers(env.action_space.n))
        t0 = time.perf_counter()
        _, _, done, _ = env.step(a)
        step_s += time.perf_counter() - t0
        if done:
            done_count += 1
            t0 = time.perf_counter()
            env.reset()
            reset_s += time.perf_counter() - t0
            resets += 1
    # the share of a step spent drawing the picture (the same step with the picture swapped for nothing)
    env2 = crafter.Env(area=(SIZE, SIZE), length=MAX_STEPS, seed=seed)
    env2.reset()
    blank = np.zeros((SIZE, SIZE, 3), np.uint8)
    draw = env2._obs
    env2._obs = lambda: blank
    no_picture_s = 0.0
    for _ in range(min(steps, 500)):
        a = int(rng.integers(env2.action_space.n))
        t0 = time.perf_counter()
        _, _, done, _ = env2.step(a)
        no_picture_s += time.perf_counter() - t0
        if done:
            env2._obs = draw
            env2.reset()
            env2._obs = lambda: blank
    no_picture = no_picture_s / min(steps, 500)
    per_step = step_s / steps
    return {"steps": steps, "episodes_ended": done_count, "steps_per_s": steps / step_s,
            "reset_s_mean": reset_s / resets, "resets": resets,
            "steps_per_s_with_resets": steps / (step_s + reset_s),
            "picture_share_of_step": max(0.0, 1.0 - no_picture / per_step)}


def batched(worlds: int, rounds: int, maps: int, seed: int, profile: bool = False) -> dict:
    from hrc.envs import make_batched

    t0 = time.perf_counter()
    w = make_batched(f"crafter:size={SIZE},max_steps={MAX_STEPS},worlds={maps}", worlds, seed=seed)
    for j in range(maps):   # generate every map of the pool up front, so the loop below times stepping
        from hrc.envs.crafter_world import generated_map
        generated_map(SIZE, w.map_seeds[j])
    w.reset()
    setup_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    prof = cProfile.Profile() if profile else None
    step_s = reset_s = 0.0
    resets = deaths = 0
    for _ in range(rounds):
        a = rng.integers(w.n_actions, size=worlds)
        t0 = time.perf_counter()
        if prof:
            prof.enable()
        _, _, t = w.step(a)
        if prof:
            prof.disable()
        step_s += time.perf_counter() - t0
        over = np.flatnonzero(t >= w.max_steps)
        if over.size:
            deaths += int(w.dead[over].sum())
            t0 = time.perf_counter()
            w.reset(idx=over)
            reset_s += time.perf_counter() - t0
            resets += over.size
    steps = worlds * rounds
    out = {"worlds": worlds, "rounds": rounds, "steps": steps, "maps": maps, "steps_per_s": steps / step_s,
           "setup_s_with_map_generation": setup_s, "resets": resets, "deaths": deaths,
           "reset_s_mean": reset_s / max(1, resets), "steps_per_s_with_resets": steps / (step_s + reset_s)}
    if prof:
        stats = pstats.Stats(prof)
        total = sum(v[2] for v in stats.stats.values())
        top = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:12]
        out["profile_top_tottime"] = [{"function": f"{Path(k[0]).name}:{k[1]}({k[2]})", "share": v[2] / total}
                                      for k, v in top]
    return out


def _pool_worker(args) -> tuple[int, float]:
    worlds, rounds, maps, seed = args
    r = batched(worlds, rounds, maps, seed)
    return r["steps"], r["steps"] / r["steps_per_s"]


def pool(worlds_each: int, rounds: int, maps: int, seed: int) -> dict:
    t0 = time.perf_counter()
    with ProcessPoolExecutor(2) as ex:
        parts = list(ex.map(_pool_worker, [(worlds_each, rounds, maps, seed + k) for k in range(2)]))
    wall = time.perf_counter() - t0
    steps = sum(p[0] for p in parts)
    return {"workers": 2, "worlds_per_worker": worlds_each, "steps": steps,
            "steps_per_s": sum(p[0] / p[1] for p in parts), "wall_s_with_map_generation": wall}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller counts")
    ap.add_argument("--no-pool", action="store_true", help="skip the 2-process pool")
    args = ap.parse_args(argv)
    from hrc import provenance

    record = provenance.start(argv)
    p = QUICK if args.quick else FULL
    t_all = time.perf_counter()
    print("raw crafter.Env ...", flush=True)
    r = raw(p["raw_steps"], SEED)
    print(f"  {r['steps_per_s']:.0f} steps/s, reset {r['reset_s_mean']:.2f} s, picture "
          f"{100 * r['picture_share_of_step']:.0f} % of a step", flush=True)
    print("batched CrafterWorld ...", flush=True)
    b = batched(p["batched_worlds"], p["batched_rounds"], p["maps"], SEED)
    print(f"  {b['steps_per_s']:.0f} steps/s ({b['steps_per_s'] / r['steps_per_s']:.1f}x raw), reset "
          f"{1000 * b['reset_s_mean']:.1f} ms", flush=True)
    prof = batched(p["batched_worlds"], p["profile_rounds"], p["maps"], SEED + 1, profile=True)
    out = {"setting": {"size": SIZE, "max_steps": MAX_STEPS, "creatures": "on", "actions": "uniform random",
                       "seeds": {"raw": SEED, "batched": SEED, "profile": SEED + 1, "pool": [SEED, SEED + 1]},
                       "quick": args.quick},
           "raw": r, "batched": b, "speedup_steps": b["steps_per_s"] / r["steps_per_s"],
           "speedup_with_resets": b["steps_per_s_with_resets"] / r["steps_per_s_with_resets"],
           "profile": {"rounds": p["profile_rounds"], "worlds": p["batched_worlds"],
                       "top_tottime": prof["profile_top_tottime"]}}
    if not args.no_pool:
        print("process pool of 2 ...", flush=True)
        out["pool"] = pl = pool(p["pool_worlds"], p["batched_rounds"], p["maps"], SEED)
        out["speedup_pool_steps"] = pl["steps_per_s"] / r["steps_per_s"]
        print(f"  {pl['steps_per_s']:.0f} steps/s over 2 processes ({out['speedup_pool_steps']:.1f}x raw)", flush=True)
    out["wall_seconds"] = time.perf_counter() - t_all
    out["provenance"] = provenance.finish(record)
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / "crafter_speed.json"
    path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(f"speed-up {out['speedup_steps']:.1f}x on steps, {out['speedup_with_resets']:.1f}x with resets; "
          f"wrote {path.relative_to(ROOT)} in {out['wall_seconds']:.0f} s")
    for row in prof["profile_top_tottime"][:6]:
        print(f"  {100 * row['share']:5.1f} %  {row['function']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
