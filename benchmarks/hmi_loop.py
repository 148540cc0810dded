"""Does the operator page cost the control loop its period? p99 with and without pages open.

The paced in-process loop (heave scenario, 10 ms, recorder on, as `cranecat sim --hmi`)
runs once per case, its thread at SCHED_FIFO 40 (when root) under steady_gc like `cranecat
run` / `demo`; the recorder and web threads stay at normal priority. Every cycle period is
kept and the distribution printed:

    none      recorder only, no web server
    server    recorder + web server, no page open
    page      + one headless Chromium showing the page (if chromium + chromedriver exist)
    20 pages  + 20 WebSocket clients (another process) reading every snapshot

    tools/env.sh python benchmarks/hmi_loop.py [--seconds 20] [--no-browser]

Ratios are p99 / p99 of `server` (page open vs closed). The machine is shared: run it twice.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cranecat.ethercat.cyclic import percentile
from cranecat.realtime import fifo_priority, steady_gc
from cranecat.hmi.commands import SwitchBoard
from cranecat.hmi.server import HmiServer
from cranecat.record import LoopHooks, Observer, Recorder
from cranecat.sim.runner import simulate


FIFO = 40                   # the loop thread's priority, like `cranecat demo`


class Periods(Observer):
    def __init__(self):
        self.values = []

    def cycle(self, cycle) -> None:
        if cycle.period_s == cycle.period_s:
            self.values.append(cycle.period_s * 1e3)


def ws_clients(url: str, n: int, seconds: float) -> subprocess.Popen:
    """n WebSocket pages in another process (their work must not share the loop's GIL)."""
    return subprocess.Popen([sys.executable, __file__, "--clients", url, str(n), str(seconds)],
                            stdout=subprocess.PIPE, text=True)


def _clients_main(url: str, n: int, seconds: float) -> None:
    import aiohttp

    counts = [0] * n

    async def one(session, i):
        async with session.ws_connect(url) as ws:
            t0 = time.monotonic()
            async for msg in ws:
                json.loads(msg.data)
                counts[i] += 1
                if time.monotonic() - t0 > seconds:
                    return

    async def main():
        async with aiohttp.ClientSession() as session:
            await asyncio.gather(*(one(session, i) for i in range(n)), return_exceptions=True)

    asyncio.run(main())
    print(sum(counts) / n / seconds)


def browser(url: str):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,1250", "--disable-dev-shm-usage"):
        opts.add_argument(a)
    opts.binary_location = shutil.which("chromium")
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)


def run_case(name: str, seconds: float, server: bool, pages: int, use_browser: bool, tmp: Path) -> dict:
    periods = Periods()
    observers = [Recorder(tmp / f"{name.replace(' ', '_')}.mcap"), periods]
    board = SwitchBoard()
    srv = None
    if server:
        srv = HmiServer(board, port=0)
        srv.start()
        observers.append(srv)
    hooks = LoopHooks(observers, board)
    driver = None
    clients = None
    if use_browser:
        driver = browser(srv.url)
        driver.get(srv.url)
    if pages:
        clients = ws_clients(srv.url.replace("http", "ws") + "ws", pages, seconds - 1.0)
        time.sleep(1.0)
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)       # as cranecat.hmi.station does
    try:
        # As `cranecat run` / `demo` run their loop: SCHED_FIFO (when root) and steady_gc.
        with fifo_priority(FIFO), steady_gc():
            simulate("heave", "cranecat", duration_s=seconds, hooks=hooks, realtime=True)
    finally:
        sys.setswitchinterval(switch)
        hooks.stop("finished")
        rate = float(clients.communicate(timeout=30)[0]) if clients is not None else None
        shown = None
        if driver is not None:
            shown = driver.find_element("id", "k").text
            driver.quit()
        if srv is not None:
            srv.close()
    v = sorted(periods.values[50:])       # skip the start (imports, first page load)
    return {"name": name, "n": len(v), "p50": percentile(v, 50), "p99": percentile(v, 99),
            "p999": percentile(v, 99.9), "max": v[-1],
            "late_1ms": sum(1 for x in v if x > 11.0), "ws_msgs_per_s": rate,
            "page_cycle": shown}


def main() -> int:
    if len(sys.argv) == 5 and sys.argv[1] == "--clients":
        _clients_main(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    have_browser = not args.no_browser and shutil.which("chromium") and shutil.which("chromedriver")
    tmp = Path(tempfile.mkdtemp(prefix="hmi_loop_"))
    cases = [("none", False, 0, False), ("server", True, 0, False)]
    if have_browser:
        cases.append(("page", True, 0, True))
    cases.append(("20 pages", True, 20, False))
    results = []
    for name, server, pages, use_browser in cases:
        t0 = time.perf_counter()
        results.append(run_case(name, args.seconds, server, pages, use_browser, tmp))
        print(f"  ({name}: {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    base = next(r for r in results if r["name"] == "server")["p99"]
    print(f"hmi_loop: paced in-process loop, period 10 ms, {args.seconds:g} s per case, recorder on")
    print(f"{'case':10} {'cycles':>7} {'p50 ms':>8} {'p99 ms':>8} {'p99.9 ms':>9} {'max ms':>8} {'>11 ms':>7} "
          f"{'p99/server':>11} {'msgs/s/page':>12}")
    for r in results:
        rate = f"{r['ws_msgs_per_s']:.1f}" if r["ws_msgs_per_s"] is not None else "-"
        print(f"{r['name']:10} {r['n']:7d} {r['p50']:8.3f} {r['p99']:8.3f} {r['p999']:9.3f} {r['max']:8.3f} "
              f"{r['late_1ms']:7d} {r['p99'] / base:11.3f} {rate:>12}")
    if not have_browser:
        print("(no chromium/chromedriver: the one-page case was skipped)")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
