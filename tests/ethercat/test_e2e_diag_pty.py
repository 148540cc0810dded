"""`cranecat diag` on the emulated slaves: each slave's firmware (host build) writes its diag
serial stream to a pty the emulator announces. The values `--once --json` shows are the ones
the input PDO carries at the same time (the same sensor sample), and the read-only requests
(?ID, ?STATUS, ?RATE) are answered by the firmware."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cranecat.pdo import codec, device_info

from .conftest import open_bus

pytestmark = pytest.mark.usefixtures("needs_netns")


def _diag(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "cranecat", "diag", *args], capture_output=True, text=True,
                          timeout=timeout)


class PdoRecorder(threading.Thread):
    """The master at ~1 ms: every input record it decodes, by sample_counter."""

    def __init__(self, bus):
        super().__init__(daemon=True)
        self.bus, self.stop = bus, threading.Event()
        self.by_sample: dict[int, dict] = {}
        self._tx = codec("input_slave", "tx")
        self._rx = {k: codec(k, "rx") for k in ("output_slave", "input_slave")}

    def run(self):
        heartbeat = 0
        while not self.stop.is_set():
            heartbeat = (heartbeat + 1) & 0xFFFF
            out = {"output_slave": self._rx["output_slave"].encode_fast({"heartbeat": heartbeat}),
                   "input_slave": self._rx["input_slave"].encode_fast({})}
            result = self.bus.exchange(out)
            data = result.inputs.get("input_slave")
            if data is not None:
                rec = self._tx.decode_fast(data)
                self.by_sample.setdefault(rec["sample_counter"], rec)
            time.sleep(0.0005)


def test_emulator_announces_one_pty_per_firmware(emulator):
    assert set(emulator.diag_ports) == {"output_slave", "input_slave"}
    for key, path in emulator.diag_ports.items():
        r = _diag("--port", path, "--identify", "--json")
        assert r.returncode == 0, r.stderr
        ident = json.loads(r.stdout)["identity"]
        info = device_info(key)
        assert ident["dev"] == key and ident["board"] == "host"
        assert int(ident["product"], 16) == info["product_code"] and int(ident["vendor"], 16) == info["vendor_id"]


def test_diag_once_json_shows_what_the_input_pdo_carries(make_emulator):
    emu = make_emulator("--scenario", "heave")          # a moving tilt: every sample differs
    bus = open_bus(emu, period_s=0.001, watchdog_ms=100)
    snaps = []
    try:
        bus.config()
        bus.request_op()
        recorder = PdoRecorder(bus)
        recorder.start()
        try:
            time.sleep(0.5)
            # The master cycles faster than the sensor loop, so it sees (nearly) every sample;
            # on a loaded host it may miss the one a VAL line shows: ask up to three times.
            for _ in range(3):
                r = _diag("--port", emu.diag_ports["input_slave"], "--once", "--json")
                assert r.returncode == 0, r.stderr
                snaps.append(json.loads(r.stdout))
                time.sleep(0.2)
                if snaps[-1]["values"]["sample_counter"] in recorder.by_sample:
                    break
        finally:
            recorder.stop.set()
            recorder.join(5)
    finally:
        bus.close()
    snap = snaps[-1]
    assert snap["device"] == "input_slave"
    assert snap["counters"]["bad_checksum"] == 0 and snap["counters"]["malformed"] == 0
    values = snap["values"]
    sample = values["sample_counter"]
    assert len(recorder.by_sample) > 100
    assert sample in recorder.by_sample, (sample, min(recorder.by_sample), max(recorder.by_sample))
    match = recorder.by_sample[sample]
    for name, value in match.items():
        if name not in values:
            continue                                      # bit sub-fields travel in their word
        got = values[name]
        if isinstance(value, float):
            assert abs(got - value) <= 0.5e-4 + 1e-6 * abs(value), (name, got, value)   # 4 decimals on the wire
        else:
            assert got == value, name
    assert values["tilt_deg"] != recorder.by_sample[min(recorder.by_sample)]["tilt_deg"]   # it moved


def test_rate_request_changes_the_firmware_val_rate(emulator, tmp_path):
    port = emulator.diag_ports["output_slave"]
    rows = {}
    for hz in (25, 5):
        out = tmp_path / f"rate{hz}.csv"
        r = _diag("--port", port, "--rate", str(hz), "--record", str(out), "--duration", "3")
        assert r.returncode == 0, r.stderr
        with open(out, newline="") as fh:
            stamps = [int(row["slave_ms"]) for row in csv.DictReader(fh)]
        # the VAL lines after the firmware answered ?RATE: their spacing in slave time
        steady = stamps[len(stamps) // 2:]
        rows[hz] = (steady[-1] - steady[0]) / max(1, len(steady) - 1)
    assert rows[25] == pytest.approx(40, abs=8) and rows[5] == pytest.approx(200, abs=30), rows


def test_no_diag_pty_and_stable_links(make_emulator, tmp_path):
    assert make_emulator("--no-diag-pty").diag_ports == {}
    links = tmp_path / "diag"
    emu = make_emulator("--diag-link-dir", str(links))
    for key, path in emu.diag_ports.items():
        assert (links / key).resolve() == Path(path).resolve()
    r = _diag("--port", str(links / "input_slave"), "--identify", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["identity"]["dev"] == "input_slave"
