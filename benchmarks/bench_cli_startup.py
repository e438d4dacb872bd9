"""CLI start-up: wall and CPU seconds of ``hrc envs`` and of ``import hrc``.

``import hrc`` registers the Gymnasium ids; this measures that the command line stays fast
all the same. Each figure is the minimum over REPEATS fresh processes (the least disturbed on
a shared machine), as wall-clock seconds and as the child's user+system CPU seconds; the
load average is recorded. Pass other source trees to compare, e.g. a checkout of another
commit::

    git archive COMMIT | tar -x -C /tmp/base
    python benchmarks/bench_cli_startup.py /tmp/base .

Writes benchmarks/results/cli_startup.json (one entry per source tree, merged into what is
there, so runs can be resumed tree by tree) and prints it.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

REPEATS = int(os.environ.get("REPEATS", "9"))
RESULTS = Path(__file__).resolve().parent / "results" / "cli_startup.json"
COMMANDS = {"hrc envs": ["-m", "hrc.cli", "envs"], "import hrc": ["-c", "import hrc"]}


def measure(tree: Path, args: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    walls, cpus = [], []
    for _ in range(REPEATS):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], env=env, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
    return {"wall_min_s": round(min(walls), 3), "wall_median_s": round(sorted(walls)[len(walls) // 2], 3),
            "cpu_min_s": round(min(cpus), 3)}


def main(trees: list[str]) -> dict:
    from hrc import provenance
    record = provenance.start(trees)
    results = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    for t in trees or ["."]:
        tree = Path(t).resolve()
        entry = {name: measure(tree, args) for name, args in COMMANDS.items()}
        entry["load_average"] = os.getloadavg()
        entry["repeats"] = REPEATS
        results[str(tree)] = entry
        results["provenance"] = provenance.finish(record)
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(results, indent=1))
    print(json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
