"""``hrc compare DIR... --out FILE.html``: success vs probes of recorded runs, and probes to success."""

from __future__ import annotations

import argparse

import pandas as pd

from hrc.engine.compare import X_AXES, write_comparison
from hrc.engine.runs import SUCCESS_THRESHOLD


def register(sub) -> None:
    p = sub.add_parser(
        "compare", help="plot success vs system probes of recorded runs (HTML) and tabulate probes to success",
        description="One curve per run; runs sharing a rule (config rule + discovery, or a baseline's algo) "
                    "are drawn as mean ± 1 s.d. over seeds. Prints the probes-to-success table and writes it "
                    "as CSV next to the HTML (or to --table).")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories (events.jsonl, curve.csv, summary.json)")
    p.add_argument("--out", required=True, metavar="FILE.html", help="HTML file to write")
    p.add_argument("--x", choices=tuple(X_AXES), default="probes",
                   help="x axis: all system probes (default) or training probes only")
    p.add_argument("--threshold", type=float, default=SUCCESS_THRESHOLD,
                   help=f"success ratio to report the first crossing of (default {SUCCESS_THRESHOLD})")
    p.add_argument("--table", metavar="FILE.csv", default=None, help="CSV table path (default: next to --out)")
    p.set_defaults(func=run_compare)


def run_compare(args: argparse.Namespace) -> int:
    per_run, per_group, table = write_comparison(args.dirs, args.out, x=args.x, threshold=args.threshold,
                                                 table=args.table)
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(per_run.drop(columns=["path"]).to_string(index=False))
        print()
        print(per_group.to_string(index=False))
    print(f"\nwrote {args.out} and {table}")
    return 0
