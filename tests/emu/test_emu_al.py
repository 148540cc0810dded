"""AL state machine (device emulation and strict), process-data watchdog, DL status."""
from __future__ import annotations

import struct

import pytest

from cranecat.emu import al
from cranecat.emu import frame as fr
from cranecat.emu import registers as reg
from cranecat.emu.esc import SAFEOP_TO_OP_TIMEOUT_S


def _request(bus, station, state):
    bus.fpwr(station, reg.AL_CONTROL, struct.pack("<H", state))
    status, = struct.unpack("<H", bus.fprd(station, reg.AL_STATUS, 2)[0])
    code, = struct.unpack("<H", bus.fprd(station, reg.AL_STATUS_CODE, 2)[0])
    return status, code


def test_device_emulation_copies_the_requested_state(bus):
    bus.assign_stations()
    assert _request(bus, 0x1001, al.OP) == (al.OP, 0)          # no checks at all
    assert _request(bus, 0x1001, al.INIT | al.ERROR_FLAG) == (al.INIT, 0)


@pytest.mark.parametrize("start, requested, code", [
    (al.INIT, al.OP, al.INVALID_REQUESTED_STATE_CHANGE),
    (al.INIT, al.SAFEOP, al.INVALID_REQUESTED_STATE_CHANGE),
    (al.PREOP, al.OP, al.INVALID_REQUESTED_STATE_CHANGE),
    (al.INIT, 0x05, al.UNKNOWN_REQUESTED_STATE),
    (al.INIT, al.BOOT, al.BOOTSTRAP_NOT_SUPPORTED),
])
def test_strict_mode_refuses_invalid_transitions(strict_bus, start, requested, code):
    strict_bus.assign_stations()
    if start == al.PREOP:
        assert _request(strict_bus, 0x1001, al.PREOP) == (al.PREOP, 0)
    status, got = _request(strict_bus, 0x1001, requested)
    assert status == start | al.ERROR_FLAG
    assert got == code
    # an unacknowledged error blocks further upward requests ...
    assert _request(strict_bus, 0x1001, al.PREOP)[0] & al.ERROR_FLAG
    # ... acknowledging clears it
    assert _request(strict_bus, 0x1001, al.INIT | al.ERROR_FLAG) == (al.INIT, 0)


def test_strict_safeop_checks_sm_lengths_against_the_sii(strict_bus):
    bus = strict_bus
    bus.configure_process_data()
    _request(bus, 0x1001, al.PREOP)
    bus.fpwr(0x1001, reg.SM_BASE, struct.pack("<HHBBBB", 0x1000, 13, 0x64, 0, 1, 0))   # 1 byte short
    assert _request(bus, 0x1001, al.SAFEOP) == (al.PREOP | al.ERROR_FLAG, al.INVALID_OUTPUT_CONFIGURATION)
    _request(bus, 0x1001, al.PREOP | al.ERROR_FLAG)
    bus.fpwr(0x1001, reg.SM_BASE, struct.pack("<HHBBBB", 0x1000, 14, 0x64, 0, 1, 0))
    bus.fpwr(0x1001, reg.SM_BASE + 8, struct.pack("<HHBBBB", 0x1200, 21, 0x20, 0, 1, 0))
    assert _request(bus, 0x1001, al.SAFEOP) == (al.PREOP | al.ERROR_FLAG, al.INVALID_INPUT_CONFIGURATION)
    _request(bus, 0x1001, al.PREOP | al.ERROR_FLAG)
    bus.fpwr(0x1001, reg.SM_BASE + 8, struct.pack("<HHBBBB", 0x1200, 20, 0x20, 0, 1, 0))
    assert _request(bus, 0x1001, al.SAFEOP) == (al.SAFEOP, 0)


def _to_safeop(bus):
    bus.configure_process_data()
    for station in (0x1001, 0x1002):
        _request(bus, station, al.PREOP)
        assert _request(bus, station, al.SAFEOP) == (al.SAFEOP, 0)


def test_strict_op_waits_for_the_first_outputs(strict_bus):
    bus = strict_bus
    _to_safeop(bus)
    assert _request(bus, 0x1001, al.OP) == (al.SAFEOP, 0)        # in work, no error
    bus.one(fr.LRW, 0, bytes(bus.iomap_size))
    status, = struct.unpack("<H", bus.fprd(0x1001, reg.AL_STATUS, 2)[0])
    assert status == al.OP


def test_strict_op_request_fails_when_no_outputs_arrive(strict_bus, clock):
    bus = strict_bus
    _to_safeop(bus)
    _request(bus, 0x1002, al.OP)
    clock.advance(SAFEOP_TO_OP_TIMEOUT_S + 0.01)
    status, = struct.unpack("<H", bus.fprd(0x1002, reg.AL_STATUS, 2)[0])
    code, = struct.unpack("<H", bus.fprd(0x1002, reg.AL_STATUS_CODE, 2)[0])
    assert (status, code) == (al.SAFEOP | al.ERROR_FLAG, al.SYNC_MANAGER_WATCHDOG)


def _watchdog(bus, station):
    data = bus.fprd(station, reg.WD_STATUS_PD, 4)[0]
    return data[0] & 1, data[2]


def test_watchdog_expires_100ms_after_the_last_output_write(bus, clock):
    bus.configure_process_data()
    bus.one(fr.LRW, 0, bytes(bus.iomap_size))
    clock.advance(0.099)
    assert _watchdog(bus, 0x1001) == (1, 0)
    clock.advance(0.002)
    assert _watchdog(bus, 0x1001) == (0, 1)
    assert not bus.segment.slaves[0].watchdog.status_ok
    bus.one(fr.LRW, 0, bytes(bus.iomap_size))            # master back: watchdog restarted
    assert _watchdog(bus, 0x1001)[0] == 1
    assert bus.fpwr(0x1001, reg.WD_COUNTER_PD, b"\x00") == 1     # counter clears on write
    assert _watchdog(bus, 0x1001) == (1, 0)


def test_watchdog_time_follows_divider_and_time_registers(bus, clock):
    bus.configure_process_data()
    bus.bwr(reg.WD_TIME_PD, struct.pack("<H", 100))        # 100 x 100 us = 10 ms
    bus.one(fr.LWR, 0, bytes(bus.iomap_size))
    clock.advance(0.0095)
    assert _watchdog(bus, 0x1002)[0] == 1
    clock.advance(0.001)
    assert _watchdog(bus, 0x1002)[0] == 0
    bus.bwr(reg.WD_TIME_PD, b"\x00\x00")                  # 0 disables it
    clock.advance(1.0)
    assert _watchdog(bus, 0x1002)[0] == 1


def test_strict_mode_drops_to_safeop_on_watchdog_expiry(strict_bus, clock):
    bus = strict_bus
    bus.configure_process_data()
    for station in (0x1001, 0x1002):
        _request(bus, station, al.PREOP)
        _request(bus, station, al.SAFEOP)
    bus.one(fr.LRW, 0, bytes(bus.iomap_size))
    assert _request(bus, 0x1001, al.OP) == (al.OP, 0)
    clock.advance(0.2)
    status, code = struct.unpack("<HH", bus.fprd(0x1001, reg.AL_STATUS, 6)[0][0:2] + bus.fprd(0x1001, reg.AL_STATUS_CODE, 2)[0])
    assert (status, code) == (al.SAFEOP | al.ERROR_FLAG, al.SYNC_MANAGER_WATCHDOG)


def test_after_a_watchdog_drop_the_output_sm_stops_counting_until_acknowledged(strict_bus, clock):
    bus = strict_bus
    bus.configure_process_data()
    for station in (0x1001, 0x1002):
        _request(bus, station, al.PREOP)
        _request(bus, station, al.SAFEOP)
    assert bus.one(fr.LRW, 0, bytes(bus.iomap_size))[1] == 6
    assert _request(bus, 0x1001, al.OP) == (al.OP, 0)
    clock.advance(0.2)                      # slave 1 (OP) drops; slave 2 stays in SAFEOP
    assert bus.one(fr.LRW, 0, bytes(bus.iomap_size))[1] == 1 + 3     # slave 1: inputs only
    assert bus.one(fr.LRW, 0, bytes(bus.iomap_size))[1] == 4
    assert _request(bus, 0x1001, al.SAFEOP | al.ERROR_FLAG) == (al.SAFEOP, 0)
    assert bus.one(fr.LRW, 0, bytes(bus.iomap_size))[1] == 6
    assert _request(bus, 0x1001, al.OP) == (al.OP, 0)


def test_dl_status_shows_links_per_port(bus):
    bus.assign_stations()
    first, = struct.unpack("<H", bus.fprd(0x1001, reg.DL_STATUS, 2)[0])
    last, = struct.unpack("<H", bus.fprd(0x1002, reg.DL_STATUS, 2)[0])
    # SOEM's topology test: port n counts when its loop bit is 0 and communication bit 1
    assert first & 0x0300 == 0x0200 and first & 0x0C00 == 0x0800
    assert last & 0x0300 == 0x0200 and last & 0x0C00 == 0x0400
    assert first & 0x0030 == 0x0030 and last & 0x0030 == 0x0010
    bus.segment.unplug(1)
    first, = struct.unpack("<H", bus.fprd(0x1001, reg.DL_STATUS, 2)[0])
    assert first & 0x0C00 == 0x0400 and not first & 0x0020
