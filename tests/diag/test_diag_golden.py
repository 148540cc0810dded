"""Shared test vectors: the firmware formatter (native googletest build) produces
tests/diag/golden/*.txt byte-for-byte, and the host parser decodes the same files.

The firmware suite is PlatformIO's (`pio test -e native -f test_diag`); the diag library is
also compiled for both AVR targets, warnings as errors. Regenerate the golden files after an
intended change:
    CC_DIAG_GOLDEN_WRITE=1 CC_DIAG_GOLDEN_DIR=$PWD/tests/diag/golden tools/env.sh pio test -e native -f test_diag
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cranecat.diag.monitor import Monitor
from cranecat.diag.parser import StreamParser
from cranecat.diag.protocol import PROTOCOL_VERSION, format_real, parse_real
from cranecat.diag.schema import schemas
from cranecat.pdo import device_info

REPO = Path(__file__).resolve().parents[2]
GOLDEN = REPO / "tests" / "diag" / "golden"
LIB = REPO / "firmware" / "lib"
DEVICES = ("input_slave", "output_slave")
STRICT = ["-std=gnu++11", "-Wall", "-Wextra", "-Wshadow", "-Wconversion", "-Werror"]
INCLUDES = [f"-I{LIB / d}" for d in ("diag", "hal", "pdo")]


def _pio_env(golden_dir: Path) -> dict[str, str]:
    """tools/env.sh's environment (venv, private PlatformIO core) with the golden dir set."""
    env = dict(os.environ, CC_DIAG_GOLDEN_DIR=str(golden_dir), PLATFORMIO_DISABLE_UPGRADE_CHECK="1",
               PLATFORMIO_SETTING_ENABLE_TELEMETRY="No", PLATFORMIO_NO_ANSI="1")
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.setdefault("PLATFORMIO_CORE_DIR", str(REPO / ".piocore"))
    env.pop("CC_DIAG_GOLDEN_WRITE", None)
    return env


def test_golden_mismatch_is_detected(tmp_path):
    """The firmware's diag suite (`pio test -e native`, the one firmware test build) compares
    its sessions with tests/diag/golden; a golden file with one wrong checksum must fail it.
    That the unchanged files pass is tests/firmware's `pio test -e native` run."""
    if not (REPO / ".piocore").is_dir():
        pytest.skip("offline PlatformIO core not provisioned (tools/setup.sh)")
    for d in DEVICES:
        data = (GOLDEN / f"{d}.txt").read_bytes()
        assert data.endswith(b"\r\n")
        (tmp_path / f"{d}.txt").write_bytes(data[:-4] + (b"00" if data[-4:-2] != b"00" else b"11") + b"\r\n")
    proc = subprocess.run([sys.executable, "-m", "platformio", "test", "-e", "native", "-f", "test_diag", "-v"],
                          cwd=REPO, env=_pio_env(tmp_path), capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    assert "input_slave.txt line" in out and "output_slave.txt line" in out and "differs" in out


@pytest.mark.parametrize("mcu", ["atmega2560", "atmega328p"])
def test_diag_lib_builds_warning_free_for_avr(mcu, tmp_path):
    if shutil.which("avr-g++") is None:
        pytest.skip("avr-g++ not installed (gcc-avr)")
    for src in sorted((LIB / "diag").glob("*.cpp")):
        proc = subprocess.run(["avr-g++", f"-mmcu={mcu}", "-Os", *STRICT, "-ffunction-sections",
                               "-fdata-sections", "-c", *INCLUDES, str(src),
                               "-o", str(tmp_path / (src.stem + ".o"))],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        # No libc formatting on AVR: the formatter does its own digits.
        nm = subprocess.run(["avr-nm", "-u", str(tmp_path / (src.stem + ".o"))],
                            capture_output=True, text=True)
        if nm.returncode == 0:
            assert not any(s in nm.stdout for s in ("printf", "dtostrf", "malloc", "__cxa_", "operator new"))


@pytest.mark.parametrize("device", DEVICES)
def test_host_parser_decodes_golden(device):
    data = (GOLDEN / f"{device}.txt").read_bytes()
    m = Monitor()
    lines = m.feed(data, now=0.0)
    c = m.counters
    assert c.lines == len(lines) == data.count(b"\r\n")
    for key in ("garbage_bytes", "truncated", "bad_checksum", "malformed", "overlong",
                "unknown_tag", "absurd", "unknown_field", "missing_field", "lost", "reboots"):
        assert getattr(c, key) == 0, key
    assert [l.seq for l in lines] == list(range(len(lines)))  # no drops in the golden session
    assert m.device == device

    ident = next(l for l in lines if l.tag == "ID")
    info = device_info(device)
    assert ident.fields["proto"] == str(PROTOCOL_VERSION)
    assert ident.fields["dev"] == device
    assert int(ident.fields["vendor"], 16) == info["vendor_id"]
    assert int(ident.fields["product"], 16) == info["product_code"]
    assert int(ident.fields["rev"], 16) == info["revision"]
    assert not m.warnings

    sch = schemas()[device]
    vals = [l for l in lines if l.tag == "VAL"]
    assert len(vals) > 10
    for v in vals:
        # Field list = generated layout, in YAML order: a YAML change flows through.
        assert tuple(v.keys) == sch.names
        for f in sch.fields:
            text = v.fields[f.name]
            value, plausible = f.parse(text)
            assert plausible, (f.name, text)
            if f.is_real:
                assert format_real(parse_real(text)) == text

    tags = {l.tag for l in lines}
    assert {"ID", "VAL", "EVT", "ESC", "STA", "RSP"} <= tags
    esc = [l.fields for l in lines if l.tag == "ESC"]
    assert [e["al"] for e in esc][:4] == ["init", "preop", "safeop", "op"]
    assert esc[2]["al_err"] == "1" and esc[2]["al_code"] == "0x001D"
    assert esc[-1]["wd"] == "expired"
    rsp = [l.fields for l in lines if l.tag == "RSP"]
    assert {"req": "rate", "res": "ok", "rate": "20"} in rsp
    assert {"req": "?", "res": "unknown"} in rsp
    assert {"req": "?", "res": "bad_checksum"} in rsp
    sta = [l.fields for l in lines if l.tag == "STA"]
    assert sta[-1]["rx_bad"] == "2" and sta[-1]["dropped"] == "0"


def test_golden_rate_changes_are_visible():
    """?RATE=20 at 1100 ms and ?RATE=4 at 2100 ms change the VAL spacing."""
    lines = StreamParser().feed((GOLDEN / "input_slave.txt").read_bytes())
    ms = [l.ms for l in lines if l.tag == "VAL"]
    gaps = {b - a for a, b in zip(ms, ms[1:])}
    assert {100, 50, 250} <= gaps


def test_input_slave_events_carry_i2c_kind():
    lines = StreamParser().feed((GOLDEN / "input_slave.txt").read_bytes())
    evts = [l.fields for l in lines if l.tag == "EVT"]
    assert {"src": "enc2", "state": "fail", "err": "addr_nack", "detail": "0"} in evts
    assert {"src": "i2c_bus", "state": "reinit", "err": "bus_stuck", "detail": "9"} in evts


def test_diag_lib_links_for_avr_without_ram_strings(tmp_path):
    if shutil.which("avr-g++") is None or shutil.which("avr-nm") is None:
        pytest.skip("avr-g++ not installed (gcc-avr)")
    elf = tmp_path / "diag.elf"
    srcs = [str(Path(__file__).with_name("avr_link_check.cpp"))] + \
        [str(p) for p in sorted((LIB / "diag").glob("*.cpp"))]
    proc = subprocess.run(["avr-g++", "-mmcu=atmega2560", "-Os", *STRICT, "-ffunction-sections",
                           "-fdata-sections", "-Wl,--gc-sections", *INCLUDES, *srcs, "-o", str(elf)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    nm = subprocess.run(["avr-nm", "-C", str(elf)], capture_output=True, text=True, check=True).stdout
    data_syms = [l.split(maxsplit=2)[2] for l in nm.splitlines()
                 if len(l.split()) == 3 and l.split()[1] in ("d", "D")]
    # Only the test program's own port object (vtable pointer) may be initialised RAM.
    assert [s for s in data_syms if not s.startswith(("__data", "_edata", "(anonymous namespace)::port"))] == []
