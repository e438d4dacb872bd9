"""The episode memory's cost and benefit (RecoveryConfig.episode_memory): training probes to success 0.5
with the memory off, on from the start, and shown once the run's own failures ask for it, in worlds
with and without hidden EVs.

Each case is one ``hrc run`` folder; ``--from-runs NAME=DIR ...`` summarises folders already made
(``hrc run --env E --set recovery.episode_memory=MODE --out DIR``) without running anything, and records each
folder's configuration and code version, so a reader sees which code made each figure. Without
``--from-runs`` the default cases are run one at a time into ``--out``.

Usage:
  python benchmarks/bench_memory.py                                  # every default case (about an hour)
  python benchmarks/bench_memory.py --from-runs "iron off 0=runs/a" "iron on 0=runs/b"
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrc import provenance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
CASES = [(world, hidden, mode, seed)
         for world, hidden, seeds in (("minecraft:goal=iron", None, (0, 1)), ("minicraft", None, (0, 1, 2)),
                                      ("minicraft", "stone", (0,)), ("minicraft", "wood", (0,)))
         for mode in ("off", "on", "on-failure") for seed in seeds]
BUDGET = {"minecraft:goal=iron": 800_000, "minicraft": 400_000}


def case_name(world: str, hidden: str | None, mode: str, seed: int) -> str:
    return f"{world}{' hidden=' + hidden if hidden else ''} {mode} {seed}"


def run_case(out: Path, world: str, hidden: str | None, mode: str, seed: int) -> Path:
    folder = out / case_name(world, hidden, mode, seed).replace(" ", "_").replace(":", "_").replace("=", "_")
    if provenance.read_summary(folder):
        return folder
    cmd = [sys.executable, "-m", "hrc.cli", "run", "--env", world, "--rule", "hybrid", "--seed", str(seed),
           "--budget", str(BUDGET[world]),
           "--set", f"recovery.episode_memory={mode}", "--out", str(folder), "--quiet"]
    if hidden:
        cmd[4:4] = ["--hidden", hidden]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return folder


def row(name: str, folder: Path) -> dict:
    s = provenance.read_summary(folder) or {}
    cfg = s.get("config") or {}
    hidden = (cfg.get("env_options") or {}).get("hidden")
    memory = (cfg.get("recovery") or {}).get("episode_memory", cfg.get("episode_memory"))   # grouped, or flat
    return {"case": name, "env": cfg.get("env"), "hidden": hidden, "episode_memory": memory,
            "seed": cfg.get("seed"), "training_probes_to_success": s.get("training_probes_to_success"),
            "final_success": s.get("final_success"), "finish_reason": s.get("finish_reason"),
            "memory_shown": s.get("memory_shown"), "code_version": s.get("code_version"), "config": cfg,
            "folder": str(folder)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--from-runs", nargs="*", default=None, metavar="NAME=DIR")
    ap.add_argument("--out", default=str(RESULTS / "memory_runs"))
    ap.add_argument("--results", default=str(RESULTS / "episode_memory.json"))
    args = ap.parse_args()
    record = provenance.start()
    if args.from_runs is not None:
        folders = {k: Path(v) for k, v in (item.rsplit("=", 1) for item in args.from_runs)}
    else:
        out = Path(args.out)
        folders = {case_name(*c): run_case(out, *c) for c in CASES}
    rows = [row(name, folder) for name, folder in folders.items()]
    for r in rows:
        print(f"{r['case']:<40} {r['training_probes_to_success']}")
    data = {"rows": rows, "provenance": provenance.finish(record)}
    Path(args.results).write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.results}; {provenance.describe(data['provenance'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
