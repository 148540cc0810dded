"""The operator page's web server: aiohttp on its own thread and event loop.

Hand-off with the control loop, both ways without locks the loop could wait on:
- loop -> page: Observer.cycle() stores a reference to the latest Cycle; the server's
  broadcast task (RATE_HZ) builds one JSON snapshot from it and sends it to every page;
- page -> loop: a switch message goes into the SwitchBoard's bounded queue, which the loop
  drains once per cycle (so it acts in the next cycle).
A slow, closed or misbehaving page costs the server, never the loop: sends time out and
drop that page, bad messages get an error reply, the page count and message size are capped.
"""
from __future__ import annotations

import asyncio
import hmac
import json
import threading
import time
from pathlib import Path
from typing import Any

from cranecat.errors import DeviceIOError

from cranecat.record.observer import Observer

from .commands import SwitchBoard
from .snapshot import SnapshotBuilder

RATE_HZ = 25                # snapshots per second to each page (the issue asks >= 20)
MAX_PAGES = 32
MAX_MESSAGE_BYTES = 4096
SEND_TIMEOUT_S = 1.0
STALL_S = 1.0               # no cycle for this long: the page says the loop is not running
STATIC = Path(__file__).with_name("static")
CONTENT_TYPES = {".html": "text/html", ".js": "application/javascript", ".css": "text/css",
                 ".png": "image/png", ".txt": "text/plain"}


class HmiError(DeviceIOError):
    """The operator page could not be served (port in use, address not available)."""


class HmiServer(Observer):
    """Observer of the loop (begin / cycle / end) and the aiohttp server of the page."""

    def __init__(self, board: SwitchBoard, host: str = "127.0.0.1", port: int = 8642,
                 token: str | None = None, rate_hz: float = RATE_HZ):
        self.board = board
        self.host = host
        self.port = port
        self.token = token
        self.rate_hz = rate_hz
        self.hooks = None
        self.latest = None              # the loop's latest Cycle (reference swap = the hand-off)
        self.stopped: str | None = None
        self.pages: set = set()
        self.stats = {"pages_served": 0, "sockets": 0, "bad_messages": 0, "refused": 0, "switches": 0,
                      "snapshots": 0, "dropped_pages": 0, "stopped_sent": 0}
        self._builder = SnapshotBuilder()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: str | None = None

    # -- Observer (loop thread: references only) --------------------------------------------
    def begin(self, hooks) -> None:
        self.hooks = hooks

    def cycle(self, cycle) -> None:
        self.latest = cycle

    def helper_threads(self) -> list[int]:
        return [self._thread.native_id] if self._thread is not None and self._thread.native_id else []

    def end(self, reason: str) -> None:
        self.stopped = reason

    # -- life cycle --------------------------------------------------------------------------
    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    def start(self) -> None:
        self._thread = threading.Thread(target=self._serve, name="cranecat-hmi", daemon=True)
        self._thread.start()
        self._ready.wait(15)
        if self._error or not self._ready.is_set():
            self._thread.join(2)
            raise HmiError(f"cannot serve the operator page on {self.host}:{self.port}: "
                           f"{self._error or 'server did not start'}")

    def flush_stopped(self, timeout_s: float = 2.0) -> None:
        """Wait until the open pages have been sent the 'stopped' status (a few snapshots)."""
        deadline = time.monotonic() + timeout_s
        start = self.stats["stopped_sent"]
        while self.pages and self.stats["stopped_sent"] < start + 3 and time.monotonic() < deadline:
            time.sleep(0.02)

    def close(self) -> None:
        loop = self._loop
        if loop is not None and self._thread is not None and self._thread.is_alive():
            loop.call_soon_threadsafe(loop.stop)
            self._thread.join(10)

    def _serve(self) -> None:
        from aiohttp import web

        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        app = web.Application(client_max_size=MAX_MESSAGE_BYTES)
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._socket)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/favicon.ico", self._no_icon)
        runner = web.AppRunner(app, access_log=None, handle_signals=False, shutdown_timeout=1.0)
        try:
            loop.run_until_complete(runner.setup())
            site = web.TCPSite(runner, self.host, self.port)
            loop.run_until_complete(site.start())
            server: Any = site._server
            self.port = server.sockets[0].getsockname()[1]
        except OSError as exc:
            self._error = exc.strerror or str(exc)
            self._ready.set()
            loop.run_until_complete(runner.cleanup())
            loop.close()
            return
        broadcast = loop.create_task(self._broadcast())
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            broadcast.cancel()
            for ws in list(self.pages):
                loop.run_until_complete(_quietly(ws.close(code=1001, message=b"loop process ends")))
            loop.run_until_complete(runner.cleanup())
            loop.close()

    # -- HTTP --------------------------------------------------------------------------------
    def _authorised(self, request) -> bool:
        if not self.token:
            return True
        given = request.query.get("token", "")
        return hmac.compare_digest(given.encode(), self.token.encode())

    async def _index(self, request):
        from aiohttp import web

        if not self._authorised(request):
            self.stats["refused"] += 1
            return web.Response(status=403, content_type="text/html", text=(
                "<!doctype html><title>cranecat: token required</title><h1>Token required</h1>"
                "<form><input name=token type=password autofocus> <button>open</button></form>"))
        self.stats["pages_served"] += 1
        return web.Response(body=(STATIC / "index.html").read_bytes(), content_type="text/html",
                            headers={"Cache-Control": "no-store"})

    async def _no_icon(self, request):
        from aiohttp import web

        return web.Response(status=204)

    async def _static(self, request):
        from aiohttp import web

        name = request.match_info["name"]
        path = STATIC / name
        if "/" in name or name.startswith(".") or not path.is_file():
            raise web.HTTPNotFound()
        return web.Response(body=path.read_bytes(),
                            content_type=CONTENT_TYPES.get(path.suffix, "application/octet-stream"))

    async def _socket(self, request):
        from aiohttp import WSMsgType, web

        if not self._authorised(request):
            self.stats["refused"] += 1
            return web.Response(status=403, text="wrong or missing token")
        if len(self.pages) >= MAX_PAGES:
            self.stats["refused"] += 1
            return web.Response(status=503, text=f"at most {MAX_PAGES} pages at once")
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=MAX_MESSAGE_BYTES)
        await ws.prepare(request)
        self.stats["sockets"] += 1
        self.pages.add(ws)
        try:
            if self.hooks is not None:
                await ws.send_str(json.dumps(self._builder.meta(self.hooks)))
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    reply = self._command(msg.data)
                    await ws.send_str(json.dumps(reply))
                elif msg.type == WSMsgType.BINARY:
                    self.stats["bad_messages"] += 1
                    await ws.send_str(json.dumps({"type": "error", "error": "binary messages are not understood"}))
        except (ConnectionError, asyncio.TimeoutError):
            pass
        finally:
            self.pages.discard(ws)
        return ws

    def _command(self, text: str) -> dict:
        """One page message: {"type": "switch", "name": ..., "value": true | false | null}."""
        try:
            msg = json.loads(text)
            if not isinstance(msg, dict) or msg.get("type") != "switch":
                raise ValueError('expected {"type": "switch", "name": ..., "value": ...}')
            if self.stopped is not None:
                raise ValueError(f"the loop has stopped ({self.stopped})")
            name, value = msg.get("name"), msg.get("value")
            if not isinstance(name, str):
                raise ValueError("switch name must be a string")
            if not self.board.submit(name, value):
                raise ValueError("too many switch changes queued; try again")
        except (ValueError, TypeError, RecursionError) as exc:
            self.stats["bad_messages"] += 1
            return {"type": "error", "error": str(exc)[:200]}
        self.stats["switches"] += 1
        return {"type": "ack", "name": name, "value": value}

    # -- snapshots ---------------------------------------------------------------------------
    def snapshot(self) -> dict:
        c = self.latest
        if self.stopped is not None:
            status = "stopped"
        elif c is None:
            status = "starting"
        elif time.time_ns() - c.wall_ns > STALL_S * 1e9:
            status = "stalled"
        else:
            status = "running"
        if self.hooks is None:
            return {"type": "snap", "status": status, "stop_reason": self.stopped}
        snap = self._builder.build(self.hooks, c, status, self.stopped)
        snap["server"] = {"pages": len(self.pages), "rate_hz": self.rate_hz, **self.stats}
        return snap

    async def _broadcast(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = time.monotonic()
        while True:
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
            if not self.pages:
                continue
            try:
                text = json.dumps(self.snapshot(), allow_nan=False)
            except (ValueError, TypeError, RuntimeError, IndexError, KeyError) as exc:
                text = json.dumps({"type": "error", "error": f"snapshot: {exc}"[:200]})
            self.stats["snapshots"] += 1
            stopped = self.stopped is not None
            await asyncio.gather(*(self._send(ws, text) for ws in list(self.pages)))
            if stopped:
                self.stats["stopped_sent"] += 1

    async def _send(self, ws, text: str) -> None:
        if ws.closed:
            self.pages.discard(ws)
            return
        try:
            await asyncio.wait_for(ws.send_str(text), SEND_TIMEOUT_S)
        except (ConnectionError, asyncio.TimeoutError, RuntimeError):
            self.stats["dropped_pages"] += 1
            self.pages.discard(ws)
            await _quietly(ws.close())


async def _quietly(coro) -> None:
    try:
        await asyncio.wait_for(coro, 1.0)
    except Exception:       # a page that is already gone
        pass
