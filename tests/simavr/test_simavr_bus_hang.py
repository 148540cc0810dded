"""Hung-bus timing of the REAL input-slave image (Mega) in simavr, with the harness
clocking the TWI at 400 kHz:

* slow clock stretching: every byte stretched by 40 us makes the 14-byte IMU burst take
  ~0.95 ms. The bus timeout bounds each single wait (one byte), so nothing times out and
  nothing is counted as an error (a timeout per transaction phase, as Wire's, of 600 us
  would fail every IMU read);
* SCL held low by a slave for 300 ms: every sensor is flagged, the bus clear sees SCL low
  and gives up at once, the bus fails fast between clear attempts, no iteration exceeds
  2 ms, no watchdog reset; after SCL is released everything reads again.
"""
from __future__ import annotations

import pytest

from cranecat.pdo import codec

IMU = (0, 2845, 16135, 0, 655, 0)
BASE = ("0:enc1=100", "0:enc2=2000", "0:enc3=4000",
        "0:imu=" + ",".join(str(v) for v in IMU), "500:wd=1", "500:al=0x08")
I2C = ("--i2c", "tca9548a,as5600,mpu9250")
T_STRETCH, T_LOW, T_OK, SIM_MS = 700, 1300, 1600, 2300
SENSORS = ("enc1", "enc2", "enc3", "imu")


@pytest.fixture(scope="module")
def stretch_run(sim):
    at = BASE + (f"{T_STRETCH}:scl=stretch:40",)
    return sim.run("input_slave", T_LOW, "lan9252", at=at, extra=I2C)


@pytest.fixture(scope="module")
def low_run(sim):
    at = BASE + (f"{T_LOW}:scl=low", f"{T_OK}:scl=ok")
    return sim.run("input_slave", SIM_MS, "lan9252", at=at, extra=I2C)


def _errors(fields) -> dict:
    return {s: int(fields[f"{s}_errors"]) for s in SENSORS}


def test_slow_clock_stretching_reads_without_timeouts(stretch_run):
    run = stretch_run
    vals = [(ln, b["health"]) for ln, b in run.vals if T_STRETCH + 50 <= ln.ms < T_LOW]
    assert vals, run.explain()
    assert all(all(h[f"{s}_ok"] == 1 for s in SENSORS) for _ln, h in vals), \
        [ln.raw for ln, _ in vals]
    assert _errors(vals[-1][0].fields) == {s: 0 for s in SENSORS}, vals[-1][0].raw
    # the set keeps coming (sample_counter moves) while every byte is stretched
    samples = [int(ln.fields["sample_counter"]) for ln, _h in vals]
    assert samples[-1] > samples[0] + 20, samples


def test_scl_stuck_low_is_flagged_bounded_and_recovers(low_run):
    run = low_run
    rep = run.report
    assert rep["stop"] == "time" and rep["resets"] == 0, run.explain()
    loop = rep["loop"]
    assert loop["interval_us"]["max"] < 2000, loop["interval_us"]
    during = [(ln, b["health"]) for ln, b in run.vals if T_LOW + 50 <= ln.ms < T_OK]
    assert during and all(all(h[f"{s}_ok"] == 0 for s in SENSORS) for _ln, h in during), \
        [ln.raw for ln, _ in during]
    after = [(ln, b["health"]) for ln, b in run.vals if ln.ms >= T_OK + 150]
    assert after and all(all(h[f"{s}_ok"] == 1 for s in SENSORS) for _ln, h in after), \
        [ln.raw for ln, _ in after]
    c = codec("input_slave", "tx")
    tx = c.decode(bytes.fromhex(rep["esc"]["inputs"]["hex"]))
    assert tx["bus_clears"] > 0, tx
    print(f"[figure] simavr input_slave, SCL stuck low {T_OK - T_LOW} ms: worst iteration {loop['interval_us']['max']:.0f} us, "
          f"{tx['bus_clears']} bus clears, sensors back by the first VAL after "
          f"{after[0][0].ms - T_OK} ms")
