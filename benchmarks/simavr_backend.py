"""How fast the simavr back end runs the two .elf images (`cranecat emu --firmware simavr`).

Boots the input slave (ATmega2560) and the output slave (ATmega328P) through
libcc_simavr.so as the emulator does (each on an ESC memory in AL OP with a running SM
watchdog, every device model attached), then lets each AVR run as fast as it can: alone,
then both at once (each in its board thread). Prints simulated seconds per wall second
(>= 1.0: the AVR keeps up with wall-clock time; below, the emulator's firmware time lags)
and the simulated MHz.

    tools/env.sh python benchmarks/simavr_backend.py [--seconds S]

Needs the back end built: tools/env.sh python -m cranecat.emu.firmware_simavr
"""
from __future__ import annotations

import argparse
import os
import time

from cranecat.emu import firmware_simavr
from cranecat.emu.firmware_slaves import FirmwareInputSlave, FirmwareOutputSlave

ESC_SIZE = 0x3000
AL_STATUS, WD_STATUS = 0x130, 0x440
CPU_HZ = 16e6


def boot(kind) -> tuple[object, bytearray]:
    memory = bytearray(ESC_SIZE)
    memory[AL_STATUS] = 0x08          # OP
    memory[WD_STATUS] = 0x01          # SM watchdog running
    slave = kind("complementary", memory, backend="simavr")
    slave.begin()
    return slave, memory


def run(slaves, seconds: float) -> float:
    """Wall seconds until every slave's AVR has run `seconds` more simulated seconds."""
    targets = [int((s.now_s + seconds) * 1e9) for s in slaves]
    start = time.perf_counter()
    for slave, target in zip(slaves, targets):
        slave.lib.ccs_run_until_ns(slave.handle, target)
    for slave, target in zip(slaves, targets):
        if not slave.lib.ccs_wait_ns(slave.handle, target):
            raise SystemExit(f"simavr: {slave.lib.ccs_error(slave.handle).decode()}")
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per measurement")
    args = parser.parse_args()
    firmware_simavr.check()
    print(f"simavr back end, {args.seconds:g} s simulated per run, {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}")
    inp, _m1 = boot(FirmwareInputSlave)
    out, _m2 = boot(FirmwareOutputSlave)
    run([inp, out], 0.5)                                  # past the boot (sensor init)
    ratios = {}
    for name, slaves in (("input_slave alone", [inp]), ("output_slave alone", [out]),
                         ("both at once", [inp, out])):
        wall = run(slaves, args.seconds)
        ratios[name] = args.seconds / wall
        print(f"[figure] {name}: {args.seconds:g} s simulated in {wall:.2f} s wall -> "
              f"{ratios[name]:.2f} simulated s per wall s ({ratios[name] * CPU_HZ / 1e6:.0f} simulated MHz "
              f"per AVR)")
    verdict = "keeps up with" if ratios["both at once"] >= 1.0 else "lags"
    print(f"both AVRs together {verdict} wall-clock time (ratio {ratios['both at once']:.2f})")
    inp.close()
    out.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
