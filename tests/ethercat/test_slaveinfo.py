"""cranecat.ethercat.slaveinfo on a fake SOEM slave: registers and SII served from memory,
so offsets, mailbox / object-dictionary handling and the YAML comparison run without a bus."""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import pysoem

from cranecat.cli.scan import _print_detail
from cranecat.ethercat.slaveinfo import mapping_problems, read_esc_info, read_od, read_sii_info

REPO = Path(__file__).resolve().parents[2]
IMAGE = (REPO / "esi" / "generated" / "CRANECAT_INPUT.bin").read_bytes()


@dataclass
class FakeSub:
    name: bytes
    data_type: int
    bit_length: int
    obj_access: int


@dataclass
class FakeObject:
    index: int
    object_code: int
    data_type: int
    name: bytes
    entries: list = field(default_factory=list)


class FakeSlave:
    """The pysoem CdefSlave calls slaveinfo makes: eeprom_read, _fprd, od."""

    def __init__(self, image: bytes, od=None):
        self.name, self.man, self.id, self.rev = "CRANECAT_INPUT", 0x79A, 0x0CC00001, 0x00010000
        self.state, self.al_status = 4, 0
        self.image = image
        self.mem = bytearray(0x1000)
        self.reads = 0
        self._od = od
        struct.pack_into("<BH", self.mem, 0x0007, 0x0F, 0x0004)               # 2 MII ports, DC (32 bit)
        struct.pack_into("<H", self.mem, 0x0110, 0x0010 | 0x0200 | 0x0400)     # port 0 link + com, port 1 closed
        self.mem[0x0301] = 3                                                    # 3 RX errors on port 0
        self.mem[0x0310] = 1                                                    # one lost link on port 0
        struct.pack_into("<HHBBBB", self.mem, 0x0800, 0x1000, 2, 0x64, 0, 1, 0)
        struct.pack_into("<HHBBBB", self.mem, 0x0808, 0x1200, 54, 0x20, 0, 1, 0)
        struct.pack_into("<IHBBHBBB", self.mem, 0x0600, 14, 2, 0, 7, 0x1000, 0, 2, 1)
        struct.pack_into("<IHBBHBBB", self.mem, 0x0610, 36, 54, 0, 7, 0x1200, 0, 1, 1)

    def sdo_read(self, index, sub):
        raise pysoem.SdoError(2, index, sub, 0x06020000, "object does not exist")

    def eeprom_read(self, word):
        self.reads += 1
        return self.image[2 * word:2 * word + 4]

    def _fprd(self, address, size, timeout_us):
        return bytes(self.mem[address:address + size])

    @property
    def od(self):
        if isinstance(self._od, Exception):
            raise self._od
        return self._od


def _info(slave):
    info, image = read_sii_info(slave, 1)
    read_esc_info(info, slave, image, mapped=True)
    return info


def test_entries_sit_at_fmmu_start_plus_their_bit_position():
    slave = FakeSlave(IMAGE)
    info = _info(slave)
    by_name = {e.name: e for e in info.entries}
    assert (by_name["command"].image_bit, by_name["command_seq"].image_bit) == (14 * 8, 15 * 8)
    assert by_name["sample_counter"].image_bit == 36 * 8 and by_name["sample_counter"].record_bit == 0
    assert by_name["enc2_magnet"].image_bit == (36 + 37) * 8 + 2 and by_name["enc2_magnet"].bit_len == 2
    assert mapping_problems("slave 2", "input_slave", info) == []
    # The SII is read through its end marker only (0x1BA words of a 2048-word EEPROM).
    assert slave.reads * 4 < 0x1C0 * 2 + 8


def test_ports_counters_and_dc_come_from_the_registers():
    info = _info(FakeSlave(IMAGE))
    assert info.dc_supported and info.dc_64bit is False
    assert [(p.kind, p.link, p.loop_closed, p.communication) for p in info.ports[:2]] == [
        ("MII", True, False, True), ("MII", False, True, False)]
    assert info.errors.rx_error == [3, 0, 0, 0] and info.errors.lost_link == [1, 0, 0, 0]
    assert info.errors.total == 4


def test_no_mailbox_slave_is_not_asked_for_its_object_dictionary(capsys):
    slave = FakeSlave(IMAGE, od=AssertionError("must not be called"))
    info = _info(slave)
    read_od(info, slave)
    assert info.od is None and info.mailbox == "no mailbox" and info.notes == []
    _print_detail(info.to_json())
    assert "mailbox   no mailbox" in capsys.readouterr().out


def _with_coe_mailbox(image: bytes) -> bytes:
    data = bytearray(image)
    struct.pack_into("<HHHH", data, 0x30, 0x1000, 128, 0x1080, 128)    # standard mailbox out / in
    struct.pack_into("<H", data, 0x38, 0x0004)                            # CoE
    return bytes(data)


def test_coe_slave_lists_its_object_dictionary(capsys):
    od = [FakeObject(0x1000, 7, 0x0007, b"Device type"),
          FakeObject(0x1018, 9, 0x0000, b"Identity", [FakeSub(b"Number of entries", 0x0005, 8, 0x07),
                                                       FakeSub(b"Vendor ID", 0x0007, 32, 0x07)])]
    slave = FakeSlave(_with_coe_mailbox(IMAGE), od=od)
    info = _info(slave)
    read_od(info, slave)
    assert info.has_coe and info.mailbox == "CoE out 0x1000+128 in 0x1080+128"
    assert [(o.index, o.name) for o in info.od] == [(0x1000, "Device type"), (0x1018, "Identity")]
    assert info.od[1].subentries[1] == {"subindex": 1, "name": "Vendor ID", "type": "UDINT",
                                        "bit_len": 32, "access": "0x0007"}
    _print_detail(info.to_json())
    out = capsys.readouterr().out
    assert "CoE OD    2 object(s)" in out and "0x1018  Identity" in out
    assert ":01  Vendor ID                    UDINT   32 bit  access 0x0007" in out


def test_object_dictionary_error_is_a_note():
    slave = FakeSlave(_with_coe_mailbox(IMAGE), od=pysoem.SdoInfoError("SDO info: abort 0x06010000"))
    info = _info(slave)
    read_od(info, slave)
    assert info.od is None and info.notes == [
        "no SDO information (SDO info: abort 0x06010000); standard objects read by SDO upload"]


def test_wrong_type_missing_and_extra_entries_are_one_line_each():
    info = _info(FakeSlave(IMAGE))
    tof = next(e for e in info.entries if e.name == "tof_mm")
    tof.type = "DINT"
    info.entries = [e for e in info.entries if e.name != "cycle_us"]
    extra = next(e for e in info.entries if e.name == "imu_errors")
    extra.name = "imu_faults"
    assert mapping_problems("slave 2 (X)", "input_slave", info) == [
        "slave 2 (X): inputs entry 'tof_mm' is DINT (32 bit), the YAML says REAL (32 bit)",
        "slave 2 (X): inputs entry 'imu_errors' (UINT at 46.0) is not mapped",
        "slave 2 (X): inputs entry 'cycle_us' (UINT at 50.0) is not mapped",
        "slave 2 (X): inputs entry 'imu_faults' (0x6000:18) is mapped but not in the YAML",
    ]


class NoSdoInfoSlave(FakeSlave):
    """A CoE slave without SDO information: od fails, sdo_read answers two objects."""

    OBJECTS = {(0x1000, 0): (0x00001389).to_bytes(4, "little"), (0x1018, 1): (0x2).to_bytes(4, "little"),
               (0x1008, 0): b"EL3255\0"}

    def sdo_read(self, index, sub):
        if (index, sub) not in self.OBJECTS:
            raise pysoem.SdoError(2, index, sub, 0x06020000, "object does not exist")
        return self.OBJECTS[(index, sub)]


def test_without_sdo_information_the_standard_objects_are_read_by_upload(capsys):
    slave = NoSdoInfoSlave(_with_coe_mailbox(IMAGE), od=pysoem.SdoInfoError("SDO info not supported"))
    info = _info(slave)
    read_od(info, slave)
    assert info.od is None
    assert [(v["index"], v["subindex"], v["value"]) for v in info.sdo_values] == [
        (0x1000, 0, "0x00001389"), (0x1008, 0, "EL3255"), (0x1018, 1, "0x00000002")]
    _print_detail(info.to_json())
    out = capsys.readouterr().out
    assert "mailbox   CoE out 0x1000+128 in 0x1080+128" in out
    assert "SDO       0x1008:00  Manufacturer device name       EL3255" in out


def test_a_device_without_a_host_layout_is_not_compared():
    info = _info(FakeSlave(IMAGE))
    assert mapping_problems("slave 1 (EK1818)", "ek1818", info) == []
