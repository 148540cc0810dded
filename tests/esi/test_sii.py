"""SII images: legacy byte-identity, parse-back of every category, CRC, errors."""
from __future__ import annotations

import struct

import pytest

from cranecat.esi import sii

from .conftest import REFERENCE


def test_crc8_of_seed_header_is_0x22():
    # bytes 0..13 of both seed images; the reference tool wrote 0x22 at offset 14
    header = bytes.fromhex("8003006EFF00FF000000") + bytes(4)
    assert sii.crc8(header) == 0x22
    assert sii.crc8(b"") == 0xFF


@pytest.mark.parametrize("name", ["INPUT_SLAVE", "OUTPUT_SLAVE"])
def test_legacy_profile_reproduces_reference_image_byte_for_byte(legacy, name):
    device = next(d for d in legacy.devices if d.name == name)
    reference = (REFERENCE / f"{name}.bin").read_bytes()
    image = sii.encode(legacy, device)
    assert len(image) == len(reference) == 4096
    if image != reference:
        first = next(i for i, (a, b) in enumerate(zip(image, reference)) if a != b)
        pytest.fail(f"first difference at byte {first:#x}: {image[first]:#04x} != {reference[first]:#04x}")


def test_reference_input_image_parses_to_seed_facts():
    img = sii.parse((REFERENCE / "INPUT_SLAVE.bin").read_bytes())
    assert img.crc_ok and img.crc == 0x22
    assert (img.vendor_id, img.product_code, img.revision) == (0x079A, 0xDEADBEEF, 1)
    assert (img.size_word, img.version, img.eeprom_bytes) == (0x1F, 1, 4096)
    assert img.category_types() == [10, 30, 40, 41, 50, 60]
    assert [e.name for e in img.txpdo[0].entries] == [
        "encoder1Rad", "encoder2Rad", "encoder3Rad", "TelescopeDistance_mm", "xRotDeg", "yRotDeg", "mpuCalibrated"]
    assert img.txpdo[0].bit_len == 25 * 8
    assert [(o.name, o.assign_activate, o.sync0_cycle_factor, o.shift_time_sync0) for o in img.dc] == [
        ("SM_Sync or Async", 0, 0, 0), ("DC_Sync", 0x300, 1, 2000200000)]
    out = sii.parse((REFERENCE / "OUTPUT_SLAVE.bin").read_bytes())
    assert out.category_types() == [10, 30, 40, 41, 51, 60]
    assert [(e.index, e.subindex, e.data_type, e.bit_len) for e in out.rxpdo[0].entries] == [
        (5, i, 0x06, 16) for i in range(1, 7)]


@pytest.mark.parametrize("key", ["input_slave", "output_slave"])
def test_generated_image_parses_back_in_every_category(segment, key):
    dev = segment.device(key)
    image = sii.encode(segment, dev)
    img = sii.parse(image)
    # header, identity, size/version words
    assert img.crc_ok
    assert img.config_data == dev.config_data + bytes(14 - len(dev.config_data))
    assert (img.vendor_id, img.product_code, img.revision, img.serial) == (
        0x0000079A, dev.product_code, dev.revision, 0)
    assert img.mailbox_protocol == 0 and img.standard_mailbox == (0, 0, 0, 0)
    assert (img.size_word, img.version) == (4096 * 8 // 1024 - 1, 1)
    assert img.category_types() == [10, 30, 40, 41, 50, 51]
    # strings + general
    g = img.general
    assert img.string(g.name_idx) == img.string(g.order_idx) == dev.name
    assert img.string(g.group_idx) == "cranecat"
    assert img.string(g.group_name_idx) == "cranecat crane I/O"
    assert g.physical_port == 0x0011 and g.coe_details == 0 and g.current_on_ebus == 0
    # FMMU + SyncM
    assert img.fmmu == [1, 2]
    assert [(s.start, s.length, s.control, s.enable, s.type) for s in img.syncm] == [
        (0x1000, dev.pdos["rx"].size, 0x64, 1, 3), (0x1200, dev.pdos["tx"].size, 0x20, 1, 4)]
    # PDOs: every wire entry, gaps included, and the bit total equals the PDO size
    for parsed, direction, sm in ((img.txpdo, "tx", 1), (img.rxpdo, "rx", 0)):
        pdo = dev.pdos[direction]
        assert len(parsed) == 1
        p = parsed[0]
        assert (p.index, p.sm, p.name, p.flags) == (pdo.index, sm, pdo.name, 0x0011)
        assert p.bit_len == pdo.size * 8
        expect = [(w.index, w.subindex, w.name, w.type.coe_code if w.type else 0, w.bit_len)
                  for w in pdo.wire_entries()]
        assert [(e.index, e.subindex, e.name, e.data_type, e.bit_len) for e in p.entries] == expect
    assert img.dc == []
    # end marker, then only 0xFF padding
    assert struct.unpack_from("<H", image, img.end_offset - 2)[0] == 0xFFFF
    assert set(image[img.end_offset:]) == {0xFF}


def test_status_word_expands_to_bits_and_one_gap(segment):
    wire = segment.device("output_slave").pdos["tx"].wire_entries()
    status = wire[7:14]
    assert [(w.name, w.bit_len, w.type.name if w.type else None) for w in status] == [
        ("forced_neutral", 1, "BOOL"), ("not_op", 1, "BOOL"), ("watchdog_expired", 1, "BOOL"),
        ("heartbeat_lost", 1, "BOOL"), ("pca_fault", 1, "BOOL"), ("clamped", 1, "BOOL"), ("", 10, None)]
    assert [w.subindex for w in wire if not w.is_gap] == list(range(1, 16))


def test_health_word_gaps_sit_between_fields(segment):
    wire = segment.device("input_slave").pdos["tx"].wire_entries()
    health = wire[9:21]
    assert [(w.name, w.bit_len) for w in health] == [
        ("enc1_ok", 1), ("enc2_ok", 1), ("enc3_ok", 1), ("tof_ok", 1), ("imu_ok", 1), ("zero_valid", 1),
        ("tof_fresh", 1), ("", 1), ("enc1_magnet", 2), ("enc2_magnet", 2), ("enc3_magnet", 2), ("", 2)]


@pytest.mark.parametrize("damage, message", [
    (lambda b: b[:100], "shorter than the SII header"),
    (lambda b: b[:0x80] + b"\x0a\x00\xff\x7f" + b[0x84:], "runs past the image"),
    (lambda b: b[:0x80] + b"\x0a\x00\x01\x00\x05\x00" + b"\x00" * (len(b) - 0x86), "truncated"),
])
def test_damaged_images_raise_sii_error(segment, damage, message):
    image = sii.encode(segment, segment.device("input_slave"))
    with pytest.raises(sii.SiiError, match=message):
        sii.parse(damage(image))


def test_header_crc_ok(segment):
    image = bytearray(sii.encode(segment, segment.device("output_slave")))
    assert sii.header_crc_ok(image) and sii.header_crc_ok(bytes(image[:15]))
    assert image[14] == sii.crc8(bytes(image[:14]))
    image[14] ^= 0xFF
    assert not sii.header_crc_ok(image)
    assert not sii.header_crc_ok(bytes(14))          # no CRC byte at all


def test_category_names_include_types_the_encoder_does_not_write():
    assert sii.SiiCategory(sii.CAT_STRINGS, 0x84, 1).name == "Strings"
    assert [sii.SiiCategory(t, 0x84, 1).name for t in (20, 42, 43, 0x0123)] == [
        "DataTypes", "FMMUX", "SyncUnit", "0x0123"]


@pytest.mark.parametrize("key", ["input_slave", "output_slave"])
def test_lenient_parse_equals_strict_parse_of_a_valid_image(segment, key):
    image = sii.encode(segment, segment.device(key))
    assert sii.parse(image, lenient=True) == sii.parse(image)
    for name in ("INPUT_SLAVE.bin", "OUTPUT_SLAVE.bin"):
        ref = (REFERENCE / name).read_bytes()
        assert sii.parse(ref, lenient=True) == sii.parse(ref)


def test_lenient_parse_keeps_what_a_damaged_image_still_holds(segment):
    image = sii.encode(segment, segment.device("input_slave"))
    strict = sii.parse(image)
    cats = {c.type: c for c in strict.categories}
    syncm, txpdo = cats[sii.CAT_SYNCM], cats[sii.CAT_TXPDO]
    # no end marker: the walk stops at the end of the image
    cut = sii.parse(image[:strict.end_offset - 2], lenient=True)
    assert cut.category_types() == strict.category_types() and cut.end_offset == 0
    assert cut.syncm == strict.syncm and cut.txpdo == strict.txpdo
    # TxPDO cut inside an entry: the PDO keeps the entries that fit, its names resolve
    half = sii.parse(image[:txpdo.offset + 8 + 3 * 8 + 5], lenient=True)
    assert [e.name for e in half.txpdo[0].entries] == [e.name for e in strict.txpdo[0].entries[:3]]
    # a category running past the end keeps the bytes that are there
    longer = bytearray(image)
    struct.pack_into("<H", longer, syncm.offset - 2, 0x7FFF)
    assert sii.parse(bytes(longer), lenient=True).syncm[:2] == strict.syncm
    # type 0 ends the walk; bit 15 of the type is ignored
    zero = bytearray(image)
    struct.pack_into("<H", zero, syncm.offset - 4, 0)
    assert sii.parse(bytes(zero), lenient=True).category_types() == [10, 30, 40]
    vendor = bytearray(image)
    struct.pack_into("<H", vendor, syncm.offset - 4, 0x8000 | sii.CAT_SYNCM)
    assert sii.parse(bytes(vendor), lenient=True).syncm == strict.syncm
    # a Strings category whose last string runs past its end keeps what is there
    strings = bytearray(image)
    pos = cats[sii.CAT_STRINGS].offset + 1 + sum(1 + len(t) for t in strict.strings[:-1])
    strings[pos] = 255
    with pytest.raises(sii.SiiError, match="Strings category truncated"):
        sii.parse(bytes(strings))
    loose = sii.parse(bytes(strings), lenient=True)
    assert loose.strings[:-1] == strict.strings[:-1] and loose.strings[-1].startswith(strict.strings[-1])
    # a string index outside the Strings category names ""
    names = bytearray(image)
    names[txpdo.offset + 8 + 3] = 200                    # first TxPDO entry's name index
    with pytest.raises(sii.SiiError, match="outside"):
        sii.parse(bytes(names))
    assert sii.parse(bytes(names), lenient=True).txpdo[0].entries[0].name == ""
    # a General category too short to hold its fields is left out
    short_general = image[:0x80] + struct.pack("<HH", sii.CAT_GENERAL, 2) + bytes(4) + b"\xff\xff"
    with pytest.raises(sii.SiiError, match="General category too short"):
        sii.parse(short_general)
    loose = sii.parse(short_general, lenient=True)
    assert loose.general is None and loose.category_types() == [sii.CAT_GENERAL]
    # a header cut short reads as 0xFF; shorter than the identity words still raises
    head = sii.parse(image[:0x20], lenient=True)
    assert (head.vendor_id, head.product_code, head.size_word, head.categories) == (
        strict.vendor_id, strict.product_code, 0xFFFF, [])
    with pytest.raises(sii.SiiError, match="shorter than the SII header"):
        sii.parse(image[:0x1F], lenient=True)


@pytest.mark.parametrize("damage", [
    lambda b: b[:0x80] + b"\x0a\x00\xff\x7f" + b[0x84:],
    lambda b: b[:0x80] + b"\x0a\x00\x01\x00\x05\x00" + b"\x00" * (len(b) - 0x86),
])
def test_lenient_parse_does_not_raise_where_strict_parse_does(segment, damage):
    image = damage(sii.encode(segment, segment.device("input_slave")))
    with pytest.raises(sii.SiiError):
        sii.parse(image)
    assert sii.parse(image, lenient=True).vendor_id == 0x079A


def test_string_default_for_an_index_outside_the_strings():
    img = sii.parse((REFERENCE / "INPUT_SLAVE.bin").read_bytes())
    assert img.string(0) == "" and img.string(1, "?") == img.strings[0]
    assert img.string(len(img.strings) + 1, "?") == "?"
    with pytest.raises(sii.SiiError, match="outside"):
        img.string(len(img.strings) + 1)


def test_eeprom_overflow_is_reported(segment):
    from dataclasses import replace
    small = replace(segment, eeprom_bytes=256)
    with pytest.raises(sii.SiiError, match="EEPROM holds 256"):
        sii.encode(small, small.device("input_slave"))
