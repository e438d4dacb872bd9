"""Run to end in the app against the same run in plain Python, for benchmarks/bench_app.py: each
world's classroom preset clicked through in Chromium (wall time to the finished page, the panels'
redraws, Stop's latency, the server's and the worker's CPU) beside a fresh process that steps the
same configuration with no page at all."""

from __future__ import annotations

import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from app_server import IDLE, tree_cpu as _tree_cpu, warm_app_page as _warm_app_page

REPO = Path(__file__).resolve().parent.parent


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


def pick_world(page, choice: str) -> None:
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


def _run_button_enabled(page) -> bool:
    b = page.get_by_role("button", name="Run to end")
    return b.count() > 0 and b.first.is_enabled()


def _app_run(page, world: str, cap_s: float, stop_after_s: float | None, server_pid: int) -> dict:
    """Run to end in the browser: wall time to the finished page, panel redraw intervals, Stop latency,
    and the server's own CPU seconds during the run beside its worker's."""
    import re
    pick_world(page, LIVE_WORLDS[world])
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
            pick_world(page, LIVE_WORLDS[stop_world])
            stop = _app_run(page, stop_world, 600.0, 6.0, proc.pid)
            out["stop"] = {"world": stop_world, "after_s": 6.0, "latency_s": stop["stop_latency_s"],
                           "acknowledged_s": stop["stop_acknowledged_s"],
                           "target_s": STOP_TARGET_S, "met": (stop["stop_latency_s"] or 99) <= STOP_TARGET_S,
                           "loadavg": os.getloadavg()}
            print(f"stop on {stop_world} after 6 s: worker told after {stop['stop_acknowledged_s']} s, run controls "
                  f"back after {stop['stop_latency_s']} s", flush=True)
    return out


