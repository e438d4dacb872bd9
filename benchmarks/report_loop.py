"""The renderers of the blind-phase benchmark (bench_pregoal.py) and the app's speed figures
(bench_app.py); benchmarks/report.py registers them in its BLOCKS."""

from __future__ import annotations

from report_format import ci as _ci, command as _command, f2 as _f2, int_ as _int, seed_text as _seed_text


def pregoal_table(data: dict) -> str:
    """benchmarks/bench_pregoal.py: one row per loop variant on one family of generated worlds."""
    rows = ["| variant | settings | hybrid / random, geometric mean (95 % CI) | hybrid / base's hybrid (95 % CI) "
            "| random → oracle gap closed (pairs where targeting matters) | off-ancestry, hybrid / random there "
            "| mean probes: hybrid, random, oracle-hybrid | hybrid's blind share of probes / of choices |",
            "|---|---|---|---|---|---|---|---|"]
    versus = data.get("versus", {})
    for name, v in data["variants"].items():
        geo, gap, blind = v["hybrid_over_random"], v["gap_closed"], v["blind_phase"]
        mean = (lambda r: _int(round(blind[r]["mean_probes_to_success"])) if r in blind else "—")
        hb = blind.get("hybrid", {})
        share = (lambda x: _f2(x) if x is not None else "—")
        settings = ", ".join(v.get("settings") or []) or v.get("label") or "defaults"
        vs = versus.get(f"{name} hybrid / base hybrid")
        vs_text = f"{_f2(vs['geometric_mean'])}{_ci(vs['ci95'])}, {vs['pairs']} pairs" if vs else "—"
        rows.append(f"| {name} | {settings} | {_f2(geo['geometric_mean'])}{_ci(geo['ci95'])}, "
                    f"{geo['pairs']} pairs | {vs_text} | {share(gap['share'])} ({gap['pairs']}) | "
                    f"{share(gap['off_ancestry_hybrid_over_random'])} | {mean('hybrid')}, {mean('random')}, "
                    f"{mean('oracle-hybrid')} | {share(hb.get('probes_share_before_goal_seen'))} / "
                    f"{share(hb.get('choices_share_before_goal_seen'))} |")
    worlds = sorted({p["world"] for v in data["variants"].values() for p in v["per_pair"]},
                    key=lambda w: int(w.rsplit("=", 1)[-1]) if w.rsplit("=", 1)[-1].isdigit() else 0)
    rows.append("")
    rows.append(f"Family {data['family']} ({len(worlds)} worlds): {', '.join(worlds)}; run seed(s) "
                f"{_seed_text(sorted({p['seed'] for v in data['variants'].values() for p in v['per_pair']}))}; "
                f"budget {_int(data['budget'])}.")
    return "\n".join(rows)


def pregoal_slices(data: dict) -> str:
    """benchmarks/bench_pregoal.py: hybrid / random on slices of the family, per variant."""
    variants = [(n, v) for n, v in data["variants"].items() if v.get("slices")]
    if not variants:
        return "No slices recorded."
    names = list(variants[0][1]["slices"])
    rows = ["| slice | " + " | ".join(f"{n}: hybrid / random (95 % CI), pairs" for n, _ in variants) + " |",
            "|---|" + "---|" * len(variants)]
    for sl in names:
        cells = []
        for _, v in variants:
            g = v["slices"].get(sl)
            if not g or not g["pairs"]:
                cells.append("—")
                continue
            text = f"{_f2(g['geometric_mean'])}{_ci(g['ci95'])}, {g['pairs']}"
            cells.append(f"**{text} (worse)**" if g.get("significantly_worse") else text)
        rows.append(f"| {sl} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def pregoal_verdict(data: dict) -> str:
    """benchmarks/bench_pregoal.py: each variant against the targets of the blind-phase benchmark, met or
    missed, with the figure that decides it; then each variant's hybrid against the base loop's."""
    def mark(ok):
        return "met" if ok else "missed"

    lines = []
    for name, v in data["variants"].items():
        geo, gap, sl = v["hybrid_over_random"], v["gap_closed"], v.get("slices", {})
        if not geo["pairs"]:
            continue
        ci = geo["ci95"]
        worse = [k for k, g in sl.items() if g.get("significantly_worse")]
        lines.append(f"- **{name}**, {geo['pairs']} (world, seed) pairs: hybrid / random "
                     f"{_f2(geo['geometric_mean'])}{_ci(ci)}, target ≤ 0.8 with the interval below 1: "
                     f"{mark(geo['geometric_mean'] <= 0.8 and ci is not None and ci[1] < 1)}; "
                     f"random → oracle gap closed {_f2(gap['share']) if gap['share'] is not None else '—'} over "
                     f"{gap['pairs']} pairs where targeting matters, target ≥ 0.60: "
                     f"{mark(gap['share'] is not None and gap['share'] >= 0.6)}; off-ancestry interventions "
                     f"there {_f2(gap['off_ancestry_hybrid_over_random']) if gap['off_ancestry_hybrid_over_random'] is not None else '—'}"
                     f"× random's, target ≤ 0.5: {mark((gap['off_ancestry_hybrid_over_random'] or 9) <= 0.5)}; "
                     f"significantly worse than random on a slice: {', '.join(worse) if worse else 'none'}"
                     f" ({mark(not worse)}).")
        if v.get("unfinished"):
            lines.append(f"  Runs that never reached 0.5 (counted at the budget): {', '.join(v['unfinished'])}.")
    for key, g in data.get("versus", {}).items():
        ci = g["ci95"]
        verdict = ("lower, the interval below 1" if ci and ci[1] < 1 else
                   "higher, the interval above 1" if ci and ci[0] > 1 else "not told apart (the interval holds 1)")
        lines.append(f"- {key}: {_f2(g['geometric_mean'])}{_ci(ci)} over {g['pairs']} pairs: {verdict}.")
    return "\n".join(lines) if lines else "No pairs recorded."


def pregoal_headline(data: dict) -> str:
    """One sentence for the README: the evaluation family's size and run seeds, each variant's paired
    hybrid / random and random → oracle gap closed, and the variants against the base loop."""
    pairs = [p for v in data["variants"].values() for p in v["per_pair"]]
    worlds = sorted({p["world"] for p in pairs})
    seeds = _seed_text(sorted({p["seed"] for p in pairs}))
    parts = []
    for name, v in data["variants"].items():
        g, gap = v["hybrid_over_random"], v["gap_closed"]
        if g["pairs"]:
            text = f"hybrid / random {_f2(g['geometric_mean'])}{_ci(g['ci95'])} with `{name}`"
            if gap.get("pairs"):
                text += (f" (random → oracle-hybrid gap closed {_f2(gap['share'])} over the {gap['pairs']} pairs "
                         "where targeting can matter)")
            parts.append(text)
    for key, g in data.get("versus", {}).items():
        if key.endswith("base hybrid"):
            parts.append(f"{key.replace(' hybrid / base hybrid', '')} hybrid / base hybrid "
                         f"{_f2(g['geometric_mean'])}{_ci(g['ci95'])}")
    return (f"On {len(worlds)} worlds of the evaluation family (run seed {seeds}, 95 % bootstrap intervals): "
            + "; ".join(parts) + ".")


def _met(ok) -> str:
    return "met" if ok else "**missed**"


def _load(pair) -> str:
    """A (start, end) pair of load-average triples as "a–b" of their one-minute values."""
    vals = [p[0] for p in pair] if pair and isinstance(pair[0], (list, tuple)) else [pair[0]]
    lo, hi = min(vals), max(vals)
    return f"{lo:.1f}" if abs(hi - lo) < 0.05 else f"{lo:.1f}–{hi:.1f}"


def app_table(data: dict) -> str:
    """benchmarks/bench_app.py: each measured figure of the app beside its target and the load it ran at."""
    rows = ["| what | measured | target | | load |", "|---|---|---|---|---|"]
    def row(what: str, measured: str, target: str, ok, load: str) -> None:
        rows.append(f"| {what} | {measured} | {target} | {_met(ok)} |{f' {load} ' if load else ' '}|")

    c = data.get("cold_start")
    if c:
        row(f"cold load, server up → Explore drawn (median of {len(c['restart_seconds'])} restarts; "
            f"first-ever start {c['first_ever_start_s']:.1f} s)", f"{c['median_s']:.1f} s", f"≤ {c['target_s']:g} s",
            c["met"], _load(c["loadavg"]))
    b = data.get("browser_step")
    if b:
        row(f"first Step in Chromium ({b['world']}, engine built)", f"{b['first_step_s']:.2f} s",
            f"≤ {b['first_step_target_s']:g} s", b["first_step_s"] <= b["first_step_target_s"], f"{b['loadavg'][0]:.1f}")
        row("later Steps in Chromium (median)", f"{b['median_s']:.2f} s", f"≤ {b['target_s']:g} s", b["met"],
            f"{b['loadavg'][0]:.1f}")
    s = data.get("step")
    if s:
        row(f"a Step's page rerun (AppTest, median; engine alone {s['engine_step_median_s']:.2f} s)",
            f"{s['median_s']:.2f} s", f"≤ {s['target_s']:g} s", s["met"], "—")
    g = data.get("graph_500")
    if g:
        row("500-node graph: first draw / zoom-pan frame rate",
            f"{g['browser_first_draw_s']:.2f} s / {g['zoom_pan_fps']:.0f} fps", f"≥ {g['smooth_fps_target']} fps",
            g["met"], "—")
    for world, v in (data.get("live") or {}).items():
        if world == "stop" or not isinstance(v, dict) or "app" not in v:
            continue
        of = "to success 0.5" if v["ratio_of"] == "to_success_0.5_s" else "to the finished page"
        app_s, plain_s = v["app"][v["ratio_of"]], v["plain"][v["ratio_of"]]
        row(f"Run to end, {world} preset, {of}: app {app_s:.1f} s, plain engine {plain_s:.1f} s",
            f"{v['ratio_app_to_plain']:.2f}×", f"≤ {v['ratio_target']:g}×", v["ratio_met"], _load(v["loadavg"]))
        row("the same run against the preset's promise", f"{app_s:.1f} s", f"≤ {v['classroom_target_s']:g} s",
            v["classroom_met"], "")
    tour = data.get("tour")
    if tour:
        row(f"Tour in Chromium, Next to the next stop drawn ({tour['stops']} stops; max {tour['max_s']:.2f} s)",
            f"{tour['median_s']:.2f} s", f"≤ {tour['target_s']:g} s", tour["met"], f"{tour['loadavg'][0]:.1f}")
    stop = (data.get("live") or {}).get("stop")
    if stop:
        row(f"Stop on {stop['world']} ({stop['after_s']:g} s into a run): the worker told / the run controls back",
            f"{stop['acknowledged_s']:.1f} s / {stop['latency_s']:.1f} s", f"≤ {stop['target_s']:g} s", stop["met"],
            f"{stop['loadavg'][0]:.1f}")
    prov = data.get("provenance") or {}
    rows += ["", f"Machine: {data.get('machine', '?')}; commit {str(prov.get('commit', '?'))[:10]}"
                 f"{' (with uncommitted changes)' if prov.get('dirty') else ''}; the last call (each section keeps the load it was measured at): `{_command(data)}`."]
    return "\n".join(rows)
