"""The app's server and a Chromium page on it, for benchmarks/bench_app.py: start and stop a
Streamlit server of app/main.py on a free port, open a warm page as a class would find it, and read
processes' CPU seconds from /proc (a load-independent measure of work)."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
IDLE = "[data-testid='stApp'][data-test-script-state='notRunning']"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, home: str | None = None) -> tuple[subprocess.Popen, float]:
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


def stop_server(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc), a load-independent measure of work."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def tree_cpu(pid: int) -> tuple[float, float]:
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
    return cpu_seconds(pid), total


@contextlib.contextmanager
def warm_app_page(port: int):
    """A Chromium page on a fresh app server with Explore drawn and the engine warm-up done, as a
    class would find it; yields (page, server process) and closes both."""
    from playwright.sync_api import sync_playwright

    proc, _ = start_server(port)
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
        stop_server(proc)
