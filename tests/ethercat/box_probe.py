"""Master side of the control-box end-to-end test, its own process (SOEM must not share a
process with the emulator): `python box_probe.py IFACE CONTROL_SOCKET`. Prints one JSON
object with what SOEM saw."""
from __future__ import annotations

import json
import struct
import sys
import time

import pysoem

from cranecat.emu.control import send_command


def abort_code(call) -> int | None:
    try:
        call()
    except pysoem.SdoError as exc:
        return exc.abort_code
    return None


def cycle(master, n: int = 1) -> list[int]:
    wkcs = []
    for _ in range(n):
        master.send_processdata()
        wkcs.append(master.receive_processdata(2000))
        time.sleep(0.002)
    return wkcs


def main(iface: str, control: str) -> dict:
    out: dict = {}
    master = pysoem.Master()
    master.open(iface)
    try:
        out["found"] = master.config_init()
        out["slaves"] = [[s.name, s.man, s.id, s.rev] for s in master.slaves]
        el = master.slaves[1]
        out["sdo_before_map"] = send_command(control, "sdo box_analog")
        out["iomap"] = master.config_map()
        out["sdo_after_map"] = send_command(control, "sdo box_analog")
        out["sizes"] = [[len(s.output), len(s.input)] for s in master.slaves]
        out["identity"] = [struct.unpack("<I", el.sdo_read(0x1018, sub))[0] for sub in (1, 2, 3, 4)]
        out["name"] = el.sdo_read(0x1008, 0).decode()
        out["assign"] = [struct.unpack("<H", el.sdo_read(0x1C13, sub))[0] for sub in range(1, 6)]
        out["abort_no_object"] = abort_code(lambda: el.sdo_read(0x2345, 0))
        out["abort_no_subindex"] = abort_code(lambda: el.sdo_read(0x1018, 9))
        out["abort_read_only"] = abort_code(lambda: el.sdo_write(0x1018, 1, struct.pack("<I", 7)))
        el.sdo_write(0x8000, 0x13, struct.pack("<h", 16000))
        el.sdo_write(0x8000, 0x07, b"\x01")
        out["limit_readback"] = struct.unpack("<h", el.sdo_read(0x8000, 0x13))[0]
        od = {o.index: o for o in el.od}                  # SDO information service
        out["od_indices"] = sorted(od)
        out["od_value_entry"] = [od[0x6000].entries[0x11].name.decode(), od[0x6000].entries[0x11].data_type,
                                 od[0x6000].entries[0x11].bit_length]
        out["safeop"] = master.state_check(pysoem.SAFEOP_STATE, 50_000)
        cycle(master)
        master.state = pysoem.OP_STATE
        master.write_state()
        for _ in range(200):
            cycle(master)
            if master.state_check(pysoem.OP_STATE, 5_000) == pysoem.OP_STATE:
                break
        out["op"] = master.read_state()
        out["states"] = [s.state for s in master.slaves]
        out["expected_wkc"] = master.expected_wkc
        out["wkcs"] = cycle(master, 50)
        send_command(control, "box left_x 20000")
        send_command(control, "box auto_selector 1")
        cycle(master, 20)
        out["el3255_ch1"] = list(struct.unpack_from("<Hh", bytes(el.input), 0))
        out["ek1818_inputs"] = bytes(master.slaves[0].input)[0]
        send_command(control, "box left_x.error 1")
        cycle(master, 20)
        out["el3255_ch1_error"] = list(struct.unpack_from("<Hh", bytes(el.input), 0))
        master.slaves[0].output = bytes([0b10])           # ch10: red lamp
        cycle(master, 20)
        out["box_status"] = send_command(control, "box")
        out["sdo_status"] = send_command(control, "sdo box_analog")
        master.state = pysoem.INIT_STATE
        master.write_state()
    finally:
        master.close()
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], sys.argv[2])))
