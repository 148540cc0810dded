"""The SII EEPROM interface (0x0500-0x050F) as SOEM drives it, on an injected clock."""
from __future__ import annotations

import struct

import pytest

from cranecat.emu import eeprom as ee
from cranecat.emu import registers as reg
from cranecat.emu.build import default_image_path
from cranecat.emu.eeprom import EepromTiming
from cranecat.emu.sii import SM_TYPE_INPUTS, SM_TYPE_OUTPUTS, process_data_sm, read_sii
from cranecat.esi.sii import SiiError, header_crc_ok, parse
from emu_helpers import make_bus

TIMING = EepromTiming(read_s=300e-6, write_s=3e-3, reload_s=1e-3)


def _status(bus, station):
    return struct.unpack("<H", bus.fprd(station, reg.EEPROM_CONTROL, 2)[0])[0]


def _command(bus, station, command, word_address):
    return bus.fpwr(station, reg.EEPROM_CONTROL, struct.pack("<HHH", command, word_address, 0))


def _read_words(bus, station, word_address):
    assert _command(bus, station, ee.CMD_READ, word_address) == 1
    bus.clock.advance(1e-3)
    assert not _status(bus, station) & ee.BUSY
    return bus.fprd(station, reg.EEPROM_DATA, 8)[0]


def test_status_advertises_8_byte_reads_and_two_address_bytes(bus):
    bus.assign_stations()
    status = _status(bus, 0x1001)
    assert status & ee.READ_8_BYTES and status & ee.TWO_ADDRESS_BYTES
    assert not status & (ee.BUSY | ee.CHECKSUM_ERROR | ee.ERROR_ACK_COMMAND)


def test_identity_words_read_back_through_the_interface(clock):
    bus = make_bus(clock, timing=TIMING)
    bus.assign_stations()
    for n, esc in enumerate(bus.segment.slaves):
        image = bytes(esc.image.data)
        info = parse(image)
        station = 0x1001 + n
        data = _read_words(bus, station, 0x08)
        vendor, product = struct.unpack("<II", data)
        assert (vendor, product) == (info.vendor_id, info.product_code)
        assert _read_words(bus, station, 0x40) == image[0x80:0x88]     # first category header


def test_busy_until_the_read_time_has_passed(clock):
    bus = make_bus(clock, timing=TIMING)
    bus.assign_stations()
    _command(bus, 0x1001, ee.CMD_READ, 0x0A)
    assert _status(bus, 0x1001) & ee.BUSY
    clock.advance(200e-6)
    assert _status(bus, 0x1001) & ee.BUSY
    _command(bus, 0x1001, ee.CMD_READ, 0x08)                 # ignored while busy
    clock.advance(150e-6)
    assert not _status(bus, 0x1001) & ee.BUSY
    product, = struct.unpack_from("<I", bus.fprd(0x1001, reg.EEPROM_DATA, 8)[0])
    assert product == parse(bytes(bus.segment.slaves[0].image.data)).product_code


def test_reads_past_the_image_wrap_like_the_4_kib_chip(bus):
    """A 24C32-class EEPROM acknowledges every address and ignores the bits above 4 KiB."""
    bus.assign_stations()
    image = bytes(bus.segment.slaves[0].image.data)
    assert _read_words(bus, 0x1001, 0x0800) == image[0:8]          # 4096-byte image: 2048 words
    assert not _status(bus, 0x1001) & ee.ERROR_ACK_COMMAND
    assert _read_words(bus, 0x1001, 0x07FE) == image[0x0FFC:0x1000] + image[0:4]   # rolls over
    assert _read_words(bus, 0x1001, 0x8808) == image[0x10:0x18]    # 16-bit byte address: wraps


def test_a_short_image_reads_erased_bytes_up_to_the_chip_size(clock, tmp_path):
    image = default_image_path("output_slave").read_bytes()[:0x400]
    path = tmp_path / "short.bin"
    path.write_bytes(image)
    bus = make_bus(clock, timing=TIMING, sii_paths={"output_slave": path})
    bus.assign_stations()
    assert _read_words(bus, 0x1001, 0x01FE) == image[0x3FC:0x400] + b"\xff" * 4
    assert _read_words(bus, 0x1001, 0x0600) == b"\xff" * 8
    assert _read_words(bus, 0x1001, 0x0800) == image[0:8]


def test_write_needs_write_enable_and_persists(tmp_path, clock):
    bus = make_bus(clock, timing=TIMING, eeprom_dir=tmp_path)
    bus.assign_stations()
    bus.fpwr(0x1002, reg.EEPROM_DATA, b"\xcd\xab")
    _command(bus, 0x1002, ee.CMD_WRITE, 0x07F0)                     # no write enable
    assert _status(bus, 0x1002) & ee.ERROR_WRITE_ENABLE
    _command(bus, 0x1002, ee.CMD_WRITE | ee.WRITE_ENABLE, 0x07F0)
    status = _status(bus, 0x1002)
    assert status & ee.BUSY and not status & ee.ERROR_WRITE_ENABLE
    clock.advance(2e-3)
    assert _status(bus, 0x1002) & ee.BUSY                          # EEPROM write cycle
    clock.advance(2e-3)
    assert not _status(bus, 0x1002) & ee.BUSY
    assert _read_words(bus, 0x1002, 0x07F0)[:2] == b"\xcd\xab"
    bus.emu.flush_eeproms()
    stored = (tmp_path / "input_slave.bin").read_bytes()
    assert stored[0x0FE0:0x0FE2] == b"\xcd\xab"
    assert len(stored) == 4096
    # a new emulator picks the persisted image up
    again = make_bus(clock, eeprom_dir=tmp_path)
    assert bytes(again.segment.slaves[1].image.data[0x0FE0:0x0FE2]) == b"\xcd\xab"


def test_config_area_loaded_at_power_on_and_crc_error_reported(clock, tmp_path):
    bus = make_bus(clock)
    image = default_image_path("output_slave").read_bytes()
    esc = bus.segment.slaves[0]
    assert esc.mem[reg.PDI_CONTROL:reg.PDI_CONTROL + 2] == image[0:2]
    assert esc.dl_status() & 0x0001                                     # PDI operational
    broken = bytearray(image)
    broken[14] ^= 0xFF
    assert not header_crc_ok(broken)
    path = tmp_path / "broken.bin"
    path.write_bytes(broken)
    bad = make_bus(clock, sii_paths={"output_slave": path})
    bad.assign_stations()
    assert _status(bad, 0x1001) & ee.CHECKSUM_ERROR
    assert not bad.segment.slaves[0].dl_status() & 0x0001


def test_process_data_sms_derived_from_the_sii():
    for key, (out_bytes, in_bytes) in {"output_slave": (14, 20), "input_slave": (2, 54)}.items():
        image = read_sii(default_image_path(key).read_bytes())
        outputs = process_data_sm(image, SM_TYPE_OUTPUTS)
        inputs = process_data_sm(image, SM_TYPE_INPUTS)
        assert (outputs.index, outputs.start, outputs.control, outputs.length) == (0, 0x1000, 0x64, out_bytes)
        assert (inputs.index, inputs.start, inputs.control, inputs.length) == (1, 0x1200, 0x20, in_bytes)
        assert process_data_sm(image, 1) is None                       # no mailbox SMs


def test_an_image_with_damaged_categories_still_comes_up(clock, tmp_path):
    image = bytearray(default_image_path("input_slave").read_bytes())
    last = parse(bytes(image)).categories[-1]
    struct.pack_into("<H", image, last.offset - 2, 0x7FFF)            # runs past the end now
    with pytest.raises(SiiError):
        parse(bytes(image))
    path = tmp_path / "damaged.bin"
    path.write_bytes(image)
    bus = make_bus(clock, sii_paths={"input_slave": path})
    esc = bus.segment.slaves[1]
    assert (esc.output_size, esc.input_size) == (2, 54)
    assert esc.dl_status() & 0x0001                                     # config area CRC still fine


def test_the_chip_size_follows_the_size_word():
    from cranecat.emu.sii import EepromImage
    image = default_image_path("output_slave").read_bytes()
    assert EepromImage(image).capacity == 4096
    el3255 = EepromImage(default_image_path("box_analog").read_bytes())     # size word 15: 2 KiB
    assert el3255.capacity == 2048 and el3255.read(0x0400, 4) == el3255.read(0, 4)
