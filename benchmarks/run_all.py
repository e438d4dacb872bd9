"""Run the benchmarks one after another (the machine has 2 cores: never two at once).

    .venv/bin/python benchmarks/run_all.py            # the quick version of each (minutes)
    .venv/bin/python benchmarks/run_all.py --full     # the full figures (hours: see each script)
    .venv/bin/python benchmarks/run_all.py --only cost,envs

Each script writes its own JSON under benchmarks/results/ and prints its figures; this runner
only orders them, records the load average before each, and reports which ones failed. The
long ones are resumable, so an interrupted ``--full`` run can simply be started again.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

# name -> (quick arguments, full arguments). Ordered from cheap to expensive.
BENCHMARKS: dict[str, tuple[list[str], list[str]]] = {
    "envs": ([], []),
    "rank_model": (["--repeats", "1"], []),
    "cost": (["--quick"], []),
    "discovery": (["--quick"], []),
    "targeting": (["--smoke"], []),
    "hidden": (["--report-only"], []),
    "app": (["--steps", "4", "--repeats", "1"], []),
    "engine": (["--report-only"], []),
    "baselines": (["--report-only"], []),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the full figures instead of the quick versions")
    ap.add_argument("--only", default=None, help="comma-separated subset of: " + ", ".join(BENCHMARKS))
    args = ap.parse_args(argv)
    names = list(BENCHMARKS)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in names if n not in BENCHMARKS]
        if unknown:
            ap.error(f"unknown benchmark(s) {', '.join(unknown)}; valid: {', '.join(BENCHMARKS)}")
    failed = []
    for i, name in enumerate(names, 1):
        script = HERE / f"bench_{name}.py"
        if not script.exists():
            print(f"[{i}/{len(names)}] {name}: no {script.name}, skipped", flush=True)
            continue
        extra = BENCHMARKS[name][1 if args.full else 0]
        load = os.getloadavg()[0]
        print(f"[{i}/{len(names)}] {name} {' '.join(extra)} (load average {load:.2f})", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, str(script), *extra], cwd=HERE.parent)
        print(f"[{i}/{len(names)}] {name}: exit {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
        if rc != 0:
            failed.append(name)
    if failed:
        print("failed: " + ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
