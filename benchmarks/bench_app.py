"""App speed figures (issue 6), written to benchmarks/results/app.json and printed.

1. Cold start: ``streamlit run app/main.py`` is started; once ``/_stcore/health`` answers ("server
   up") Debian's Chromium opens the Explore page; the clock stops when the script is idle and the
   pyvis canvas of the subgoal graph is drawn. Target ≤ 3 s. Also the first AppTest run (no browser).
2. One Step on a synthetic 20-node world (semi-ER n = 20, c = 0.5): AppTest click → rerun done,
   for every Step after the first (the first also builds the engine: reported apart), and the
   engine's own step time for comparison. Target ≤ 1 s.
3. Graph rendering at 500 nodes (semi-ER n = 500): graph_to_html time and size, time for Chromium
   to draw it, and frames per second during an animated zoom and pan of the network. "Smooth" =
   the browser keeps ≥ 30 fps.

The machine is shared with other developers' jobs: the load average at start and end is recorded
beside the numbers.

    .venv/bin/python benchmarks/bench_app.py [--steps 12] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
OUT = REPO / "benchmarks" / "results" / "app.json"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
IDLE = "[data-testid='stApp'][data-test-script-state='notRunning']"
COLD_START_TARGET_S = 3.0
STEP_TARGET_S = 1.0
SMOOTH_FPS = 30
STEP_WORLD = {"ex_world": "Synthetic semi-ER", "ex_er_n": 20, "ex_er_c": 0.5}
BIG_GRAPH_NODES = 500
ANIMATION_MS = 2000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_server(port: int, home: str | None = None) -> tuple[subprocess.Popen, float]:
    """Start the app; ``home`` = a fresh HOME, i.e. an empty Streamlit disk cache (a first-ever start)."""
    streamlit = str(Path(sys.executable).with_name("streamlit"))
    env = dict(os.environ, **({"HOME": home} if home else {}))
    proc = subprocess.Popen([streamlit, "run", str(REPO / "app" / "main.py"), "--server.headless", "true",
                             "--server.port", str(port), "--browser.gatherUsageStats", "false",
                             "--server.fileWatcherType", "none"], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.perf_counter()
    while True:
        try:
            if urllib.request.urlopen(f"http://127.0.0.1:{port}/_stcore/health", timeout=2).read() == b"ok":
                return proc, time.perf_counter() - t0
        except OSError:
            pass
        if proc.poll() is not None or time.perf_counter() - t0 > 120:
            proc.kill()
            raise RuntimeError("the Streamlit server did not start")
        time.sleep(0.05)


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc), a load-independent measure of work."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _page_ready_seconds(browser, port: int, pid: int) -> tuple[float, float]:
    """(wall seconds, server CPU seconds) from navigation to the Explore page drawn and idle."""
    page = browser.new_page(viewport={"width": 1500, "height": 1200})
    cpu0 = _cpu_seconds(pid)
    t0 = time.perf_counter()
    page.goto(f"http://127.0.0.1:{port}/")
    page.wait_for_selector("iframe", timeout=120_000)
    page.wait_for_selector(IDLE, timeout=120_000)
    # Read the CPU when the script is done: the engine warm-up thread starts 3 s later.
    cpu = _cpu_seconds(pid) - cpu0
    page.frame_locator("iframe").first.locator("canvas").first.wait_for(timeout=120_000)
    dt = time.perf_counter() - t0
    page.close()
    return dt, cpu


def cold_start(repeats: int) -> dict:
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
                proc, up = _start_server(port := _free_port(), home)
                try:
                    first, first_cpu = _page_ready_seconds(browser, port, proc.pid)
                finally:
                    _stop(proc)
            for _ in range(repeats):
                proc, up = _start_server(port := _free_port())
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is missing: install Debian's chromium (make browser)", file=sys.stderr)
        return 2
    load0 = os.getloadavg()
    results = {"machine": f"{platform.node()} · {os.cpu_count()} cores · Python {platform.python_version()}",
               "loadavg_start": load0}
    results["cold_start"] = cold_start(a.repeats)
    results["apptest_first_run_s"] = apptest_first_run()
    results["step"] = step_timing(a.steps)
    results["graph_500"] = big_graph()
    results["loadavg_end"] = os.getloadavg()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=1), encoding="utf-8")
    c, s, g = results["cold_start"], results["step"], results["graph_500"]
    print(f"cold start (server up → Explore drawn): restarts median {c['median_s']:.2f} s over "
          f"{len(c['restart_seconds'])}, first-ever start {c['first_ever_start_s']:.2f} s "
          f"(target ≤ {COLD_START_TARGET_S} s: {'met' if c['met'] else 'MISSED'}); server CPU for the page: "
          f"median {c['server_cpu_median_s']:.2f} s (first-ever {c['first_ever_server_cpu_s']:.2f} s)")
    print(f"AppTest first run: {results['apptest_first_run_s']:.2f} s")
    print(f"Step on semi-ER n=20: median {s['median_s']:.2f} s, max {s['max_s']:.2f} s (page rerun included; "
          f"engine alone {s['engine_step_median_s'] or float('nan'):.2f} s; first Step with engine build "
          f"{s['first_step_with_engine_build_s']:.2f} s) (target ≤ {STEP_TARGET_S} s: "
          f"{'met' if s['met'] else 'MISSED'})")
    print(f"500-node graph: html {g['graph_to_html_s']:.2f} s ({g['html_bytes'] / 1e6:.1f} MB), first draw "
          f"{g['browser_first_draw_s']:.2f} s, zoom/pan {g['zoom_pan_fps']:.0f} fps "
          f"({'smooth' if g['met'] else 'NOT smooth'}; the 18-node graph on this machine: "
          f"{g['baseline_18_nodes']['zoom_pan_fps']:.0f} fps)")
    print(f"load average start {load0[0]:.1f}, end {results['loadavg_end'][0]:.1f} (2-core machine, shared)")
    print(f"wrote {OUT.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
