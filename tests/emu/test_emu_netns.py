"""End to end: the unmodified SOEM master (pysoem) against `python -m cranecat.emu` on a
veth pair inside a network namespace created for this test session."""
from __future__ import annotations

import json
import os
import shutil
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
NS = f"ccemu{os.getpid() % 100000}"
MASTER_IF, EMU_IF = f"cem{os.getpid() % 100000}", f"ces{os.getpid() % 100000}"
CYCLES = 500


def _skip_reason() -> str | None:
    if os.geteuid() != 0:
        return "needs root (CAP_NET_ADMIN) to create a network namespace and veth pair"
    if shutil.which("ip") is None:
        return "iproute2 'ip' not installed"
    try:
        import pysoem  # noqa: F401
    except ImportError:
        return "pysoem not installed"
    probe = subprocess.run(["ip", "netns", "add", NS + "p"], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"cannot create a network namespace: {probe.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", NS + "p"], capture_output=True)
    return None


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


def _wait_link_up(names: tuple[str, ...], timeout_s: float = 10.0) -> None:
    """A fresh veth drops frames until the kernel's linkwatch marks it UP (up to ~1 s)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        states = [subprocess.run(["ip", "-n", NS, "-o", "link", "show", "dev", name],
                                 capture_output=True, text=True).stdout for name in names]
        if all("state UP" in state for state in states):
            return
        time.sleep(0.05)
    raise RuntimeError(f"veth pair in {NS} did not come up")


def _wait_ready(proc: subprocess.Popen, timeout_s: float = 30.0) -> str:
    """The README's readiness signal: the first stdout line `cranecat-emu ready ...`."""
    deadline = time.monotonic() + timeout_s
    buffer = b""
    while time.monotonic() < deadline and b"\n" not in buffer:
        readable, _, _ = select.select([proc.stdout], [], [], 0.1)
        if readable:
            chunk = os.read(proc.stdout.fileno(), 4096)
            if not chunk:
                break
            buffer += chunk
    if b"\n" not in buffer:
        proc.kill()
        raise RuntimeError(f"emulator did not report ready: {proc.stderr.read().decode()}")
    return buffer.decode().splitlines()[0]


@pytest.fixture(scope="module")
def netns_emulator(tmp_path_factory):
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    control = str(tmp_path_factory.mktemp("emu") / "ctl.sock")
    _ip("netns", "add", NS)
    try:
        _ip("-n", NS, "link", "add", MASTER_IF, "type", "veth", "peer", "name", EMU_IF)
        for name in ("lo", MASTER_IF, EMU_IF):
            _ip("-n", NS, "link", "set", name, "up")
        _wait_link_up((MASTER_IF, EMU_IF))
        proc = subprocess.Popen(["ip", "netns", "exec", NS, sys.executable, "-m", "cranecat.emu",
                                 "--iface", EMU_IF, "--segment", "bench", "--app", "plant", "--control", control],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            ready = _wait_ready(proc)
            yield {"proc": proc, "control": control, "ready": ready}
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    finally:
        subprocess.run(["ip", "netns", "del", NS], capture_output=True)


@pytest.fixture(scope="module")
def soem_run(netns_emulator):
    done = subprocess.run(["ip", "netns", "exec", NS, sys.executable, str(HERE / "pysoem_probe.py"),
                           MASTER_IF, netns_emulator["control"], str(CYCLES)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_ready_line(netns_emulator):
    assert netns_emulator["ready"].startswith(f"cranecat-emu ready iface={EMU_IF} slaves=2 pid=")


def test_config_init_finds_both_slaves_with_yaml_names_and_identities(soem_run):
    from cranecat.pdo import device_info
    assert soem_run["found"] == 2
    for slave, key in zip(soem_run["slaves"], ("output_slave", "input_slave")):
        info = device_info(key)
        assert slave["name"] == info["name"]
        assert (slave["vendor"], slave["product"], slave["revision"]) == (
            info["vendor_id"], info["product_code"], info["revision"])
    status = soem_run["emulator_status"]               # SOEM numbers stations 0x1000 + position
    assert "pos=0 key=output_slave" in status and "station=0x1001" in status and "station=0x1002" in status
    assert soem_run["eeprom_vendor"] == "9a070000"


def test_config_map_sizes_match_the_layout(soem_run):
    from cranecat.pdo import codec
    expected = [(codec(key, "rx").size, codec(key, "tx").size) for key in ("output_slave", "input_slave")]
    assert [tuple(s) for s in soem_run["sizes"]] == expected == [(14, 20), (2, 54)]
    assert soem_run["iomap"] == 90
    assert soem_run["safeop"] == 4


def test_segment_reaches_op_and_exchanges_lrw_with_wkc_3_per_slave(soem_run):
    from cranecat.pdo import codec
    assert soem_run["op"] == 8
    assert soem_run["expected_wkc"] == 6
    assert soem_run["wkcs"] == [6] * CYCLES
    out_tx = codec("output_slave", "tx").decode_fast(bytes.fromhex(soem_run["inputs"][0]))
    in_tx = codec("input_slave", "tx").decode_fast(bytes.fromhex(soem_run["inputs"][1]))
    assert out_tx["applied_slew"] == 400 and not out_tx["not_op"]      # model followed the master
    assert out_tx["heartbeat_echo"] > CYCLES - 20
    assert in_tx["sample_counter"] > 0


def test_unplugged_slave_stops_answering_and_returns(soem_run):
    assert soem_run["unplug"] == "ok unplugged 1"
    assert soem_run["wkcs_unplugged"] == [3] * 5           # only the output slave answers
    assert soem_run["states_unplugged"] == [8, 0]
    assert soem_run["plug"] == "ok plugged 1"
    assert soem_run["wkcs_plugged"] == [6] * 20
    assert soem_run["init"] == 1


RAW_RETRANSMIT = """
import socket, sys
from cranecat.emu import frame as fr
from cranecat.emu.control import send_command
sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x88A4))
sock.bind((sys.argv[1], 0x88A4))
sock.settimeout(0.02)              # SOEM retries after 2 ms; the emulator remembers 100 ms
request = fr.build_frame([(fr.BRD, 0xA5, 0x0130 << 16, bytes(2))])
send_command(sys.argv[2], "drop-replies 1")
sock.send(request)
try:
    sock.recv(2048)
    print("first reply arrived")
except socket.timeout:
    pass
sock.send(request)
print(fr.parse_reply(sock.recv(2048))[0][4])
print(send_command(sys.argv[2], "status").split(" | ")[0])
"""


def test_lost_reply_and_retransmission_over_the_wire(netns_emulator, soem_run):
    done = subprocess.run(["ip", "netns", "exec", NS, sys.executable, "-c", RAW_RETRANSMIT, MASTER_IF,
                           netns_emulator["control"]], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    wkc, counters = done.stdout.strip().splitlines()
    assert wkc == "2"
    assert "retransmissions=1" in counters and "lost_replies=1" in counters


RAW_LOCAL_MAC = """
import socket, sys
from cranecat.emu import frame as fr
sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x88A4))
sock.bind((sys.argv[1], 0x88A4))
sock.settimeout(1.0)
# 02:..: a locally administered (e.g. randomised) NIC address already has bit 0x02 set
request = fr.build_frame([(fr.BRD, 0x5A, 0x0000 << 16, bytes(2))], src=bytes([0x02, 0x11, 0x22, 0x33, 0x44, 0x55]))
sock.send(request)
reply = sock.recv(2048)
print(reply[6:12].hex(), fr.parse_reply(reply)[0][4])
"""


def test_a_master_with_a_locally_administered_source_mac_gets_replies(netns_emulator, soem_run):
    done = subprocess.run(["ip", "netns", "exec", NS, sys.executable, "-c", RAW_LOCAL_MAC, MASTER_IF],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    source, wkc = done.stdout.split()
    assert source == "021122334455"               # bit 0x02 was already set: unchanged
    slaves = int(netns_emulator["ready"].split("slaves=")[1].split()[0])
    assert int(wkc) == slaves                      # every slave read the broadcast


def test_sigusr1_unplugs_and_sigusr2_replugs_the_input_slave(netns_emulator, soem_run):
    from cranecat.emu.control import send_command
    proc, path = netns_emulator["proc"], netns_emulator["control"]

    def linked_after(signum) -> str:
        proc.send_signal(signum)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            status = next(part for part in send_command(path, "status").split(" | ") if "key=input_slave" in part)
            if ("linked=0" in status) == (signum == signal.SIGUSR1):
                return status
            time.sleep(0.02)
        return status

    assert "linked=0" in linked_after(signal.SIGUSR1)
    assert "linked=1" in linked_after(signal.SIGUSR2)


def test_sigterm_stops_the_emulator_cleanly(netns_emulator, soem_run):
    proc = netns_emulator["proc"]
    proc.send_signal(signal.SIGTERM)
    out, _err = proc.communicate(timeout=10)
    assert proc.returncode == 0
    assert b"cranecat-emu stopped frames=" in out
    assert not os.path.exists(netns_emulator["control"])
