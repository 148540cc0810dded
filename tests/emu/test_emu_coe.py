"""The CoE SDO server and the mailbox framing of the emulated Beckhoff terminals."""
from __future__ import annotations

import struct

import pytest

from cranecat.emu import coe
from cranecat.emu.mailbox import TYPE_COE, TYPE_ERROR, MailboxEndpoint, build, counter_of, next_counter

ROOM = 128 - 6          # SM1 of the EL3255 minus the mailbox header


def _od():
    od = coe.ObjectDictionary()
    od.var(0x1008, "Device name", "VISIBLE_STRING", "EL3255")
    od.var(0x10E0, "Long text", "VISIBLE_STRING", "".join(chr(65 + n % 26) for n in range(300)), "rw")
    od.record(0x1018, "Identity", [(1, "Vendor ID", "UDINT", 2, "ro"), (2, "Product", "UDINT", 0x0CB73052, "ro")])
    od.record(0x8000, "AI Settings", [(7, "Enable limit 1", "BOOL", 0, "rw"), (0x13, "Limit 1", "INT", 0, "rw"),
                                      (0x15, "Filter", "UINT", 0, "rw_preop")])
    return od


def _request(command, index, sub, data=b"\x00" * 4):
    return struct.pack("<H", coe.SERVICE_SDO_REQUEST << 12) + struct.pack("<BHB", command, index, sub) + data


def _abort(reply):
    service = struct.unpack_from("<H", reply)[0] >> 12
    command, = struct.unpack_from("<B", reply, 2)
    assert service == coe.SERVICE_SDO_REQUEST and command == 0x80
    return struct.unpack_from("<I", reply, 6)[0]


def test_expedited_and_normal_uploads():
    server = coe.SdoServer(_od())
    reply = server.handle(_request(0x40, 0x1018, 2), ROOM)
    assert reply[2] == 0x43 and struct.unpack_from("<I", reply, 6)[0] == 0x0CB73052
    reply = server.handle(_request(0x40, 0x1008, 0), ROOM)
    assert reply[2] == 0x41 and struct.unpack_from("<I", reply, 6)[0] == 6 and reply[10:16] == b"EL3255"
    reply = server.handle(_request(0x40 | coe.COMPLETE_ACCESS, 0x1018, 0), ROOM)
    assert reply[10:] == struct.pack("<BBII", 2, 0, 2, 0x0CB73052)
    assert server.counters.uploads == 3 and server.counters.objects_read == {0x1008, 0x1018}


def test_segmented_upload_alternates_the_toggle_and_ends_with_the_last_bit():
    od = _od()
    server = coe.SdoServer(od)
    text = od.entry(0x10E0, 0).value
    reply = server.handle(_request(0x40, 0x10E0, 0), ROOM)
    size, = struct.unpack_from("<I", reply, 6)
    got, toggle = bytearray(reply[10:]), 0
    assert size == 300 and len(got) == ROOM - 10
    while True:
        reply = server.handle(struct.pack("<HB", coe.SERVICE_SDO_REQUEST << 12, 0x60 | toggle) + bytes(7), ROOM)
        assert reply[2] & 0x10 == toggle
        chunk = reply[3:]
        if reply[2] & 0x01:
            got += chunk[:len(chunk) - ((reply[2] >> 1) & 0x07) if len(chunk) == 7 else len(chunk)]
            break
        got += chunk
        toggle ^= 0x10
    assert bytes(got) == text and server.counters.upload_segments == 2 and server.counters.uploads == 1   # 112 + 119 + 69
    # a toggle out of turn aborts
    server.handle(_request(0x40, 0x10E0, 0), ROOM)
    assert _abort(server.handle(struct.pack("<HB", coe.SERVICE_SDO_REQUEST << 12, 0x70) + bytes(7), ROOM)) == 0x05030000


def test_downloads_expedited_and_segmented():
    od = _od()
    server = coe.SdoServer(od)
    assert server.handle(_request(0x2B, 0x8000, 0x13, struct.pack("<hH", -1234, 0)), ROOM)[2] == 0x60
    assert od.entry(0x8000, 0x13).as_int() == -1234
    text = b"x" * 200
    first = struct.pack("<H", coe.SERVICE_SDO_REQUEST << 12) + struct.pack("<BHBI", 0x21, 0x10E0, 0, len(text)) + text[:100]
    assert server.handle(first, ROOM)[2] == 0x60
    reply = server.handle(struct.pack("<HB", coe.SERVICE_SDO_REQUEST << 12, 0x00) + text[100:190], ROOM)
    assert reply[2] == 0x20
    reply = server.handle(struct.pack("<HB", coe.SERVICE_SDO_REQUEST << 12, 0x10 | 0x01) + text[190:], ROOM)
    assert reply[2] == 0x30
    assert od.entry(0x10E0, 0).value[:200] == text and server.counters.downloads == 2


@pytest.mark.parametrize("request_bytes, code", [
    (_request(0x40, 0x2000, 0), coe.ABORT_NO_OBJECT),
    (_request(0x40, 0x1018, 7), coe.ABORT_NO_SUBINDEX),
    (_request(0x23, 0x1018, 1, struct.pack("<I", 5)), coe.ABORT_READ_ONLY),
    (_request(0x23, 0x8000, 0x13, struct.pack("<I", 5)), coe.ABORT_LENGTH_HIGH),
    (_request(0x2F, 0x8000, 0x13, b"\x05\x00\x00\x00"), coe.ABORT_LENGTH_LOW),
    (_request(0x2F, 0x8000, 0x07, b"\x02\x00\x00\x00"), coe.ABORT_VALUE_RANGE),
    (_request(0x2B, 0x8000, 0x15, b"\x01\x00\x00\x00"), coe.ABORT_STATE),      # server in OP
    (_request(0xE0, 0x1018, 0), coe.ABORT_COMMAND),
])
def test_abort_codes(request_bytes, code):
    server = coe.SdoServer(_od(), state=lambda: 8)
    assert _abort(server.handle(request_bytes, ROOM)) == code
    assert server.counters.aborts == 1


class _Pdi:
    def __init__(self):
        self.inbox, self.sent = [], []
        self.mailbox_in_size = 128

    def read_mailbox(self):
        return self.inbox.pop(0) if self.inbox else None

    def write_mailbox(self, data):
        self.sent.append(data)
        return True


def test_mailbox_counter_rules_and_unknown_protocols():
    server = coe.SdoServer(_od())
    endpoint = MailboxEndpoint({TYPE_COE: server})
    pdi = _Pdi()
    request = _request(0x40, 0x1018, 1)
    for counter in (1, 1, 2):                       # the second mailbox repeats counter 1
        pdi.inbox.append(build(TYPE_COE, counter, request).ljust(128, b"\x00"))
        endpoint.service(pdi)
    assert endpoint.counters.repeated == 1 and server.counters.uploads == 2
    pdi.inbox.append(build(4, 3, b"\x00" * 8).ljust(128, b"\x00"))      # FoE: not spoken
    endpoint.service(pdi)
    assert pdi.sent[-1][5] & 0x0F == TYPE_ERROR and struct.unpack_from("<HH", pdi.sent[-1], 6) == (1, 0x02)
    counter = 3
    for _ in range(7):                              # the master's counter wraps 7 -> 1
        counter = next_counter(counter)
        pdi.inbox.append(build(TYPE_COE, counter, request).ljust(128, b"\x00"))
        endpoint.service(pdi)
    assert [counter_of(m) for m in pdi.sent] == [1, 2, 3, 4, 5, 6, 7, 1, 2, 3]


def _info(opcode, payload):
    return struct.pack("<HBBH", coe.SERVICE_SDO_INFO << 12, opcode, 0, 0) + payload


def test_sdo_information_lists_objects_and_describes_entries():
    server = coe.SdoServer(_od())
    (reply,) = server.handle(_info(0x01, struct.pack("<H", 0x01)), ROOM)
    assert reply[2] == 0x02 and struct.unpack_from("<H4H", reply, 6) == (1, 0x1008, 0x1018, 0x10E0, 0x8000)
    reply = server.handle(_info(0x03, struct.pack("<H", 0x1018)), ROOM)
    assert struct.unpack_from("<HHBB", reply, 6) == (0x1018, 0, 2, coe.OBJECT_RECORD) and reply[12:] == b"Identity"
    reply = server.handle(_info(0x05, struct.pack("<HBB", 0x8000, 0x13, 0)), ROOM)
    assert struct.unpack_from("<HBBHHH", reply, 6) == (0x8000, 0x13, 0, 0x0003, 16, 0x3F) and reply[16:] == b"Limit 1"
    reply = server.handle(_info(0x05, struct.pack("<HBB", 0x8000, 0x02, 0)), ROOM)
    assert reply[2] == 0x07 and struct.unpack_from("<I", reply, 6)[0] == coe.ABORT_NO_SUBINDEX


def test_a_long_od_list_comes_in_fragments():
    od = coe.ObjectDictionary()
    for n in range(100):
        od.var(0x2000 + n, f"Object {n}", "UINT", n)
    frames = coe.SdoServer(od).handle(_info(0x01, struct.pack("<H", 0x01)), ROOM)
    assert len(frames) == 2 and frames[0][2] == 0x82 and struct.unpack_from("<H", frames[0], 4)[0] == 1
    words = [w for f in frames for w in struct.unpack_from(f"<{(len(f) - 6) // 2}H", f, 6)]
    assert words == [0x01] + [0x2000 + n for n in range(100)]


def test_the_box_follows_its_script_and_a_linux_joystick(tmp_path):
    import os
    from cranecat.emu.beckhoff import NEUTRAL_COUNTS, BoxWorld
    from cranecat.hid.joystick_device import JS_AXIS, JS_BUTTON, JS_EVENT

    script = tmp_path / "box.txt"
    script.write_text("# operator\n0.5 manual_selector 1\n1.0 right_y.error 1\n")
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    world = BoxWorld()
    world.load_script(script)
    world.open_joystick(str(fifo))
    with open(fifo, "wb", buffering=0) as js:
        js.write(JS_EVENT.pack(0, 32767, JS_AXIS, 0) + JS_EVENT.pack(0, 1, JS_BUTTON, 0))
        world.advance(0.6)
    assert world.digital[3] and world.digital[6]                    # ch4 Manual selector, ch7 left button
    assert world.counts[0] == 20469 and world.counts[1] == NEUTRAL_COUNTS["left_y"]
    world.advance(1.0)
    assert world.faults[3] == {"error"} and "ch4:error" in world.summary()
