"""SII EEPROM write -> read -> verify through SOEM against the emulated LAN9252s."""
from __future__ import annotations

import subprocess
import sys

import pytest

from cranecat.ethercat import eeprom as sii
from cranecat.ethercat import expected_segment

pytestmark = pytest.mark.usefixtures("needs_netns")


def test_write_read_verify_round_trip_through_soem(emulator, bus_factory):
    bus = bus_factory(emulator)
    found = bus.scan()
    slave = bus.slave(1)
    original = sii.read_sii(slave)
    assert len(original) == 4096
    assert sii.image_identity(original).product_code == found[1].product_code == 0x0CC00001
    # A new serial number (words 0x0E/0x0F) and a changed vendor-specific tail word.
    changed = bytearray(original)
    changed[0x1C:0x20] = (0x12345678).to_bytes(4, "little")
    changed[4094:4096] = b"\x5a\xa5"
    progress = []
    written = sii.write_sii(slave, bytes(changed), lambda d, t: progress.append(d), current=original)
    assert written == sum(a != b for a, b in zip(
        [original[i:i + 2] for i in range(0, 4096, 2)], [changed[i:i + 2] for i in range(0, 4096, 2)]))
    assert progress[-1] == 4096
    assert sii.read_sii(slave) == bytes(changed)
    assert sii.verify_sii(slave, bytes(changed)) == []
    assert sii.verify_sii(slave, original) == [0x0E, 0x0F, 2047]
    # Restore, and the EEPROM equals the generated image again.
    sii.write_sii(slave, original, current=bytes(changed))
    assert sii.verify_sii(slave, original) == []


def _cli_in_namespace(emu, *args):
    cmd = [*emu.segment.exec_prefix(), sys.executable, "-m", "cranecat", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_cli_eeprom_write_then_verify_with_generated_image(emulator, tmp_path):
    exp = expected_segment()[0]
    image = sii.default_image_path(exp)
    if not image.exists():
        pytest.skip(f"{image} not generated yet (cranecat gen)")
    saved = tmp_path / "out.bin"
    r = _cli_in_namespace(emulator, "eeprom", "read", "--iface", emulator.iface, "--slave", "1", str(saved), "--quiet")
    assert r.returncode == 0, r.stderr
    assert saved.read_bytes() == image.read_bytes()
    r = _cli_in_namespace(emulator, "eeprom", "write", "--iface", emulator.iface, "--slave", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "wrote 0 word(s)" in r.stdout and "verify ok: 4096 bytes identical" in r.stdout
    r = _cli_in_namespace(emulator, "scan", "--iface", emulator.iface, "--segment", "bench")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "segment matches esi/slaves.yaml" in r.stdout
    assert "inputs 20 B, outputs 14 B" in r.stdout and "inputs 54 B, outputs 2 B" in r.stdout
