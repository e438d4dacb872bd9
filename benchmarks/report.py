"""Write the generated parts of the documentation: tables from benchmarks/results/*.json, the
bounds of hrc/limits.py and the CLI's help texts (no hand-typed numbers).

    python benchmarks/report.py            # rewrite every generated block in README.md and docs/
    python benchmarks/report.py --check    # exit 1, naming the blocks, when a file is stale
    python benchmarks/report.py --print targeting_suite   # one block's markdown to stdout

The files are README.md, docs/benchmarks.md, docs/limits.md, docs/cli.md and docs/crafter.md
(:data:`DOCS`); the Crafter page's renderers are in report_crafter.py.

A generated block sits between two marker comments in a markdown file::

    <!-- BEGIN generated:targeting_suite -->
    ...table written by this script...
    <!-- END generated:targeting_suite -->

The text between the markers is replaced by :data:`BLOCKS`' renderer of the named block,
reading only the JSON named there (or, for a block with no JSON, the source it documents); text outside the markers (the prose around a table) is
never touched. A block is indented like its BEGIN marker (a table inside a list item stays
in it). A marker naming an unknown block, or a BEGIN without its END, is an error.
Numbers are rounded here, in one place: probes as integers with thousands separators or in
millions to two decimals, ratios and fractions to two decimals.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parent))   # the renderers' modules beside this file
from report_crafter import CRAFTER_BLOCKS  # noqa: E402
from report_format import bold as _bold, ci as _ci, command as _command, f1 as _f1, f2 as _f2  # noqa: E402
from report_format import int_ as _int, m as _m, seed_text as _seed_text, world_name as _world_name  # noqa: E402
from report_loop import (app_table, pregoal_headline, pregoal_slices, pregoal_table,  # noqa: E402
                         pregoal_verdict)

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DOCS = (ROOT / "README.md", ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "limits.md", ROOT / "docs" / "cli.md",
        ROOT / "docs" / "crafter.md")
MARKER = re.compile(r"<!-- (BEGIN|END) generated:([A-Za-z0-9_.-]+) -->")


# ----------------------------------------------------------------------------- formatting
# ----------------------------------------------------------------------------- renderers
def targeting_table(data: dict) -> str:
    """Per world of a bench_targeting.py JSON: mean training probes to success 0.5 per rule
    (unfinished seeds at the budget), hybrid / random with its paired 95 % bootstrap interval,
    hybrid's non-zero-ECE share (all choices / once the goal was in D, with that count), the
    share of choices with a single candidate (pooled over every rule's runs, as the JSON's
    world-level figure), and interventions off the goal's ancestry per rule."""
    rules = [r for r in ("hybrid", "ece", "shortest-path", "oracle-hybrid", "random")
             if any(r in w["rules"] for w in data["per_world"].values())]
    head = (["world"] + rules + ["hybrid / random (95 % CI)",
                                 "hybrid's choices with a non-zero-ECE candidate: all / once the goal was in D",
                                 "single-candidate choices (all rules)", "off the ancestry: " + " / ".join(rules)])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for spec, w in data["per_world"].items():
        cells = [_world_name(spec)]
        for r in rules:
            x = w["rules"].get(r)
            cells.append("—" if x is None else _int(x["mean_counting_unfinished_at_budget"])
                         + (f" ({len(x['unfinished_seeds'])} unfinished)" if x["unfinished_seeds"] else ""))
        ratio = w.get("hybrid_over_random")
        if ratio is None:
            cells.append("—")
        else:
            ci = ratio["ci95"]
            below = bool(ci) and ci[1] < 1
            cells.append(_bold(f"{ratio['ratio']:.2f}{_ci(ci)}", below)
                         + (", censored" if ratio.get("censored") else "") + f", {ratio['pairs']} pairs")
        h = w["rules"].get("hybrid", {})
        cells.append(f"{_f2(h.get('nonzero_ece_fraction'))} / {_f2(h.get('nonzero_ece_fraction_goal_seen'))}"
                     f" ({h.get('goal_seen_choices', 0)})" if h else "—")
        cells.append(_f2(w.get("single_candidate_fraction")))
        cells.append(" / ".join(str(w["rules"][r]["off_ancestry_interventions"]) if r in w["rules"] else "—"
                                for r in rules))
        lines.append("| " + " | ".join(cells) + " |")
    seeds = data.get("seeds", [])
    runs, unfinished = data.get("runs"), data.get("unfinished_runs")
    lines.append("")
    lines.append(f"Seeds {_seed_text(seeds)}, budget {data.get('budget', 0):,} probes; {runs} runs, "
                 f"{unfinished} that never reached success 0.5 (counted at the budget). "
                 f"Command: `{_command(data)}`.")
    return "\n".join(lines)


def hidden_table(goal: str, name: str) -> Callable[[dict], str]:
    """One goal of a bench_hidden.py JSON: per hidden fraction, runs reaching 0.5 within the
    reach limit, the mean (95 % t-interval) over those that did, SHD marginalised / full."""
    def render(data: dict) -> str:
        combos = data["goals"][goal]
        lines = ["| hidden | runs reaching 0.5 within 2 M | mean (95 % t-interval) over those "
                 "| SHD, marginalised / full truth |", "|---|---|---|---|"]
        for combo, fractions in combos.items():
            for key, c in sorted(fractions.items(), key=lambda kv: float(kv[0])):
                runs = c["runs"]
                hidden = max((len(r["hidden"]) for r in runs), default=0)
                label = f"{float(key) * 100:g} %" + (f" ({hidden} hidden)" if hidden else "")
                reached = sum(1 for r in runs if r["finished"] and r["probes_to_0.5"] is not None
                              and r["probes_to_0.5"] <= data["reach_within"])
                pi = c["probes_to_0.5"]
                mean = f"**{_m(pi['mean'])}**{_ci(pi['ci95'], _m)}" if pi["mean"] is not None else "—"
                shd = f"{_f1(c['shd_marginalised']['mean'])} / {_f1(c['shd_true']['mean'])}"
                lines.append(f"| {label} | {_bold(f'{reached} / {len(runs)}', reached < len(runs))} | {mean} | {shd} |")
        lines.append("")
        lines.append(f"{name}, goal {goal}; command: `{_command(data)}`.")
        return "\n".join(lines)
    return render


def hidden_reach_summary(data: dict) -> str:
    """One sentence: how many hidden-EV runs (fraction > 0) reached 0.5, and how many with nothing hidden."""
    hidden_total = hidden_reached = clean_total = clean_reached = 0
    for combos in data["goals"].values():
        for fractions in combos.values():
            for key, c in fractions.items():
                for r in c["runs"]:
                    ok = r["finished"] and r["probes_to_0.5"] is not None and r["probes_to_0.5"] <= data["reach_within"]
                    if float(key) > 0:
                        hidden_total, hidden_reached = hidden_total + 1, hidden_reached + ok
                    else:
                        clean_total, clean_reached = clean_total + 1, clean_reached + ok
    return (f"{hidden_reached} of the {hidden_total} runs with EVs hidden and {clean_reached} of the "
            f"{clean_total} with nothing hidden reach success 0.5 within {data['reach_within']:,} probes "
            f"(`{Path(data.get('_path', '')).name}`).")


ENGINE_COMBOS = (("hybrid+ssd", "hybrid + SSD (HRC_h)", "HRC_h"),
                 ("oracle-hybrid+ssd", "oracle-hybrid (true graph)", "HRC true graph"),
                 ("random+ssd", "random + SSD (HRC_b)", "HRC_b"),
                 ("random+sdi", "random + SDI (CDHRL)", "CDHRL"))
"""bench_engine.py's combinations in table order: (key, row label, key of ``published_iron``)."""


def engine_table(data: dict) -> str:
    """bench_engine.py's JSON, goal iron: per rule + discovery, the seeds that reached success 0.5,
    the mean training probes to it (and by the published code's count), the publication's figure read
    off its curves, and the mean final success."""
    published = data.get("published_iron", {})
    lines = ["| rule + discovery | seeds that reached 0.5 | mean training probes to success 0.5 "
             "| by the published code's count | published | mean final success |",
             "|---|---|---|---|---|---|"]
    combos = data["goals"]["iron"]
    seeds = set()
    for key, label, pub in ENGINE_COMBOS:
        c = combos.get(key)
        if c is None:
            continue
        seeds |= {r["seed"] for r in c["runs"]}
        lines.append(f"| {label} | {c['reached_0.5']}/{len(c['runs'])} | **{_m(c['mean_probes_to_0.5'])}** "
                     f"| {_m(c['mean_reference_probes_to_0.5'])} | ≈ {_m(published.get(pub))} "
                     f"| {_f2(c['mean_final_success'])} |")
    lines.append("")
    lines.append(f"2D-Minecraft, goal iron, full layout, seeds {_seed_text(sorted(seeds))} "
                 f"(`benchmarks/results/engine.json`, made by `python benchmarks/bench_engine.py`).")
    return "\n".join(lines)


def engine_per_seed(data: dict) -> str:
    """bench_engine.py's JSON, goal iron: each seed's training probes to success 0.5, the final success
    range and the wall time per run (wall times depend on the load the JSON records)."""
    lines = ["| rule + discovery | probes to success 0.5 per seed | final success | wall per run |",
             "|---|---|---|---|"]
    combos = data["goals"]["iron"]
    for key, label, _ in ENGINE_COMBOS:
        c = combos.get(key)
        if c is None:
            continue
        runs = sorted(c["runs"], key=lambda r: r["seed"])
        per = ", ".join("—" if r["probes_to_0.5"] is None else f"{r['probes_to_0.5'] / 1e6:.3f}" for r in runs)
        fs = [r["final_success"] for r in runs if r.get("final_success") is not None]
        wall = [r["wall_seconds"] / 60 for r in runs if r.get("wall_seconds") is not None]
        lines.append(f"| {label} | {per} M | {_f2(min(fs))}–{_f2(max(fs))} | "
                     f"{min(wall):.1f}–{max(wall):.1f} min |" if fs and wall else f"| {label} | {per} M | — | — |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- blocks without JSON
def _size(v) -> str:
    """A bound as the docs write it: bytes in MiB/GiB, large powers of ten as 10^k, else with separators."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return f"`{v!r}`"
    if isinstance(v, float):
        return f"{v:g}"
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20)):
        if v >= size and v % size == 0:
            return f"{v // size:,} {unit}"
    if v >= 10**9 and str(v).rstrip("0") == "1":
        return f"10^{len(str(v)) - 1}"
    if v > 10**15:
        return f"2^{v.bit_length()}" + (" − 1" if (v + 1) & v == 0 else "")
    return f"{v:,}"


def limits_table(_data=None) -> str:
    """Every bound of hrc/limits.py in source order, grouped by its section comment: name, value and
    the constant's own docstring; then the per-field maxima of HRCConfig and its groups."""
    import ast

    sys.path.insert(0, str(ROOT))
    import hrc.limits as limits

    source = (ROOT / "hrc" / "limits.py").read_text(encoding="utf-8")
    tree = ast.parse(source)
    sections = {}
    for lineno, line in enumerate(source.splitlines(), 1):
        m = re.match(r"# -+ (.+)", line)
        if m:
            sections[lineno] = m.group(1).strip()
    out, current = [], None
    body = tree.body
    for k, node in enumerate(body):
        if not (isinstance(node, (ast.Assign, ast.AnnAssign))):
            continue
        target = node.targets[0] if isinstance(node, ast.Assign) else node.target
        if not isinstance(target, ast.Name) or not target.id.isupper() or target.id in ("MiB", "GiB"):
            continue
        name = target.id
        value = getattr(limits, name)
        if isinstance(value, dict):
            continue
        section = next((sections[n] for n in sorted(sections, reverse=True) if n < node.lineno), "other")
        if section != current:
            out += ["", f"### {section[0].upper() + section[1:]}", "", "| bound | value | what it bounds, and why |",
                    "|---|---|---|"]
            current = section
        doc = ""
        nxt = body[k + 1] if k + 1 < len(body) else None
        if isinstance(nxt, ast.Expr) and isinstance(getattr(nxt, "value", None), ast.Constant) \
                and isinstance(nxt.value.value, str):
            doc = " ".join(nxt.value.value.split())
        doc = re.sub(r"``(.+?)``", r"`\1`", doc).replace("|", "\\|")
        out.append(f"| `{name}` | {_size(value)} | {doc} |")
    for name, owner in (("CONFIG_MAXIMA", "HRCConfig"), ("RANKING_MAXIMA", "RankingConfig (`ranking.X`)"),
                        ("RECOVERY_MAXIMA", "RecoveryConfig (`recovery.X`)"),
                        ("POLICY_MAXIMA", "PolicyConfig (`policy.X`)")):
        out += ["", f"### `{name}`: the largest value of each {owner} field", "", "| field | at most |", "|---|---|"]
        for field, bound in getattr(limits, name).items():
            out.append(f"| `{field}` | {_size(bound)} |")
    return "\n".join(out).strip("\n")


def cli_help(_data=None) -> str:
    """``hrc --help`` and every subcommand's ``--help``, at a fixed width of 100 columns."""
    import argparse
    import os

    sys.path.insert(0, str(ROOT))
    from hrc.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        parser = build_parser()
        subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parts = ["### `hrc`", "", "```text", parser.format_help().rstrip(), "```"]
        for name, sub in subs.choices.items():
            parts += ["", f"### `hrc {name}`", "", "```text", sub.format_help().rstrip(), "```"]
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(parts)


def memory_table(data: dict) -> str:
    """benchmarks/bench_memory.py: training probes to success 0.5 per world and episode-memory mode."""
    rows = ["| case (world, mode, seed) | training probes to success 0.5 | final success | code version |",
            "|---|---|---|---|"]
    for r in data["rows"]:
        rows.append(f"| {r['case']} | {_int(r['training_probes_to_success'])} | {_f2(r['final_success'])} | "
                    f"{r['code_version']} |")
    return "\n".join(rows)


BLOCKS: dict[str, tuple[str | None, Callable[[dict], str]]] = {
    "engine_iron": ("engine.json", engine_table),
    "engine_iron_per_seed": ("engine.json", engine_per_seed),
    "targeting_suite": ("targeting_suite.json", targeting_table),
    "targeting_synthetic": ("targeting.json", targeting_table),
    "targeting_minecraft_iron": ("targeting_minecraft_iron.json", targeting_table),
    "targeting_minecraft_fresh": ("targeting_minecraft_fresh.json", targeting_table),
    "hidden_iron": ("hidden.json", hidden_table("iron", "The sensitivity study")),
    "hidden_diamond": ("hidden.json", hidden_table("diamond", "The sensitivity study")),
    "hidden_horizon_iron": ("hidden_horizon.json", hidden_table("iron", "With longer horizons for stuck candidates")),
    "hidden_horizon_diamond": ("hidden_horizon.json",
                               hidden_table("diamond", "With longer horizons for stuck candidates")),
    "hidden_horizon_reach": ("hidden_horizon.json", hidden_reach_summary),
    "pregoal_dev": ("pregoal_dev.json", pregoal_table),
    "pregoal_eval": ("pregoal_eval.json", pregoal_table),
    "pregoal_eval_slices": ("pregoal_eval.json", pregoal_slices),
    "pregoal_eval_verdict": ("pregoal_eval.json", pregoal_verdict),
    "pregoal_eval_headline": ("pregoal_eval.json", pregoal_headline),
    "pregoal_eval_default": ("pregoal_eval_default.json", pregoal_table),
    "pregoal_eval_default_slices": ("pregoal_eval_default.json", pregoal_slices),
    "pregoal_eval_default_verdict": ("pregoal_eval_default.json", pregoal_verdict),
    "pregoal_eval_default_headline": ("pregoal_eval_default.json", pregoal_headline),
    "pregoal_dev_blind": ("pregoal_dev_blind.json", pregoal_table),
    "pregoal_dev_blind_verdict": ("pregoal_dev_blind.json", pregoal_verdict),
    "pregoal_eval_blind": ("pregoal_eval_blind.json", pregoal_table),
    "pregoal_eval_blind_slices": ("pregoal_eval_blind.json", pregoal_slices),
    "pregoal_eval_blind_verdict": ("pregoal_eval_blind.json", pregoal_verdict),
    "pregoal_eval_blind_headline": ("pregoal_eval_blind.json", pregoal_headline),
    "pregoal_eval_final": ("pregoal_eval_final.json", pregoal_table),
    "pregoal_eval_final_slices": ("pregoal_eval_final.json", pregoal_slices),
    "pregoal_eval_final_verdict": ("pregoal_eval_final.json", pregoal_verdict),
    "pregoal_eval_final_headline": ("pregoal_eval_final.json", pregoal_headline),
    "episode_memory": ("episode_memory.json", memory_table),
    "app": ("app.json", app_table),
    "limits": (None, limits_table),
    "cli": (None, cli_help),
    **CRAFTER_BLOCKS,
}
"""Block name → (results JSON under benchmarks/results, or None for a block read from the source; renderer)."""


# ----------------------------------------------------------------------------- the document
def render_block(name: str, results: Path = RESULTS, blocks: dict = BLOCKS) -> str:
    if name not in blocks:
        raise ValueError(f"unknown generated block {name!r}; known: {', '.join(sorted(blocks))}")
    file, renderer = blocks[name]
    if file is None:
        return renderer(None).rstrip("\n")
    path = results / file
    data = json.loads(path.read_text(encoding="utf-8"))
    data["_path"] = str(path)
    return renderer(data).rstrip("\n")


def regenerate(text: str, results: Path = RESULTS, blocks: dict = BLOCKS) -> tuple[str, list[str]]:
    """``text`` with every generated block rewritten, and the names of the blocks that changed."""
    out, changed, pos = [], [], 0
    matches = list(MARKER.finditer(text))
    i = 0
    while i < len(matches):
        m = matches[i]
        if m.group(1) != "BEGIN":
            raise ValueError(f"END generated:{m.group(2)} without its BEGIN")
        name = m.group(2)
        if i + 1 >= len(matches) or matches[i + 1].group(1) != "END" or matches[i + 1].group(2) != name:
            raise ValueError(f"BEGIN generated:{name} without its END right after it")
        end = matches[i + 1]
        # a block inside a list item is indented like its BEGIN marker, so it stays in the item
        line_start = text.rfind("\n", 0, m.start()) + 1
        indent = text[line_start:m.start()] if not text[line_start:m.start()].strip() else ""
        body = "\n".join(indent + line if line else line for line in render_block(name, results, blocks).split("\n"))
        new_body = "\n" + body + "\n" + indent
        old_body = text[m.end():end.start()]
        if old_body != new_body:
            changed.append(name)
        out += [text[pos:m.end()], new_body]
        pos = end.start()
        i += 2
    out.append(text[pos:])
    return "".join(out), changed


def _shown(f: Path) -> str:
    """A file as the messages name it: relative to the repository where it lies inside it."""
    try:
        return str(f.resolve().relative_to(ROOT))
    except ValueError:
        return f.name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when a generated block is stale")
    ap.add_argument("--print", metavar="BLOCK", help="print one block's markdown and exit")
    ap.add_argument("--results", default=str(RESULTS), help="folder of the results JSON (default benchmarks/results)")
    ap.add_argument("files", nargs="*", help="markdown files (default: README.md and docs/)")
    a = ap.parse_args(argv)
    results = Path(a.results)
    if a.print:
        print(render_block(a.print, results))
        return 0
    stale = []
    for f in [Path(x) for x in a.files] or list(DOCS):
        text = f.read_text(encoding="utf-8")
        new, changed = regenerate(text, results)
        if changed and a.check:
            stale += [f"{_shown(f)}: {name}" for name in changed]
        elif changed:
            f.write_text(new, encoding="utf-8")
            print(f"{_shown(f)}: rewrote {', '.join(changed)}")
    if stale:
        print("stale generated figures (run python benchmarks/report.py): " + "; ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
