"""Serial side: pty pairs with a fake slave, pyserial loop://, reconnect after the pty
closes and reopens, port auto-detection, wrong-baud probing, recorder, CLI."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import serial

from cranecat.diag.link import PortCandidate, SerialLink, find_ports, probe_baud
from cranecat.diag.monitor import Monitor
from cranecat.diag.protocol import format_line, format_request, parse_line
from cranecat.diag.recorder import Recorder, events_path
from cranecat.diag.schema import schemas
from cranecat.diag.session import DiagSession
from diag_fake_slave import FakeSlave, PtyPair, golden_lines

REPO = Path(__file__).resolve().parents[2]
WAIT = 20.0   # generous upper bound for waiting on the fake slave; never asserted as timing


def wait_until(session: DiagSession, pred, timeout: float = WAIT) -> bool:
    return session.wait_for(pred, timeout)


@pytest.fixture
def pair(tmp_path):
    p = PtyPair(tmp_path / "ttyFAKE0")
    yield p
    p.unplug()


def run_cli(*args, timeout=60):
    env = dict(os.environ, PYTHONPATH=str(REPO / "host"), COLUMNS="160")
    return subprocess.run([sys.executable, "-m", "cranecat", "diag", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=str(REPO))


# ---------------------------------------------------------------------- pty replay

def test_pty_replay_of_golden_stream(pair):
    slave = FakeSlave(pair, "input_slave")
    link = SerialLink(pair.path, 115200)
    session = DiagSession(link)
    assert link.connect()
    slave.start()
    try:
        assert wait_until(session, lambda m: m.counters.lines >= 60)
    finally:
        slave.stop()
        session.close()
    m = session.monitor
    golden_val = [l for l in golden_lines("input_slave") if l.startswith(b"$VAL")]
    assert m.device == "input_slave"
    assert m.identity["product"] == "0x0CC00001"
    assert m.counters.bad_checksum == 0 and m.counters.truncated == 0 and m.counters.absurd == 0
    assert m.counters.lost == 0
    assert set(m.values) == set(schemas()["input_slave"].names)
    assert len(golden_val) > 10
    assert any(e.get("err") == "addr_nack" for e in m.events)


def test_pty_corrupted_stream_is_counted(pair):
    lines = golden_lines("output_slave")
    script = [b"\xfe\xff\x00garbage"]
    for i, line in enumerate(lines):
        if i % 10 == 3:
            script.append(line[:-4] + b"00\r\n" if line[-4:-2] != b"00" else line[:-4] + b"11\r\n")
        elif i % 10 == 6:
            script.append(line[: len(line) // 2])            # truncated, next '$' resyncs
        elif i % 10 == 8:
            orig = parse_line(line)
            script.append(format_line("XYZ", orig.seq, orig.ms, {"a": "1"}))
        else:
            script.append(line)
    last = parse_line(lines[-1])
    script.append(format_line("VAL", last.seq + 1, last.ms + 1, {"heartbeat_echo": "70000", "status": "x"}))
    slave = FakeSlave(pair, "output_slave", script=script, follow_up=False)
    session = DiagSession(SerialLink(pair.path, 115200))
    assert session.link.connect()      # open first: opening a port flushes its input
    slave.start()
    try:
        assert wait_until(session, lambda m: m.counters.absurd >= 2)
    finally:
        slave.stop()
        session.close()
    c = session.monitor.counters
    n_bad = sum(1 for i in range(len(lines)) if i % 10 == 3)
    n_trunc = sum(1 for i in range(len(lines)) if i % 10 == 6)
    assert c.bad_checksum == n_bad
    assert c.truncated == n_trunc
    assert c.unknown_tag >= 1
    assert c.garbage_bytes >= len(b"\xfe\xff\x00garbage")
    assert c.absurd == 2        # heartbeat_echo out of UINT range, status not a number
    # Each rejected line leaves a gap in seq; unknown-tag lines keep their numbers.
    assert c.lost == n_bad + n_trunc
    assert c.reboots == 0
    assert c.missing_field == 8  # the absurd VAL line lacks the other 8 output_slave fields


def test_reconnect_after_pty_closes_and_reopens(pair):
    link = SerialLink(pair.path, 115200, retry_s=0.05)
    session = DiagSession(link, requests=("RATE=20",))
    slave = FakeSlave(pair, "input_slave")
    slave.start()
    try:
        assert wait_until(session, lambda m: "sample_counter" in m.values and slave.requests)
        assert link.state == "connected" and link.connects == 1
        first_requests = list(slave.requests)
        slave.stop()
        pair.unplug()                                       # USB cable out
        assert wait_until(session, lambda m: link.state == "disconnected")
        assert link.disconnects == 1
        for _ in range(5):                                  # nothing there: keeps trying, no crash
            session.pump()
        pair.plug()                                         # back in (same path, new pty)
        slave = FakeSlave(pair, "input_slave")
        slave.start()
        before = session.monitor.counters.lines
        assert wait_until(session, lambda m: link.connects == 2 and m.counters.lines > before + 5)
        assert wait_until(session, lambda m: len(slave.requests) >= 1)
    finally:
        slave.stop()
        session.close()
    assert first_requests and first_requests[0].startswith(b"?RATE=20")
    assert slave.requests[0].startswith(b"?RATE=20")    # re-sent after the replug
    assert any("disconnected" in w for w in session.monitor.warnings)


def test_loop_url_roundtrip():
    link = SerialLink("loop://", 115200)
    session = DiagSession(link)
    assert link.connect()
    raw = b"".join(golden_lines("output_slave")[:20])
    for i in range(0, len(raw), 97):
        link.write(raw[i:i + 97])
    assert wait_until(session, lambda m: m.counters.lines >= 20)
    session.close()
    assert session.monitor.device == "output_slave"
    assert session.monitor.counters.lines == 20


def test_requests_are_read_only_and_checksummed():
    link = SerialLink("loop://", 115200)
    assert link.connect()
    assert link.request("ID")
    echoed = link.ser.read(64)
    assert echoed == format_request("ID", with_checksum=True)
    link.close()


# ---------------------------------------------------------------------- detection / baud

def _port(device, vid, pid, sn=None, desc=""):
    return SimpleNamespace(device=device, vid=vid, pid=pid, serial_number=sn, description=desc)


def test_find_ports_by_vid_pid():
    ports = [_port("/dev/ttyS0", None, None), _port("/dev/ttyUSB0", 0x0403, 0x6001, "FT1"),
             _port("/dev/ttyUSB1", 0x1A86, 0x7523), _port("/dev/ttyUSB2", 0x1A86, 0x5523),
             _port("/dev/ttyACM1", 0x2341, 0x0042, "MEGA"), _port("/dev/ttyACM0", 0x2341, 0x0043),
             _port("/dev/ttyX", 0x1234, 0x5678)]
    found = find_ports(lambda: ports)
    assert [c.device for c in found] == ["/dev/ttyACM0", "/dev/ttyACM1", "/dev/ttyUSB1", "/dev/ttyUSB0"]
    assert found[0].label == "Arduino" and found[2].label == "CH340" and found[3].label == "FTDI"


def test_autodetected_link_follows_replug_to_new_name():
    names = [[PortCandidate("/dev/ttyACM0", "Arduino", 0x2341, 0x42, "SN1", "")],
             [PortCandidate("/dev/ttyACM3", "Arduino", 0x2341, 0x42, "SN9", ""),
              PortCandidate("/dev/ttyACM1", "Arduino", 0x2341, 0x42, "SN1", "")]]
    opened = []

    def opener(dev, baud):
        opened.append(dev)
        return serial.serial_for_url("loop://", baudrate=baud, timeout=0.01)

    link = SerialLink(None, 115200, opener=opener, finder=lambda: names[min(len(opened), 1)])
    assert link.connect() and link.device == "/dev/ttyACM0"
    link.disconnect("unplugged")
    assert link.connect() and link.device == "/dev/ttyACM1"   # same serial number wins
    link.close()


class _FakeBaudPort:
    def __init__(self, baud, good_baud, seed=False):
        self.baud, self.good, self.seed = baud, good_baud, seed
        self.sent = b""

    def write(self, data):
        self.sent += data

    def read(self, n):
        if self.baud != self.good:
            return bytes([0xF0, 0x0F, 0xE6, 0x80]) * 8
        if self.seed:
            return b"EncoderValue: 0.120.341.02412.00-1.203.40\n"
        return golden_lines("input_slave")[0]

    def close(self):
        pass


def _fake_clock():
    t = [0.0]

    def clock():
        t[0] += 0.1
        return t[0]
    return clock


def test_probe_baud_finds_diag_rate():
    found = probe_baud(lambda b: _FakeBaudPort(b, 57600), clock=_fake_clock())
    assert found == (57600, "diag")


def test_probe_baud_recognises_seed_firmware():
    found = probe_baud(lambda b: _FakeBaudPort(b, 9600, seed=True), clock=_fake_clock())
    assert found == (9600, "seed")


def test_probe_baud_nothing():
    assert probe_baud(lambda b: _FakeBaudPort(b, -1), clock=_fake_clock()) is None


# ---------------------------------------------------------------------- recorder

def test_recorder_csv_and_jsonl(tmp_path):
    rec = Recorder(tmp_path / "run.csv", wall_clock=lambda: 1000.0)
    m = Monitor()
    rec.attach(m)
    m.feed(b"".join(golden_lines("input_slave")), now=0.0)
    rec.note("disconnected", {"detail": "test"})
    rec.close()
    rows = list(csv.reader(open(tmp_path / "run.csv")))
    header = rows[0]
    sch = schemas()["input_slave"]
    assert header[:4] == ["host_time", "slave_ms", "seq", "device"]
    assert header[4:4 + len(sch.names)] == list(sch.names)
    assert "health.enc1_ok" in header
    n_val = sum(1 for l in golden_lines("input_slave") if l.startswith(b"$VAL"))
    assert len(rows) == 1 + n_val
    assert all(r[3] == "input_slave" for r in rows[1:])
    events = [json.loads(l) for l in open(events_path(tmp_path / "run.csv"))]
    assert {e["tag"] for e in events} >= {"ID", "EVT", "ESC", "STA", "RSP", "HOST"}
    assert events[-1] == {"host_time": 1000.0, "tag": "HOST", "kind": "disconnected", "detail": "test"}


# ---------------------------------------------------------------------- CLI

def test_cli_once_json(pair):
    slave = FakeSlave(pair, "input_slave")
    slave.start()
    try:
        proc = run_cli("--port", pair.path, "--once", "--json", "--timeout", str(WAIT))
    finally:
        slave.stop()
    assert proc.returncode == 0, proc.stderr
    snap = json.loads(proc.stdout)
    assert snap["device"] == "input_slave"
    assert set(snap["values"]) == set(schemas()["input_slave"].names)
    assert snap["units"]["encoder1_rad"] == "rad"
    assert snap["counters"]["bad_checksum"] == 0
    assert any(r.startswith(b"?STATUS") for r in slave.requests)


def test_cli_identify_json(pair):
    slave = FakeSlave(pair, "output_slave", script=[])
    slave.start()
    try:
        proc = run_cli("--port", pair.path, "--identify", "--json", "--timeout", str(WAIT))
    finally:
        slave.stop()
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["identity"]["dev"] == "output_slave"
    assert out["identity"]["product"] == "0x0CC00002"
    assert slave.requests[0].split(b"*")[0] == b"?ID"


def test_cli_record(pair, tmp_path):
    slave = FakeSlave(pair, "output_slave")
    slave.start()
    try:
        proc = run_cli("--port", pair.path, "--once", "--json", "--record", str(tmp_path / "r.csv"),
                       "--timeout", str(WAIT))
    finally:
        slave.stop()
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.reader(open(tmp_path / "r.csv")))
    assert rows[0][4] == "heartbeat_echo" and len(rows) >= 2
    assert (tmp_path / "r.events.jsonl").exists()


def test_cli_seed_firmware_is_named(pair):
    slave = FakeSlave(pair, "input_slave", script=[b"EncoderValue: 0.120.341.02412.00-1.203.40\n"],
                      follow_up=False, repeat_script=True)
    slave.start()
    try:
        proc = run_cli("--port", pair.path, "--once", "--timeout", "2")
    finally:
        slave.stop()
    assert proc.returncode == 1
    assert "seed firmware" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("args,msg", [
    (("--json",), "--json needs --once or --identify"),
    (("--once", "--identify"), "either --once or --identify"),
    (("--rate", "99", "--port", "loop://"), "--rate must be 0..50"),
    (("--port", "/nonexistent/tty", "--once", "--timeout", "1"), "cannot open"),
])
def test_cli_user_errors_have_no_traceback(args, msg):
    proc = run_cli(*args)
    assert proc.returncode != 0
    assert msg in proc.stderr
    assert "Traceback" not in proc.stderr


def test_requests_resent_after_boot_id(pair):
    """Opening the port resets an Arduino; requests sent during its boot are lost, so they
    are sent again when the boot ID line arrives (once)."""
    link = SerialLink(pair.path, 115200)
    session = DiagSession(link, requests=("RATE=5",))
    assert link.connect()
    slave = FakeSlave(pair, "input_slave")      # its script starts with the boot ID line
    slave.start()
    try:
        assert wait_until(session, lambda m: bool(m.identity) and len(slave.requests) >= 2)
        for _ in range(20):
            session.pump()
    finally:
        slave.stop()
        session.close()
    rate_requests = [r for r in slave.requests if r.startswith(b"?RATE=5")]
    assert len(rate_requests) == 2


def test_session_probe_suggests_the_right_baud(monkeypatch):
    import cranecat.diag.session as session_mod

    monkeypatch.setattr(session_mod, "open_port", lambda dev, baud, timeout=0.1: _FakeBaudPort(baud, 57600))
    link = SerialLink("loop://", 115200)
    session = DiagSession(link)
    assert link.connect()
    session.monitor.feed(bytes([0xF0, 0x0F, 0xE6, 0x80]) * 40)   # garbage at 115200
    assert session.monitor.baud_suspect
    assert session.probe(listen_s=0.3) == (57600, "diag")
    assert any("--baud 57600" in w for w in session.monitor.warnings)
    assert session.probe_done
    assert link.state == "disconnected"          # the probe released the port ...
    assert wait_until(session, lambda m: link.state == "connected", timeout=5)   # ... and it comes back
    session.close()
