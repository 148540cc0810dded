"""The page's server under abuse: 20 pages at once, pages closed mid-stream, malformed and
oversized messages, a wrong token. The loop keeps its period (from its own recording) and the
process ends normally."""
import asyncio
import json
import time

import aiohttp

from cranecat.cli.main import main as cranecat
from cranecat.ethercat.cyclic import percentile
from cranecat.record import read_recording

from .conftest import wait_until

TOKEN = "s3cret-token-for-tests"


async def _abuse(url: str, token: str) -> dict:
    ws_url = url.split("?")[0].replace("http", "ws") + "ws"
    result = {"rates": [], "errors": 0, "refused": []}
    async with aiohttp.ClientSession() as session:
        # A wrong or missing token: the page and the socket are refused.
        for query in ("", "?token=wrong"):
            async with session.get(url.split("?")[0] + query) as r:
                result["refused"].append(r.status)
            try:
                async with session.ws_connect(ws_url + query):
                    result["refused"].append("ws accepted")
            except aiohttp.WSServerHandshakeError as exc:
                result["refused"].append(exc.status)

        async def page(i: int):
            n, t0 = 0, time.monotonic()
            async with session.ws_connect(f"{ws_url}?token={token}") as ws:
                if i % 4 == 0:
                    for bad in ("not json", "[1, 2, 3]", '{"type": "switch"}', '{"type": "switch", "name": "heave", '
                                '"value": "on"}', '{"type": "switch", "name": "valves", "value": true}',
                                "[" * 2000 + "]" * 2000):
                        await ws.send_str(bad)
                    await ws.send_bytes(b"\x00\x01binary")
                async for msg in ws:
                    data = json.loads(msg.data)
                    if data["type"] == "error":
                        result["errors"] += 1
                    elif data["type"] == "snap":
                        n += 1
                    if time.monotonic() - t0 > 4.0:
                        break
                result["rates"].append(n / (time.monotonic() - t0))

        async def closer():
            # Opens and drops sockets without a close handshake, repeatedly.
            for _ in range(10):
                ws = await session.ws_connect(f"{ws_url}?token={token}")
                await ws.receive()
                ws._response.connection.transport.abort()
                await asyncio.sleep(0.05)

        async def oversized():
            async with session.ws_connect(f"{ws_url}?token={token}") as ws:
                await ws.send_str("x" * 100_000)
                msg = await ws.receive()
                while msg.type == aiohttp.WSMsgType.TEXT:       # snapshots sent before the server read it
                    msg = await ws.receive()
                result["oversized"] = (msg.type.name, ws.close_code)

        await asyncio.gather(*(page(i) for i in range(20)), closer(), oversized())
        async with session.get(url) as r:
            result["page_after"] = r.status
    return result


def test_twenty_pages_bad_messages_wrong_token_and_the_loop_keeps_its_period(station_factory):
    st = station_factory(["sim", "--scenario", "heave", "--duration", "14", "--hmi-token", TOKEN])
    assert TOKEN in st.url
    time.sleep(2.0)
    result = asyncio.run(_abuse(st.url, TOKEN))
    assert result["refused"] == [403, 403, 403, 403]
    assert result["page_after"] == 200
    assert len(result["rates"]) == 20 and min(result["rates"]) >= 20.0, result["rates"]
    assert result["errors"] >= 5 * 7 - 5                  # each bad message got an error reply
    assert result["oversized"][0] in ("CLOSE", "CLOSED", "CLOSING", "ERROR")     # that page is dropped
    assert st.alive()
    assert st.wait(60) == 0, "".join(st.stderr)
    rec = read_recording(st.record)
    assert rec.complete and rec.end_reason == "finished"
    periods = sorted(m["period_us"] / 1000 for m in rec.topic("/pdo/frames")[100:] if m["period_us"] is not None)
    # Paced at 10 ms: the median stays on the period; margins for a loaded 2-core host.
    assert abs(percentile(periods, 50) - 10.0) < 0.5
    assert percentile(periods, 99) < 25.0, percentile(periods, 99)
    assert sum(1 for p in periods if p > 20.0) < 0.02 * len(periods)


def test_the_page_reports_a_stopped_loop(station_factory):
    st = station_factory(["sim", "--scenario", "path", "--duration", "2"])
    seen = []

    async def watch():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(st.url.replace("http", "ws") + "ws") as ws:
                async for msg in ws:
                    if msg.type != aiohttp.WSMsgType.TEXT:
                        break
                    data = json.loads(msg.data)
                    if data["type"] == "snap":
                        seen.append((data["status"], data.get("stop_reason")))
                    if data["type"] == "snap" and data["status"] == "stopped":
                        # a switch after the stop is refused, not queued
                        await ws.send_str(json.dumps({"type": "switch", "name": "heave", "value": True}))
                        seen.append(json.loads((await ws.receive()).data)["type"])
                        return
    asyncio.run(watch())
    assert ("running", None) in seen
    assert ("stopped", "finished") in seen and seen[-1] == "error"
    assert st.wait(30) == 0


def test_port_in_use_is_a_clean_error(station_factory, tmp_path, capsys):
    st = station_factory(["sim", "--scenario", "path", "--duration", "6"])
    port = st.url.rsplit(":", 1)[1].strip("/")
    code = cranecat(["sim", "--scenario", "path", "--duration", "0.2", "--out", str(tmp_path), "--no-plots",
                     "--hmi", "--hmi-port", port])
    assert code == 1
    assert "cannot serve the operator page" in capsys.readouterr().err
    assert wait_until(lambda: not st.alive(), 30)
