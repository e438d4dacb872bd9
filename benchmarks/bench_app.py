"""App speed figures, written to benchmarks/results/app.json and printed.

1. Cold start: ``streamlit run app/main.py`` is started; once ``/_stcore/health`` answers ("server
   up") Debian's Chromium opens the Explore page; the clock stops when the script is idle and the
   pyvis canvas of the subgoal graph is drawn. Target ≤ 3 s. Also the first AppTest run (no browser).
2. One Step on a synthetic 20-node world (semi-ER n = 20, c = 0.5): AppTest click → rerun done,
   for every Step after the first (the first also builds the engine: reported apart), and the
   engine's own step time for comparison. Target ≤ 1 s.
3. Graph rendering at 500 nodes (semi-ER n = 500): graph_to_html time and size, time for Chromium
   to draw it, and frames per second during an animated zoom and pan of the network. "Smooth" =
   the browser keeps ≥ 30 fps.
4. Live runs (``live``): each preset's Run to end in Chromium beside the same config in plain
   Python, the panels' redraws, and Stop's latency.
5. The Tour (``tour``): Next through every stop in Chromium, each click timed until the next stop
   is drawn. Target ≤ 1 s.

The machine is shared with other developers' jobs: the load average at start and end is recorded
beside the numbers.

    .venv/bin/python benchmarks/bench_app.py [--steps 12] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
OUT = REPO / "benchmarks" / "results" / "app.json"
sys.path.insert(0, str(REPO / "benchmarks"))
from app_server import CHROMIUM, CHROMIUM_ARGS, IDLE  # noqa: E402
from app_server import cpu_seconds as _cpu_seconds, start_server as _start_server  # noqa: E402
from app_server import stop_server as _stop, warm_app_page as _warm_app_page  # noqa: E402
from app_live_runs import LIVE_WORLDS, live_runs, pick_world as _pick_world  # noqa: E402
COLD_START_TARGET_S = 3.0
STEP_TARGET_S = 1.0
FIRST_STEP_TARGET_S = 1.5
SMOOTH_FPS = 30
STEP_WORLD = {"ex_world": "Synthetic semi-ER", "ex_er_n": 20, "ex_er_c": 0.5}
BIG_GRAPH_NODES = 500
ANIMATION_MS = 2000


def _page_ready_seconds(browser, port: int, pid: int) -> tuple[float, float]:
    """(wall seconds, server CPU seconds) from navigation to the Explore page drawn and idle."""
    page = browser.new_page(viewport={"width": 1500, "height": 1200})
    cpu0 = _cpu_seconds(pid)
    t0 = time.perf_counter()
    page.goto(f"http://127.0.0.1:{port}/")  # returns at the load event: the frontend's bundle is parsed
    t_loaded = time.perf_counter() - t0
    page.wait_for_selector("iframe", timeout=120_000)
    t_iframe = time.perf_counter() - t0
    page.wait_for_selector(IDLE, timeout=120_000)
    t_idle = time.perf_counter() - t0
    # Read the CPU when the script is done: the engine warm-up thread starts 3 s later.
    cpu = _cpu_seconds(pid) - cpu0
    page.frame_locator("iframe").first.locator("canvas").first.wait_for(timeout=120_000)
    dt = time.perf_counter() - t0
    page.close()
    PHASES.append({"frontend_loaded_s": t_loaded, "graph_iframe_s": t_iframe, "script_idle_s": t_idle,
                   "canvas_drawn_s": dt, "server_cpu_s": cpu})
    return dt, cpu


PHASES: list[dict] = []
"""Per page load: when the frontend bundle had loaded, the graph iframe arrived, the script was idle,
and the graph canvas was drawn (seconds from navigation) beside the server's CPU: where cold load goes."""


def cold_start(repeats: int, port: int) -> dict:
    """Server up → Explore page rendered (graph canvas drawn), a fresh server each time. The first
    measurement uses an empty HOME (no Streamlit disk cache: a first-ever start); the others are
    restarts, where the default graph page comes from the disk cache."""
    import tempfile

    from playwright.sync_api import sync_playwright

    times, cpus, server_up = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            with tempfile.TemporaryDirectory(prefix="hrc-bench-home-") as home:
                proc, up = _start_server(port, home)
                try:
                    first, first_cpu = _page_ready_seconds(browser, port, proc.pid)
                finally:
                    _stop(proc)
            for _ in range(repeats):
                proc, up = _start_server(port)
                server_up.append(up)
                try:
                    wall, cpu = _page_ready_seconds(browser, port, proc.pid)
                    times.append(wall)
                    cpus.append(cpu)
                finally:
                    _stop(proc)
        finally:
            browser.close()
    return {"first_ever_start_s": first, "first_ever_server_cpu_s": first_cpu, "restart_seconds": times,
            "restart_server_cpu_s": cpus, "server_cpu_median_s": statistics.median(cpus),
            "median_s": statistics.median(times),
            "target_s": COLD_START_TARGET_S, "met": statistics.median(times) <= COLD_START_TARGET_S,
            "server_start_s": server_up}


def apptest_first_run() -> float:
    from streamlit.testing.v1 import AppTest

    t0 = time.perf_counter()
    at = AppTest.from_file(str(REPO / "app" / "main.py"), default_timeout=120).run()
    dt = time.perf_counter() - t0
    if at.exception:
        raise RuntimeError(f"the Explore page raised: {at.exception[0].value}")
    return dt


def step_timing(steps: int) -> dict:
    """AppTest Step clicks on a 20-node synthetic world (rerun included) and the engine's own step."""
    from streamlit.testing.v1 import AppTest

    at = AppTest.from_file(str(REPO / "app" / "main.py"), default_timeout=120).run()
    for k, v in STEP_WORLD.items():
        at.session_state[k] = v
    at.run()
    t0 = time.perf_counter()
    at.button(key="btn_step").click().run()
    first = time.perf_counter() - t0
    page, kinds = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        at.button(key="btn_step").click().run()
        page.append(time.perf_counter() - t0)
        kinds.append(at.session_state["explore_live"].events[-1]["kind"])
        if at.exception or at.error:
            raise RuntimeError(f"Step failed: {[e.value for e in (at.exception or at.error)]}")
    live = at.session_state["explore_live"]
    engine_times = []
    for _ in range(steps):
        if live.finished:
            break
        t0 = time.perf_counter()
        live.step()
        engine_times.append(time.perf_counter() - t0)
    return {"world": "semi-er:n=20,c=0.5", "first_step_with_engine_build_s": first,
            "page_step_s": page, "kinds": kinds, "median_s": statistics.median(page), "max_s": max(page),
            "engine_step_median_s": statistics.median(engine_times) if engine_times else None,
            "target_s": STEP_TARGET_S, "met": statistics.median(page) <= STEP_TARGET_S}


FPS_JS = """() => new Promise(resolve => {
    let frames = 0; const t0 = performance.now(); const half = %d;
    function tick() { frames++; if (performance.now() - t0 < 2 * half) requestAnimationFrame(tick);
                      else resolve(frames * 1000 / (performance.now() - t0)); }
    network.moveTo({scale: 2.5, position: {x: 200, y: 300}, animation: {duration: half, easingFunction: 'easeInOutQuad'}});
    setTimeout(() => network.moveTo({scale: 0.4, position: {x: -300, y: 100},
                                     animation: {duration: half, easingFunction: 'easeInOutQuad'}}), half);
    requestAnimationFrame(tick);
})""" % (ANIMATION_MS // 2)


def _draw_and_fps(page, html: str) -> tuple[float, float]:
    t0 = time.perf_counter()
    page.set_content(html)
    page.wait_for_function("typeof network !== 'undefined' && network !== null", timeout=60_000)
    page.evaluate("() => new Promise(r => { network.once('afterDrawing', () => r()); network.redraw(); })")
    draw = time.perf_counter() - t0
    return draw, page.evaluate(FPS_JS)


def big_graph() -> dict:
    """graph_to_html at 500 nodes, then Chromium: time to draw and frames per second during an
    animated zoom + pan (every frame redraws all nodes and edges). The same is measured for the
    18-node 2D-Minecraft graph as the baseline of this machine's (software, GPU-less) canvas."""
    from playwright.sync_api import sync_playwright

    from app.views import graph_view as G
    from hrc.envs import ground_truth_graph
    from hrc.graphs import discoverable_parents, semi_er_graph

    g = semi_er_graph(BIG_GRAPH_NODES, 0.5, seed=0)
    d = discoverable_parents(g)
    # A half-discovered state: the true edges of the first half estimated, a few wrong ones.
    est = [e for e in g.edge_names() if int(e[1][1:]) < BIG_GRAPH_NODES // 2] + [("x1", "x400"), ("x2", "x450")]
    t0 = time.perf_counter()
    view = G.overlay_view(g, d, est, [f"x{i}" for i in range(20)], [f"x{i}" for i in range(20, 60)],
                          [f"x{i}" for i in range(60, 80)])
    html = G.graph_to_html(view)
    build = time.perf_counter() - t0
    small = ground_truth_graph("minecraft", goal="iron")
    small_html = G.graph_to_html(G.overlay_view(small, discoverable_parents(small), small.edge_names()[:8]))
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            small_draw, small_fps = _draw_and_fps(page, small_html)
            draw, fps = _draw_and_fps(page, html)
        finally:
            browser.close()
    return {"nodes": BIG_GRAPH_NODES, "edges_drawn": len(view.edges), "html_bytes": len(html),
            "graph_to_html_s": build, "browser_first_draw_s": draw, "zoom_pan_fps": fps,
            "baseline_18_nodes": {"first_draw_s": small_draw, "zoom_pan_fps": small_fps},
            "fps_ratio_to_baseline": fps / small_fps if small_fps else None,
            "smooth_fps_target": SMOOTH_FPS, "met": fps >= SMOOTH_FPS}


def browser_steps(port: int, steps: int) -> dict:
    """In the real browser: the first Step (engine build) and later Steps on the 20-node semi-ER world."""
    with _warm_app_page(port) as (page, _):
        _pick_world(page, "Synthetic semi-ER")
        times = []
        for k in range(steps + 1):
            prev = page.evaluate("() => { const t = document.body.innerText.match(/event (\\d+) of/);"
                                 " return t ? t[0] : ''; }")
            t0 = time.perf_counter()
            page.get_by_role("button", name="Step", exact=True).click()
            page.wait_for_function("(prev) => { const a = document.querySelector(\"[data-testid='stApp']\");"
                                   " const t = document.body.innerText.match(/event (\\d+) of/);"
                                   " return a && a.dataset.testScriptState === 'notRunning' && t && t[0] !== prev; }",
                                   arg=prev, timeout=120_000)
            times.append(time.perf_counter() - t0)
    later = times[1:]
    return {"world": "semi-er:n=20,c=0.5", "first_step_s": times[0], "step_s": later,
            "median_s": statistics.median(later) if later else None,
            "first_step_target_s": FIRST_STEP_TARGET_S, "first_step_met": times[0] <= FIRST_STEP_TARGET_S,
            "target_s": STEP_TARGET_S, "met": bool(later) and statistics.median(later) <= STEP_TARGET_S,
            "loadavg": os.getloadavg()}


TOUR_STOP_TARGET_S = 1.0


def tour_stops(port: int) -> dict:
    """In the real browser: the Tour page opened, then Next through every stop; each click timed until
    the page is idle, shows the next "Stop k of n" and has drawn its graph pane."""
    import re
    with _warm_app_page(port) as (page, _):
        page.get_by_role("link", name="Tour").first.click()
        page.wait_for_selector(IDLE, timeout=120_000)
        page.get_by_text(re.compile(r"Stop 1 of \d+")).first.wait_for(timeout=120_000)
        n = int(re.search(r"Stop 1 of (\d+)", page.locator("text=/Stop 1 of/").first.inner_text()).group(1))
        times = []
        for k in range(2, n + 1):
            t0 = time.perf_counter()
            page.get_by_role("button", name="Next").click()
            page.get_by_text(f"Stop {k} of {n}").first.wait_for(timeout=120_000)
            page.wait_for_selector(IDLE, timeout=120_000)
            page.frame_locator("iframe").first.locator("canvas").first.wait_for(timeout=60_000)
            times.append(time.perf_counter() - t0)
    return {"stops": n, "stop_to_stop_s": times, "median_s": statistics.median(times), "max_s": max(times),
            "target_s": TOUR_STOP_TARGET_S, "met": statistics.median(times) <= TOUR_STOP_TARGET_S,
            "loadavg": os.getloadavg()}


SECTIONS = ("cold", "step", "browser_step", "graph", "live", "tour")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", default=",".join(SECTIONS),
                    help=f"comma-separated sections to measure ({', '.join(SECTIONS)}); the others keep their "
                         "figures from the previous app.json")
    ap.add_argument("--live-worlds", default="tree,minicraft,minecraft",
                    help="worlds of the live section: tree, minicraft, minecraft")
    ap.add_argument("--minecraft-cap", type=float, default=420.0,
                    help="seconds after which the 2D-Minecraft live run is stopped if success 0.5 was not reached")
    ap.add_argument("--stop-world", default="minecraft", help="world on which Stop's latency is measured ('' = skip)")
    ap.add_argument("--port", type=int, default=8601, help="port of the Streamlit server of the browser sections")
    a = ap.parse_args(argv)
    only = [x for x in a.only.split(",") if x]
    bad = [x for x in only if x not in SECTIONS]
    if bad:
        print(f"--only: unknown section {bad[0]!r}; choose from {', '.join(SECTIONS)}", file=sys.stderr)
        return 2
    worlds = [w for w in a.live_worlds.split(",") if w]
    if any(w not in LIVE_WORLDS for w in worlds) or (a.stop_world and a.stop_world not in LIVE_WORLDS):
        print(f"--live-worlds/--stop-world: use {', '.join(LIVE_WORLDS)}", file=sys.stderr)
        return 2
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is missing: install Debian's chromium (make browser)", file=sys.stderr)
        return 2
    load0 = os.getloadavg()
    from hrc import provenance
    record = provenance.start(argv)
    results = json.loads(OUT.read_text(encoding="utf-8")) if OUT.is_file() else {}
    results.update({"machine": f"{platform.node()} · {os.cpu_count()} cores · Python {platform.python_version()}",
                    "loadavg_start": load0, "sections_measured_last": only})

    def save() -> None:
        results["loadavg_end"] = os.getloadavg()
        results["provenance"] = provenance.finish(record)   # the last call's (sections merge over calls)
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(results, indent=1), encoding="utf-8")

    if "cold" in only:
        results["cold_start"] = dict(cold_start(a.repeats, a.port), loadavg=[load0, os.getloadavg()],
                                     phases=PHASES)
        results["apptest_first_run_s"] = apptest_first_run()
        save()
        c = results["cold_start"]
        print(f"cold start (server up → Explore drawn): restarts median {c['median_s']:.2f} s over "
              f"{len(c['restart_seconds'])}, first-ever start {c['first_ever_start_s']:.2f} s "
              f"(target ≤ {COLD_START_TARGET_S} s: {'met' if c['met'] else 'MISSED'}); server CPU for the page: "
              f"median {c['server_cpu_median_s']:.2f} s (first-ever {c['first_ever_server_cpu_s']:.2f} s); "
              f"AppTest first run {results['apptest_first_run_s']:.2f} s", flush=True)
    if "step" in only:
        results["step"] = s = step_timing(a.steps)
        save()
        print(f"Step on semi-ER n=20 (AppTest): median {s['median_s']:.2f} s, max {s['max_s']:.2f} s (page rerun "
              f"included; engine alone {s['engine_step_median_s'] or float('nan'):.2f} s; first Step with engine "
              f"build {s['first_step_with_engine_build_s']:.2f} s)", flush=True)
    if "browser_step" in only:
        results["browser_step"] = b = browser_steps(a.port, a.steps)
        save()
        print(f"Step on semi-ER n=20 (Chromium): first {b['first_step_s']:.2f} s (target ≤ 2 s), then median "
              f"{b['median_s'] or float('nan'):.2f} s (target ≤ {STEP_TARGET_S} s), load {b['loadavg'][0]:.1f}",
              flush=True)
    if "graph" in only:
        results["graph_500"] = g = big_graph()
        save()
        print(f"500-node graph: html {g['graph_to_html_s']:.2f} s ({g['html_bytes'] / 1e6:.1f} MB), first draw "
              f"{g['browser_first_draw_s']:.2f} s, zoom/pan {g['zoom_pan_fps']:.0f} fps "
              f"({'smooth' if g['met'] else 'NOT smooth'}; the 18-node graph on this machine: "
              f"{g['baseline_18_nodes']['zoom_pan_fps']:.0f} fps)", flush=True)
    if "live" in only:
        results["live"] = live_runs(worlds, a.port, a.minecraft_cap, a.stop_world or None)
        save()
    if "tour" in only:
        results["tour"] = t = tour_stops(a.port)
        save()
        print(f"Tour ({t['stops']} stops, Chromium): Next to the next stop drawn, median {t['median_s']:.2f} s, "
              f"max {t['max_s']:.2f} s (target ≤ {TOUR_STOP_TARGET_S} s), load {t['loadavg'][0]:.1f}", flush=True)
    save()
    print(f"load average start {load0[0]:.1f}, end {results['loadavg_end'][0]:.1f} (2-core machine, shared)")
    print(f"wrote {OUT.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
