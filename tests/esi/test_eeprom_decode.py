"""`cranecat eeprom decode / dump` on the generated images and on the seed's Easy Configurator
images: identities and every PDO entry checked against esi/slaves.yaml / the legacy profile."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from cranecat.cli.main import main as cranecat
from cranecat.esi import sii

from .conftest import REFERENCE, REPO

SHARED = Path("/work/shared/reference/uiademocrane")
GENERATED = REPO / "esi" / "generated"


def _decode(capsys, path: Path) -> tuple[int, dict]:
    code = cranecat(["eeprom", "decode", "--json", str(path)])
    return code, json.loads(capsys.readouterr().out)


def _assert_matches_device(rep: dict, segment, device) -> None:
    h = rep["header"]
    assert h["crc"]["ok"] and h["crc"]["stored"] == h["crc"]["computed"]
    assert int(h["vendor_id"], 16) == segment.vendor_id
    assert int(h["product_code"], 16) == device.product_code
    assert int(h["revision"], 16) == device.revision
    assert rep["general"]["name"] == device.name
    assert len(rep["syncm"]) >= 1
    for direction, key in (("tx", "txpdo"), ("rx", "rxpdo")):
        if direction not in device.pdos:
            assert rep[key] == []
            continue
        pdo = device.pdos[direction]
        (got,) = rep[key]
        assert int(got["index"], 16) == pdo.index and got["name"] == pdo.name and got["sm"] == pdo.sm
        want = pdo.wire_entries()
        assert len(got["entries"]) == len(want)
        bit = 0
        for g, w in zip(got["entries"], want):
            assert (int(g["index"], 16), g["subindex"], g["bit_len"], g["bit_offset"]) == \
                (w.index, w.subindex, w.bit_len, bit), (g, w)
            assert g["gap"] == w.is_gap
            if not w.is_gap:
                assert (g["name"], g["type"]) == (w.name, w.type.name)
            bit += w.bit_len
        assert got["bit_len"] == 8 * pdo.size


@pytest.mark.parametrize("key", ["output_slave", "input_slave"])
def test_generated_image_decodes_to_the_yaml(key, segment, capsys):
    device = segment.device(key)
    code, rep = _decode(capsys, GENERATED / f"{device.name}.bin")
    assert code == 0
    _assert_matches_device(rep, segment, device)


@pytest.mark.parametrize("folder", [REFERENCE, SHARED], ids=["tests-reference", "shared-reference"])
@pytest.mark.parametrize("key", ["output_slave", "input_slave"])
def test_easy_configurator_image_decodes_to_the_legacy_profile(folder, key, legacy, capsys):
    device = legacy.device(key)
    path = folder / f"{device.name}.bin"
    if not path.exists():
        pytest.skip(f"{path} not present on this machine")
    code, rep = _decode(capsys, path)
    assert code == 0
    _assert_matches_device(rep, legacy, device)
    assert int(rep["header"]["product_code"], 16) == 0xDEADBEEF      # the seed's shared identity


def test_readable_decode_names_every_entry_with_its_offset(capsys):
    assert cranecat(["eeprom", "decode", str(GENERATED / "CRANECAT_INPUT.bin")]) == 0
    out = capsys.readouterr().out
    assert "header CRC    0x22 (ok)" in out
    assert "product 0x0CC00001" in out
    assert "36.6  0x6000:10       tof_fresh                BOOL     1 bit" in out
    assert "53.0  0x6000:1C       command_result           USINT    8 bit" in out
    assert "SM1  start 0x1200  length  54  control 0x20  enable 1  Inputs" in out


def test_bad_crc_is_reported_and_exits_1(tmp_path, capsys):
    image = bytearray((GENERATED / "CRANECAT_OUTPUT.bin").read_bytes())
    image[2] ^= 0x01                                  # config area changed, CRC not
    path = tmp_path / "bad.bin"
    path.write_bytes(bytes(image))
    code, rep = _decode(capsys, path)
    assert code == 1
    assert rep["header"]["crc"]["ok"] is False
    assert rep["header"]["crc"]["computed"] == f"0x{sii.crc8(bytes(image[:14])):02X}" != rep["header"]["crc"]["stored"]


def test_truncated_image_is_a_one_line_input_error(tmp_path, capsys):
    path = tmp_path / "cut.bin"
    path.write_bytes((GENERATED / "CRANECAT_OUTPUT.bin").read_bytes()[:0x100])
    assert cranecat(["eeprom", "decode", str(path)]) == 2
    err = capsys.readouterr().err
    assert "is not a valid SII image" in err and "Traceback" not in err and err.count("\n") == 1


def test_file_and_iface_together_is_a_usage_error(capsys):
    assert cranecat(["eeprom", "decode", "x.bin", "--iface", "eth9", "--slave", "1"]) == 2
    assert "either an image FILE or --iface" in capsys.readouterr().err


def test_dump_shows_word_addresses_and_little_endian_words(capsys):
    assert cranecat(["eeprom", "dump", "--bytes", "144",
                     str(GENERATED / "CRANECAT_OUTPUT.bin")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith(": 144 bytes")
    assert lines[1].startswith("0x0000: 0380 6E00 00FF 00FF 0000 0000 0000 0022")
    assert lines[2].startswith("0x0008: 079A 0000 0002 0CC0 0000 0001 0000 0000")     # vendor, product, rev
    assert lines[9].startswith("0x0040: 000A 00B1 ")                                  # Strings, 0xB1 words
    assert len(lines) == 1 + 144 // 16
