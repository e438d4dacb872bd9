"""``hrc sweep``: worlds × rules × seeds of HRC runs, resumable, on a process pool or Ray."""

from __future__ import annotations

import argparse

from hrc.cli_lists import name_list, seed_list
from hrc.sweep.runner import DEFAULT_BUDGET, DEFAULT_DISCOVERY, SweepSpec, run_sweep


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="run worlds × rules × seeds into run directories and one table (resumable)",
        description="Run HRC on every (world, rule, seed) into DIR/runs/<world>/<rule>/seed<k>/ "
                    "(the files hrc run writes) and write DIR/table.csv and DIR/table.json. "
                    "Rerun the same command to resume: finished runs are skipped, unfinished "
                    "ones continue from their checkpoint; a run folder made by another code "
                    "version of hrc is refused unless --rerun-stale is given.")
    p.add_argument("--world", action="append", default=[], metavar="SPEC",
                   help="a world spec as for hrc run --env (repeat for several), e.g. "
                        "'minecraft:goal=iron,layout=reference', 'tree:b=3,d=4', 'recipes:book.json'")
    p.add_argument("--worlds", default=None, metavar="SPEC;SPEC",
                   help="several world specs separated by ';' (specs contain commas)")
    p.add_argument("--rules", type=name_list, default=("hybrid", "random"),
                   help="comma list of ranking rules (default hybrid,random)")
    p.add_argument("--seeds", type=seed_list, default=tuple(range(8)), help="e.g. 0-7 (default) or 0,2,5")
    p.add_argument("--discovery", default=DEFAULT_DISCOVERY, help="ssd (default), ssd-l0, sdi or oracle")
    p.add_argument("--budget", type=int, default=DEFAULT_BUDGET, help="system probes per run (default 2,000,000)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="an HRCConfig field for every run, as in hrc run (ranking.X, recovery.X, policy.X for a "
                        "group's settings)")
    p.add_argument("--out", required=True, help="sweep folder (created; reused to resume)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1); with --ray: CPUs of a local instance")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run on Ray: 'auto' (a running cluster, else a local instance), 'local', or a "
                        "cluster address (needs pip install 'hrc[ray]')")
    p.add_argument("--rerun-stale", action="store_true",
                   help="run again, from scratch, every run folder made by another code version of hrc "
                        "(without it such a folder is refused: see hrc.sweep.runner's reuse rule)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_handle)


def _handle(args: argparse.Namespace) -> int:
    worlds = list(args.world) + [w.strip() for w in (args.worlds or "").split(";") if w.strip()]
    if args.workers < 1:
        raise ValueError(f"--workers must be ≥ 1, got {args.workers}")
    spec = SweepSpec(worlds=tuple(worlds), rules=args.rules, seeds=args.seeds,
                     discovery=args.discovery, budget=args.budget, settings=tuple(args.set))
    bar = None
    if not args.quiet:
        from tqdm import tqdm
        bar = tqdm(total=0, unit="run", desc="hrc sweep")

    def progress(done: int, total: int) -> None:
        if bar is None:
            return
        if bar.total != total:
            bar.reset(total=total)
        bar.n = done
        bar.refresh()

    try:
        table = run_sweep(spec, args.out, workers=args.workers, ray=args.ray, progress=progress,
                          stale="rerun" if args.rerun_stale else "refuse")
    finally:
        if bar is not None:
            bar.close()
    print(f"{len(table)} runs in {args.out}/table.csv (and table.json)")
    for (world, rule), part in table.groupby(["world", "rule"], sort=False):
        hit = part["probes_to_success"].dropna()
        mean = f"{hit.mean():,.0f}" if len(hit) else "-"
        print(f"  {world:40s} {rule:16s} reached {int(part['reached'].sum())}/{len(part)}  "
              f"mean training probes to 0.5 (reached) {mean}")
    return 0
