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
import contextlib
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


# ------------------------------------------------------------------ live runs: speed, panel refresh, Stop
LIVE_WORLDS = {"tree": "Synthetic tree", "minicraft": "Mini-Craft", "minecraft": "2D-Minecraft"}
LIVE_TARGET_RATIO = 1.3
PANEL_REFRESH_TARGET_S = 2.0
STOP_TARGET_S = 1.0
CLASSROOM_TARGET_S = {"tree": 15.0, "minicraft": 30.0, "minecraft": 300.0}  # minecraft: to success 0.5
PLAIN_SCRIPT = r"""
import json, sys, time
import app.engine_preload  # the lazy imports of a first engine build, done before the clock (the app's are warm)
from hrc.engine import HRCConfig, HRCEngine
cfg = HRCConfig.from_dict(json.loads(sys.argv[1])); cap = float(sys.argv[2])
t0 = time.perf_counter(); e = HRCEngine(cfg); hit = None
while not e.finished and time.perf_counter() - t0 < cap:
    e.step()
    if hit is None and e.state.success >= 0.5:
        hit = time.perf_counter() - t0
print(json.dumps({"wall_s": time.perf_counter() - t0, "finished": e.finished, "to_success_0.5_s": hit,
                  "probes": e.total_probes, "success": e.state.success, "events": len(e.events)}))
"""


def _preset_config(world: str) -> dict:
    """The engine configuration the app builds for a world's classroom preset (seed 0)."""
    from app.screens import explore_settings as ES
    from app.session import engine_config_kwargs
    from hrc.engine import HRCConfig

    choice = LIVE_WORLDS[world]
    pre = ES.preset_for(choice)
    side = {"tree_b": 2, "tree_d": 4, "er_n": 20, "er_c": 0.5, "noise": 0.1, **pre.sidebar}
    goal = side.get("goal", ES.DEFAULT_GOAL_MINECRAFT) if choice == "2D-Minecraft" else None
    spec = ES.env_spec(choice, goal=goal, tree_b=side["tree_b"], tree_d=side["tree_d"], er_n=side["er_n"],
                       er_c=side["er_c"], noise=side["noise"], seed=0)
    settings = {"env": spec, "goal": goal, "rule": "hybrid", "discovery": "ssd", "seed": 0, "budget": pre.budget}
    return HRCConfig(**engine_config_kwargs(settings)).to_dict()


def _plain_run(world: str, cap_s: float) -> dict:
    """The same engine in plain Python (a fresh process; imports not timed, as the app has them warm)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", PLAIN_SCRIPT, json.dumps(_preset_config(world)), str(cap_s)],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=cap_s + 300)
    if out.returncode:
        raise RuntimeError(f"plain run of {world} failed: {out.stderr[-500:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _pick_world(page, choice: str) -> None:
    """Choose ``choice`` as the Environment and apply it with Reset, as a user does: a finished run stays on
    screen (marked "changed: Reset to apply") until the sidebar is applied."""
    page.wait_for_selector(IDLE, timeout=120_000)
    box = page.locator("[data-testid='stSidebar'] [data-testid='stSelectbox']").first
    box.locator("input:not([disabled])").wait_for(timeout=120_000)  # disabled while a run is on
    box.click()
    page.get_by_role("option", name=choice, exact=True).click()
    page.wait_for_selector(IDLE, timeout=120_000)
    reset = page.get_by_role("button", name="Reset")
    changed = page.get_by_test_id("stSidebar").get_by_text("changed: Reset to apply")
    with contextlib.suppress(Exception):
        changed.first.wait_for(timeout=10_000)
    if changed.count():
        reset.click()
        changed.first.wait_for(state="detached", timeout=60_000)
    page.wait_for_selector(IDLE, timeout=120_000)


def _running(page) -> bool:
    return page.locator("[data-testid='stProgress']").count() > 0


def _strip_success(page) -> float | None:
    import re
    m = re.search(r"success (\d\.\d+)", page.locator(".hrc-strip").first.inner_text() or "")
    return float(m.group(1)) if m else None


def _tree_cpu(pid: int) -> tuple[float, float]:
    """(CPU seconds of ``pid`` itself, CPU seconds of all its live descendants: the run's worker)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    total, todo = 0.0, list(children.get(pid, []))
    while todo:
        c = todo.pop()
        try:
            f = Path(f"/proc/{c}/stat").read_text().rsplit(")", 1)[1].split()
            total += sum(int(x) for x in f[11:15]) / os.sysconf("SC_CLK_TCK")  # own + reaped children
        except OSError:
            continue
        todo.extend(children.get(c, []))
    return _cpu_seconds(pid), total


def _run_button_enabled(page) -> bool:
    b = page.get_by_role("button", name="Run to end")
    return b.count() > 0 and b.first.is_enabled()


def _app_run(page, world: str, cap_s: float, stop_after_s: float | None, server_pid: int) -> dict:
    """Run to end in the browser: wall time to the finished page, panel redraw intervals, Stop latency,
    and the server's own CPU seconds during the run beside its worker's."""
    import re
    _pick_world(page, LIVE_WORLDS[world])
    cpu0, all0 = _tree_cpu(server_pid), _tree_cpu(os.getpid())[1]
    t0 = time.perf_counter()
    page.get_by_role("button", name="Run to end").click()
    redraws, seen, started, hit, stop_s, stop_ack = [], None, False, None, None, None
    while True:
        now = time.perf_counter() - t0
        running = _running(page) or not _run_button_enabled(page)
        started = started or running
        cap = page.locator(r"text=/redrawn at \d\d:\d\d:\d\d/").all_inner_texts()
        stamp = re.search(r"redrawn at (\S+)", cap[0]).group(1) if cap else None
        if stamp and stamp != seen:
            seen = stamp
            redraws.append(now)
        if hit is None and world == "minecraft" and page.locator(".hrc-strip").count():
            sv = _strip_success(page)
            if sv is not None and sv >= 0.5:
                hit = now
        want_stop = (stop_after_s is not None and now >= stop_after_s) or hit is not None or now >= cap_s
        if started and want_stop and stop_s is None and page.get_by_role("button", name="Stop").count():
            t_stop = time.perf_counter()
            page.get_by_role("button", name="Stop").click()
            stop_ack = None
            while not _run_button_enabled(page) and time.perf_counter() - t_stop < 120:
                if stop_ack is None:
                    b = page.get_by_role("button", name="Stop")
                    if not b.count() or not b.first.is_enabled():  # the server has told the worker
                        stop_ack = time.perf_counter() - t_stop
                time.sleep(0.05)
            stop_s = time.perf_counter() - t_stop
            break
        # Finished: the page has rerun in full (Run to end is enabled again) after the run was seen.
        if not running and (started or page.locator("text=finished:").count()) and page.locator(IDLE).count():
            break
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    cpu1, all1 = _tree_cpu(server_pid), _tree_cpu(os.getpid())[1]
    page.wait_for_selector(IDLE, timeout=120_000)
    gaps = [b - a for a, b in zip(redraws, redraws[1:])]
    return {"wall_s": wall, "finished_page": page.locator("text=finished:").count() > 0,
            "to_success_0.5_s": hit, "panel_redraws": len(redraws),
            "max_panel_redraw_gap_s": max(gaps) if gaps else None,
            "median_panel_redraw_gap_s": statistics.median(gaps) if gaps else None, "stop_latency_s": stop_s,
            "stop_acknowledged_s": stop_ack,
            "server_cpu_s": cpu1[0] - cpu0[0], "worker_and_children_cpu_s": cpu1[1] - cpu0[1],
            "browser_cpu_s": (all1 - all0) - (cpu1[0] + cpu1[1] - cpu0[0] - cpu0[1])}


@contextlib.contextmanager
def _warm_app_page(port: int):
    """A Chromium page on a fresh app server with Explore drawn and the engine warm-up done, as a
    class would find it; yields (page, server process) and closes both."""
    from playwright.sync_api import sync_playwright

    proc, _ = _start_server(port)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1500, "height": 1200})
                page.goto(f"http://127.0.0.1:{port}/")
                page.wait_for_selector(IDLE, timeout=120_000)
                time.sleep(8)  # the warm-up imports the engine 3 s after the first render (and starts the fork server)
                yield page, proc
            finally:
                browser.close()
    finally:
        _stop(proc)


def live_runs(worlds: list[str], port: int, minecraft_cap_s: float, stop_world: str | None) -> dict:
    """Per world: the plain-Python engine run and the app's Run to end, side by side in this run."""
    out: dict = {}
    with _warm_app_page(port) as (page, proc):
        for world in worlds:
            cap = minecraft_cap_s if world == "minecraft" else 600.0
            load = os.getloadavg()
            plain = _plain_run(world, cap)
            app = _app_run(page, world, cap, None, proc.pid)
            page.get_by_role("button", name="Reset").click()
            page.wait_for_selector(IDLE, timeout=120_000)
            key = "to_success_0.5_s" if world == "minecraft" else "wall_s"
            ratio = (app[key] / plain[key]) if app.get(key) and plain.get(key) else None
            out[world] = {"config": _preset_config(world), "plain": plain, "app": app,
                          "ratio_app_to_plain": ratio, "ratio_of": key, "ratio_target": LIVE_TARGET_RATIO,
                          "ratio_met": ratio is not None and ratio <= LIVE_TARGET_RATIO,
                          "classroom_target_s": CLASSROOM_TARGET_S[world],
                          "classroom_met": app.get(key) is not None and app[key] <= CLASSROOM_TARGET_S[world],
                          # The page redraws only when events arrived: a gap over 2 s means no event came.
                          "panel_redraw_gap_under_target": (app["max_panel_redraw_gap_s"] or 0)
                          <= PANEL_REFRESH_TARGET_S,
                          "loadavg": [load, os.getloadavg()]}
            print(f"live {world}: app {app[key] or float('nan'):.1f} s vs plain "
                  f"{plain[key] or float('nan'):.1f} s ({key}; ratio {ratio or float('nan'):.2f}), "
                  f"redraw gap max {app['max_panel_redraw_gap_s']}, redraws {app['panel_redraws']}, server CPU {app['server_cpu_s']:.1f} s, "
                  f"worker CPU {app['worker_and_children_cpu_s']:.1f} s, browser CPU {app['browser_cpu_s']:.1f} s, load {load[0]:.1f}", flush=True)
        if stop_world:
            _pick_world(page, LIVE_WORLDS[stop_world])
            stop = _app_run(page, stop_world, 600.0, 6.0, proc.pid)
            out["stop"] = {"world": stop_world, "after_s": 6.0, "latency_s": stop["stop_latency_s"],
                           "acknowledged_s": stop["stop_acknowledged_s"],
                           "target_s": STOP_TARGET_S, "met": (stop["stop_latency_s"] or 99) <= STOP_TARGET_S,
                           "loadavg": os.getloadavg()}
            print(f"stop on {stop_world} after 6 s: worker told after {stop['stop_acknowledged_s']} s, run controls "
                  f"back after {stop['stop_latency_s']} s", flush=True)
    return out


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
            "first_step_target_s": 2.0, "first_step_met": times[0] <= 2.0,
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
