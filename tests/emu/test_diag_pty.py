"""The diag pty bridge (cranecat.emu.diag_pty) with a fake byte source / sink: bytes both
ways at any baud setting, never blocking, stale bytes dropped, and `cranecat diag` reading
the pty like a serial port."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import pytest
import serial

from cranecat.diag.protocol import format_line
from cranecat.emu.diag_pty import DiagPty


class FakeBytes:
    """A byte source the test fills and a sink that records."""

    def __init__(self):
        self.out = bytearray()
        self.received = bytearray()
        self.lock = threading.Lock()

    def push(self, data: bytes) -> None:
        with self.lock:
            self.out += data

    def source(self) -> bytes:
        with self.lock:
            data, self.out = bytes(self.out), bytearray()
        return data

    def sink(self, data: bytes) -> None:
        self.received += data


def _pump_until(bridge, cond, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        bridge.pump()
        if cond():
            return True
        time.sleep(0.002)
    return False


@pytest.mark.parametrize("baud", [115200, 9600])
def test_bytes_reach_the_tool_and_requests_reach_the_sink_at_any_baud(baud, tmp_path):
    fake = FakeBytes()
    with DiagPty(fake.source, fake.sink, link=tmp_path / "ttyEMU0") as bridge:
        assert os.path.islink(bridge.path) and os.readlink(bridge.path) == bridge.device
        port = serial.Serial(bridge.path, baud, timeout=0.5)
        try:
            fake.push(b"$ID,0,3,proto=1*00\r\n" * 3)
            got = bytearray()

            def have_all():
                got.extend(port.read(port.in_waiting or 0))
                return len(got) >= 60

            assert _pump_until(bridge, have_all)
            assert bytes(got) == b"$ID,0,3,proto=1*00\r\n" * 3
            port.write(b"?STATUS\r\n")
            assert _pump_until(bridge, lambda: fake.received == b"?STATUS\r\n")
            assert bridge.bytes_in == 9 and bridge.bytes_out == 60 and bridge.dropped_bytes == 0
        finally:
            port.close()
    assert not (tmp_path / "ttyEMU0").exists()


def test_pump_never_blocks_and_drops_what_nobody_reads(tmp_path):
    fake = FakeBytes()
    with DiagPty(fake.source, fake.sink, backlog_bytes=1024) as bridge:
        line = b"$VAL,1,2,x=1*00\r\n"
        worst = 0.0
        for _ in range(2000):                         # ~34 kB, nobody has the port open
            fake.push(line)
            t0 = time.perf_counter()
            bridge.pump()
            worst = max(worst, time.perf_counter() - t0)
        assert worst < 0.05
        assert bridge.dropped_bytes > 0
        assert bridge.bytes_out + bridge.dropped_bytes + len(bridge._pending) == 2000 * len(line)
        # A tool opening now gets recent bytes: at most the pty buffer + the backlog, not 34 kB.
        port = serial.Serial(bridge.device, 115200, timeout=0.2)
        try:
            fake.push(b"$NEW,9,9*00\r\n")
            got = bytearray()

            def new_line_seen():
                got.extend(port.read(port.in_waiting or 0))
                return got.endswith(b"$NEW,9,9*00\r\n")

            assert _pump_until(bridge, new_line_seen)
            assert len(got) < 2000 * len(line) // 4
        finally:
            port.close()


def test_the_tool_can_close_and_reopen_the_port(tmp_path):
    fake = FakeBytes()
    with DiagPty(fake.source, fake.sink) as bridge:
        for n in range(2):
            port = serial.Serial(bridge.path, 115200, timeout=0.2)
            request = f"?RATE={n}\r\n".encode()
            port.write(request)
            assert _pump_until(bridge, lambda request=request: fake.received.endswith(request))
            port.close()
            bridge.pump()                              # no EIO / hang-up after the close


class ScriptedSlave:
    """A fake byte source that speaks the diag protocol (host formatter): boot ID, VAL lines,
    answers ?ID / ?STATUS from what arrives on the sink. Stands in for the firmware here; the
    bridge is what is under test."""

    def __init__(self):
        self.seq, self.ms, self.out, self.rx = 0, 0, bytearray(), bytearray()
        self._line("ID", {"proto": 1, "dev": "output_slave", "board": "native", "fw": "0.1.0", "git": "x",
                          "vendor": "0x0000079A", "product": "0x0CC00002", "rev": "0x00010000",
                          "flags": "none", "rate": 10, "txq": 256})

    def _line(self, tag, fields):
        self.out += format_line(tag, self.seq, self.ms, fields)
        self.seq += 1

    def tick(self):
        self.ms += 100
        self._line("VAL", {"heartbeat_echo": self.seq, "applied_slew": 350, "applied_jib": 350,
                           "applied_rotator": 350, "applied_boom": 350, "applied_claw": 335,
                           "applied_telescope": 340, "status": 0, "pca_errors": 0, "pca_reinits": 0})

    def source(self):
        data, self.out = bytes(self.out), bytearray()
        return data

    def sink(self, data):
        self.rx += data
        while b"\n" in self.rx:
            req, _, rest = bytes(self.rx).partition(b"\n")
            self.rx = bytearray(rest)
            body = req.strip().split(b"*")[0].upper()
            if body == b"?ID":
                self._line("ID", {"proto": 1, "dev": "output_slave", "board": "native", "fw": "0.1.0",
                                  "git": "x", "vendor": "0x0000079A", "product": "0x0CC00002",
                                  "rev": "0x00010000", "flags": "none", "rate": 10, "txq": 256})
            elif body == b"?STATUS":
                self._line("STA", {"win_ms": 1000, "cps": 1000, "worst_us": 900, "avg_us": 500, "i2c_us": 0,
                                   "i2c_pct": 0, "i2c_errors": 0, "dropped": 0, "rx_bad": 0, "txq_hw": 80,
                                   "rate": 10})


def test_cranecat_diag_once_json_reads_the_pty(tmp_path):
    slave = ScriptedSlave()
    stop = threading.Event()
    with DiagPty(slave.source, slave.sink, link=tmp_path / "ttyEMU1") as bridge:
        def run():
            n = 0
            while not stop.is_set():
                n += 1
                if n % 50 == 0:
                    slave.tick()
                bridge.pump()
                time.sleep(0.002)

        t = threading.Thread(target=run, daemon=True)
        t.start()
        try:
            r = subprocess.run([sys.executable, "-m", "cranecat", "diag", "--port", bridge.path, "--once", "--json",
                                "--timeout", "10"], capture_output=True, text=True, timeout=60)
        finally:
            stop.set()
            t.join(5)
    assert r.returncode == 0, r.stdout + r.stderr
    snap = json.loads(r.stdout)
    assert snap["device"] == "output_slave", snap
    assert snap["identity"]["dev"] == "output_slave" and snap["identity"]["product"] == "0x0CC00002"
    assert snap["values"]["applied_claw"] == 335
    assert snap["stats"]["cps"] == 1000
    assert snap["counters"]["bad_checksum"] == 0 and snap["counters"]["truncated"] == 0
