"""Sampling rate and loop iteration times of the REAL firmware images in simavr, with the
harness clocking every TWI byte at the rate TWBR sets (400 kHz: 9 SCL periods of 2.5 us
per byte incl. ACK, START / STOP one period each):

* input slave (Mega), the image `pio run -e input_slave` builds (the sample sets as
  background TWI transfer lists, up to three in flight): full encoder+IMU sets per second
  (sample_counter over the run), iteration p50 / p99 / max, iterations > 2 ms, ToF ranges
  per second, and the ratio to the bus limit;
* output slave (Uno): iteration p50 / p99 / max across OP entry, heartbeat loss and
  return, SM watchdog expiry, OP -> SAFEOP -> OP and a PCA9685 reset.

The bus limit is COMPUTED (not measured) from the transfer list of one set at 400 kHz:
3 x (TCA9548A select + AS5600 2-byte angle read) + the 14-byte MPU9250 burst, plus the
periodic extras averaged per set (AS5600 STATUS read every 8th set per encoder, VL53L0X
status poll every 4 ms) at the rate the set itself allows.

Run: tools/env.sh python benchmarks/input_sampling.py   (after tools/setup.sh; ~1 min)
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.firmware.conftest import elf_usage, pio_cmd, pio_env  # noqa: E402

BUILD = REPO / "build" / "bench-sampling"
SIM_MS = 4000
SCL_US = 2.5                     # one SCL period at 400 kHz
OUT_ADDR = 0x1000
BOARDS = {"output_slave": (32256, 2048, 0.50, 0.60), "input_slave": (253952, 8192, 0.25, 0.40)}
MCU = {"input_slave": "atmega2560", "output_slave": "atmega328p"}

INPUT_AT = ("0:enc1=100", "0:enc2=2000", "0:enc3=4000", "0:imu=0,2845,16135,0,655,0",
            "0:tof=500", "500:wd=1", "500:al=0x08")
INPUT_I2C = ("--i2c", "tca9548a,as5600,mpu9250,vl53l0x")


def _rx_hex() -> str:
    from cranecat.pdo import codec
    c = codec("output_slave", "rx")
    rec = {"heartbeat": 0, "servo_slew": 400, "servo_jib": 600, "servo_rotator": 0,
           "servo_boom": 260, "servo_claw": 449, "servo_telescope": 251}
    return c.encode(rec).hex()


def output_at() -> tuple[str, ...]:
    hb = f"hb=0x{OUT_ADDR:04X}:10"
    return (f"500:pram=0x{OUT_ADDR:04X}:{_rx_hex()}", f"500:{hb}", "500:wd=1", "500:al=0x08",
            "1000:hb=off", f"1300:{hb}", "1600:wd=0", "1800:wd=1", "2100:al=0x04",
            "2400:al=0x08", "2700:pca=reset")


def bus_limit() -> tuple[float, float]:
    """(sets/s, us per set) from the transfer list at 400 kHz (computed, see above)."""
    def xfer(wbytes: int, rbytes: int) -> int:      # SCL periods of one transaction
        periods = 1 + 9 * (1 + wbytes) if wbytes else 0
        if rbytes:
            periods += 1 + 9 * (1 + rbytes)
        return periods + 1                          # STOP
    select, angle, imu = xfer(1, 0), xfer(0, 2), xfer(1, 14)
    status_extra = xfer(1, 3) - angle               # STATUS + angle instead of the plain read
    base = 3 * (select + angle) + imu + 3 * status_extra / 8
    tof_poll = xfer(1, 1)                           # RESULT_INTERRUPT_STATUS, every 4 ms
    us = base * SCL_US
    us += tof_poll * SCL_US * (us / 4000.0)         # polls falling into one set's time
    return 1e6 / us, us


def build() -> dict[str, Path]:
    subprocess.run([str(REPO / "tools/pio-offline/provision.sh")], cwd=REPO, env=pio_env(),
                   check=True, capture_output=True)
    env = pio_env()
    env["PLATFORMIO_BUILD_DIR"] = str(BUILD / "pio")
    subprocess.run(pio_cmd() + ["run", "-s"] + [a for e in BOARDS for a in ("-e", e)],
                   cwd=REPO, env=env, check=True)
    subprocess.run(["make", "-s", "-C", str(REPO / "tools/simavr"), f"OUT={BUILD}"], check=True)
    return {e: BUILD / "pio" / e / "program.elf" for e in BOARDS}


def simulate(env: str, elf: Path, at: tuple[str, ...], extra: tuple[str, ...]) -> tuple[dict, bytes]:
    rep, uart = BUILD / f"{env}.json", BUILD / f"{env}.uart"
    args = [str(BUILD / "cc_simavr"), "-m", MCU[env], "-f", "16000000", "--ms", str(SIM_MS),
            "--esc", "lan9252", "--uart", str(uart), "--report", str(rep)]
    for a in at:
        args += ["--at", a]
    subprocess.run(args + list(extra) + [str(elf)], check=True, capture_output=True, timeout=300)
    return json.loads(rep.read_text()), uart.read_bytes()


def sets_per_s(uart: bytes, from_ms: int = 600) -> float:
    """sample_counter over the run, from the firmware's own VAL lines (complete lines only:
    the run may end in the middle of one)."""
    pts = []
    for line in uart.split(b"\n"):
        if not line.startswith(b"$VAL,") or b"*" not in line:
            continue
        head = line[5:].split(b",", 3)
        if len(head) < 3 or not head[2].startswith(b"sample_counter="):
            continue
        ms = int(head[1])
        if ms >= from_ms:
            pts.append((ms, int(head[2].split(b"=")[1])))
    (t0, c0), (t1, c1) = pts[0], pts[-1]
    return (c1 - c0) / ((t1 - t0) / 1000.0)


def main() -> int:
    elves = build()
    limit, set_us = bus_limit()
    print(f"bus limit (computed from the transfer list, 400 kHz): {set_us:.0f} us per set "
          f"-> {limit:.0f} sets/s\n")
    print("image           sets/s  of limit  iteration p50 / p99 / max us  > 2 ms  ToF ranges/s")
    for env in ("input_slave",):
        rep, uart = simulate(env, elves[env], INPUT_AT, INPUT_I2C)
        loop, iv = rep["loop"], rep["loop"]["interval_us"]
        rate = sets_per_s(uart)
        tof = rep["i2c_models"]["vl53l0x"]["ranges"] / (SIM_MS / 1000.0)
        print(f"{env:14s}  {rate:6.0f}  {rate / limit:7.1%}   {iv['p50']:6.0f} / {iv['p99']:6.0f} / "
              f"{iv['max']:6.0f}       {loop['over_2ms']:5d}  {tof:6.1f}")
    rep, _ = simulate("output_slave", elves["output_slave"], output_at(), ("--i2c", "pca9685"))
    iv = rep["loop"]["interval_us"]
    print(f"{'output_slave':14s}       -         -   {iv['p50']:6.0f} / {iv['p99']:6.0f} / "
          f"{iv['max']:6.0f}       {rep['loop']['over_2ms']:5d}       -   (state changes)")
    print("\nimage           flash                  RAM")
    for env, (fmax, rmax, fb, rb) in BOARDS.items():
        u = elf_usage(elves[env])
        print(f"{env:14s}  {u.flash:6d} B {u.flash / fmax:6.1%} (<= {fb:.0%})   "
              f"{u.ram:5d} B {u.ram / rmax:6.1%} (<= {rb:.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
