"""`cranecat eeprom` refuses bad sizes, paths and counts before any bus traffic: one line on
stderr, no traceback, the exit code of the cranecat.errors table (2 = input)."""
from __future__ import annotations

import pytest

from cranecat.cli.main import main as cranecat
from cranecat.ethercat import eeprom as sii
from cranecat.ethercat import expected_segment

IFACE = "nonexistent0"   # never opened: every case is refused first


def _image(n: int | None = None) -> bytes:
    data = sii.default_image_path(expected_segment()[0]).read_bytes()
    return data if n is None else (data + bytes(max(0, n - len(data))))[:n]


def _run(capsys, *argv):
    code = cranecat(list(argv))
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "Traceback" not in captured.err + captured.out
    assert err.startswith("cranecat: error: ") and "\n" not in err, err
    assert "verify ok" not in captured.out
    return code, err


@pytest.fixture
def generated():
    if not sii.default_image_path(expected_segment()[0]).exists():
        pytest.skip("esi/generated not built (cranecat gen)")


@pytest.mark.usefixtures("generated")
@pytest.mark.parametrize("action", ["write", "verify"])
@pytest.mark.parametrize("size, message", [
    (0, "shorter than the SII header"),
    (10, "shorter than the SII header"),
    (100, "shorter than the SII header"),
    (2048, "shorter than the EEPROM (4096 bytes)"),
    (4095, "size must be even"),
    (4098, "does not fit the slave's EEPROM of 4096 bytes"),
    (1 << 20, "does not fit the slave's EEPROM of 4096 bytes"),
])
def test_image_sizes_are_checked_against_the_eeprom(tmp_path, capsys, action, size, message):
    path = tmp_path / "image.bin"
    path.write_bytes(_image(size))
    code, err = _run(capsys, "eeprom", action, "--iface", IFACE, "--slave", "1", str(path))
    assert code == 2 and message in err


@pytest.mark.usefixtures("generated")
def test_too_large_image_is_refused_even_with_force(tmp_path, capsys):
    path = tmp_path / "big.bin"
    path.write_bytes(_image(1 << 20))
    code, err = _run(capsys, "eeprom", "write", "--force", "--iface", IFACE, "--slave", "1", str(path))
    assert code == 2 and "does not fit" in err


def test_image_that_is_a_directory(tmp_path, capsys):
    code, err = _run(capsys, "eeprom", "verify", "--iface", IFACE, "--slave", "1", str(tmp_path))
    assert code == 2 and "is a directory" in err


@pytest.mark.parametrize("nbytes", ["-5", "0", "3", "8192", "100000"])
def test_read_byte_count_is_validated(capsys, nbytes):
    code, err = _run(capsys, "eeprom", "read", "--iface", IFACE, "--slave", "1", "--bytes", nbytes)
    assert code == 2 and f"--bytes {nbytes}: give an even count from 2 to the EEPROM's 4096 bytes" in err


def test_read_into_a_directory_is_refused_up_front(tmp_path, capsys):
    code, err = _run(capsys, "eeprom", "read", "--iface", IFACE, "--slave", "1", str(tmp_path))
    assert code == 1 and "is a directory" in err


def test_slave_position_counts_from_one(capsys):
    code, err = _run(capsys, "eeprom", "read", "--iface", IFACE, "--slave", "0")
    assert code == 2 and "--slave must be 1 or more" in err
