"""The generated blocks of docs/crafter.md's "Measured" section, from the Crafter benchmarks' JSON.

Kept apart from report.py, which holds the other documents' renderers and the block machinery
(:data:`report.BLOCKS` registers these under the names in :data:`CRAFTER_BLOCKS`). Rounding
follows report_format's rules: counts with thousands separators, ratios and fractions to two
decimals, speeds to whole steps per second.
"""

from __future__ import annotations

from typing import Callable

from report_format import f1 as _f1, f2 as _f2, int_ as _int

# the EVs whose activations the discovery page's prose discusses, in this order
ACTIVATION_EVS = ("collect_iron", "collect_diamond", "place_furnace", "place_table", "collect_wood",
                  "make_iron_pickaxe", "make_iron_sword")


def _minutes(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"


def _pct(v: float) -> str:
    return f"{100 * v:.0f} %"


def _span(values) -> str:
    lo, hi = min(values), max(values)
    return _int(lo) if lo == hi else f"{_int(lo)}–{_int(hi)}"


def _provenance(data: dict) -> str:
    """One line: the command, commit, cores and load the figures were measured at."""
    p = data.get("provenance") or {}
    loads = [x[0] for x in (p.get("load_average_start"), p.get("load_average_end")) if x]
    load = f", load {_load(loads)}" if loads else ""
    return (f"Measured by `{p.get('command', '?')}` at commit {str(p.get('commit', '?'))[:10]}"
            f"{' (with uncommitted changes)' if p.get('dirty') else ''}, {p.get('cores', '?')} cores{load}.")


def _load(vals) -> str:
    lo, hi = min(vals), max(vals)
    return f"{lo:.1f}" if abs(hi - lo) < 0.05 else f"{lo:.1f}–{hi:.1f}"


# ----------------------------------------------------------------------------- speed
def speed_table(data: dict) -> str:
    """bench_crafter_speed.py: crafter.Env against the batched world, alone and in two processes."""
    s, raw, bat, pool = data["setting"], data["raw"], data["batched"], data["pool"]
    rows = ["| what | steps/s | steps/s counting resets | reset | against `crafter.Env` |", "|---|---|---|---|---|",
            f"| `crafter.Env` (draws its picture: {_pct(raw['picture_share_of_step'])} of a step) | "
            f"{_int(raw['steps_per_s'])} | {_int(raw['steps_per_s_with_resets'])} | "
            f"{_f2(raw['reset_s_mean'])} s (a new world) | 1× |",
            f"| batched world, {bat['worlds']} worlds, {bat['maps']} shared maps | {_int(bat['steps_per_s'])} | "
            f"{_int(bat['steps_per_s_with_resets'])} | {bat['reset_s_mean'] * 1000:.1f} ms (a cached map) | "
            f"{_f1(data['speedup_steps'])}× ({_f1(data['speedup_with_resets'])}× counting resets) |",
            f"| {pool['workers']} processes of {pool['worlds_per_worker']} worlds, together | "
            f"{_int(pool['steps_per_s'])} | — | — | {_f1(data['speedup_pool_steps'])}× |"]
    top = ", ".join(f"{t['function']} {_pct(t['share'])}" for t in data["profile"]["top_tottime"][:5])
    return "\n".join(rows + [
        "",
        f"{s['actions'].capitalize()} actions, {s['size']} × {s['size']}, creatures {s['creatures']}, "
        f"{s['max_steps']}-step episodes; the batched world's setup, map generation included, took "
        f"{_f1(bat['setup_s_with_map_generation'])} s. The profile's top entries (own time, "
        f"{data['profile']['worlds']} worlds, {data['profile']['rounds']} rounds): {top}.",
        "",
        f"{_provenance(data)} Wall time {_minutes(data['wall_seconds'])}."])


# ----------------------------------------------------------------------------- discovery
def discovery_table(data: dict) -> str:
    """bench_crafter_discovery.py: SHD of each method per seed and on average, against the
    discoverable and the true graph."""
    s = data["setting"]
    seeds = list(s["seeds"])
    n_disc, n_true = len(data["discoverable_edges"]), len(data["true_edges"])
    by = {(r["method"], r["seed"]): r for r in data["runs"]}
    per_seed = " / ".join(f"seed {k}" for k in seeds)
    rows = [f"| method | SHD vs discoverable ({n_disc} edges), {per_seed} | mean (missing, extra) | "
            f"SHD vs true ({n_true} edges), {per_seed} | mean (missing, extra) |", "|---|---|---|---|---|"]
    for method, m in data["summary"].items():
        disc = " / ".join(_int(by[(method, k)]["shd_disc"]) for k in seeds)
        true = " / ".join(_int(by[(method, k)]["shd_true"]) for k in seeds)
        rows.append(f"| {method.upper()} | {disc} | {_f1(m['shd_disc'])} ({_f1(m['missing_disc'])}, "
                    f"{_f1(m['extra_disc'])}) | {true} | {_f1(m['shd_true'])} ({_f1(m['missing_true'])}, "
                    f"{_f1(m['extra_true'])}) |")
    probes = [r["probes"]["total"] for r in data["runs"] if r["method"] == data["runs"][0]["method"]]
    return "\n".join(rows + [
        "",
        f"`{s['env']}`, {s['num_envs']} worlds; interventions: {s['interventions']}; controller: "
        f"{s['controller']}; {s['samples_per_variable']} trajectories each, Δ = {s['delta']}, chains of "
        f"{s['chain']}, seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}; {_span(probes)} probes "
        f"of data per seed. "
        f"{_provenance(data)} Wall time {_minutes(data['wall_seconds'])}."])


def discovery_activations(data: dict) -> str:
    """bench_crafter_discovery.py: how often the EVs the prose discusses turned on in the kept rows."""
    seeds = list(data["setting"]["seeds"])
    first = data["runs"][0]["method"]
    acts = {r["seed"]: r["activations"] for r in data["runs"] if r["method"] == first}
    rows = ["| EV | " + " | ".join(f"activations, seed {k}" for k in seeds) + " |",
            "|---|" + "---|" * len(seeds)]
    for ev in ACTIVATION_EVS:
        if all(ev in acts[k] for k in seeds):
            rows.append(f"| `{ev}` | " + " | ".join(_int(acts[k][ev]) for k in seeds) + " |")
    return "\n".join(rows)


# ----------------------------------------------------------------------------- HRC runs
def run_table(data: dict) -> str:
    """bench_crafter_run.py: one HRC run on Crafter, what it reached and its last estimated graph."""
    s = data["summary"]
    last = data["last_graph_event"]
    reached = "reached" if data["reached_success_threshold"] else "not reached"
    best = max((c["success"] for c in data["curve"]), default=None)
    edges = ", ".join(f"{a} → {b}" for a, b in last["edges"])
    levels = ", ".join(f"{k} {v}" for k, v in sorted(last["levels"].items(), key=lambda kv: (kv[1], kv[0])))
    rows = ["| what | value |", "|---|---|",
            f"| command | `{data['command']}` |",
            f"| training probes, wall time | {_int(s['total_training_probes'])}, "
            f"{_minutes(data['wall_seconds'])} |",
            f"| success {_f2(data['success_threshold'])} on `{s['goal']}` | {reached} (final success "
            f"{_f2(data['final_success'])}, best evaluated {_f2(best)}) |",
            f"| intervened on, in order | {', '.join(s['intervention_order']) or '—'} |",
            f"| last estimated graph (at {_int(last['probes'])} probes) | {edges} |",
            f"| its SHD vs discoverable / true (missing, extra) | {s['shd_discoverable']['shd']} "
            f"({s['shd_discoverable']['missing']}, {s['shd_discoverable']['extra']}) / {s['shd_true']['shd']} "
            f"({s['shd_true']['missing']}, {s['shd_true']['extra']}) |",
            f"| hierarchy levels | {levels} |"]
    return "\n".join(rows + ["", _provenance(data)])


CRAFTER_BLOCKS: dict[str, tuple[str, Callable[[dict], str]]] = {
    "crafter_speed": ("crafter_speed.json", speed_table),
    "crafter_discovery": ("crafter_discovery.json", discovery_table),
    "crafter_discovery_activations": ("crafter_discovery.json", discovery_activations),
    "crafter_discovery_delta150": ("crafter_discovery_delta150.json", discovery_table),
    "crafter_run_1m": ("crafter_run_1m.json", run_table),
    "crafter_run": ("crafter_run.json", run_table),
}
"""Block name → (results JSON under benchmarks/results; renderer), merged into report.BLOCKS."""
