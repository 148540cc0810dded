"""The output slave's safety behaviour as the firmware does it, through the emulated segment
with the real SOEM master: the emulator's slaves run the firmware built for the host.

Margins: the emulator and the master are separate processes on a shared, loaded host, so
times are asserted against the firmware's own constants with slack for scheduling.
"""
from __future__ import annotations

import time

import pytest

from cranecat.emu import firmware_lib
from cranecat.pdo import codec, servo_limits

pytestmark = pytest.mark.usefixtures("needs_netns")

RX, TX = codec("output_slave", "rx"), codec("output_slave", "tx")
IN_RX = codec("input_slave", "rx")
COMMAND = {name: int(hi) for name, lo, hi, neutral in servo_limits()}          # full deflection
NEUTRAL = {f"applied_{name.removeprefix('servo_')}": int(n) for name, lo, hi, n in servo_limits()}
APPLIED_COMMAND = {f"applied_{name.removeprefix('servo_')}": v for name, v in COMMAND.items()}
NEUTRAL_PULSES = ",".join(str(n) for n in NEUTRAL.values())
COMMAND_PULSES = ",".join(str(v) for v in COMMAND.values())


def _ticks(emulator) -> str:
    return emulator.status()[0]["applied"]        # the PCA9685 pulses of the output slave


def _op(bus_factory, emulator, watchdog_ms=100.0):
    bus = bus_factory(emulator, period_s=0.01, watchdog_ms=watchdog_ms)
    bus.config()
    bus.request_op()
    return bus


def _cycle(bus, heartbeat, command=COMMAND):
    """One raw process-data cycle (the heartbeat is the test's, not EtherCatIO's)."""
    result = bus.exchange({"output_slave": RX.encode({"heartbeat": heartbeat, **command}),
                           "input_slave": IN_RX.encode({})})
    raw = result.inputs["output_slave"]
    return TX.decode(raw) if raw is not None else None


def _run(bus, seconds, heartbeat=lambda k: 7, period_s=0.01):
    """Cycles for `seconds`; returns [(time since start, decoded output-slave TxPDO)]."""
    start = time.monotonic()
    seen, k = [], 0
    while time.monotonic() - start < seconds:
        tx = _cycle(bus, heartbeat(k))
        if tx is not None:
            seen.append((time.monotonic() - start, tx))
        k += 1
        time.sleep(max(0.0, start + k * period_s - time.monotonic()))
    return seen


def test_outputs_stay_neutral_until_the_heartbeat_moves(emulator, bus_factory):
    bus = _op(bus_factory, emulator)
    frozen = _run(bus, 0.5)                                          # OP, command, heartbeat constant
    assert len(frozen) > 10
    for _, tx in frozen:
        assert tx["forced_neutral"] and tx["heartbeat_lost"]
        assert {k: tx[k] for k in NEUTRAL} == NEUTRAL
    assert not frozen[-1][1]["not_op"]                               # the firmware has seen OP
    assert _ticks(emulator) == NEUTRAL_PULSES
    moving = _run(bus, 0.5, heartbeat=lambda k: 8 + k)
    last = moving[-1][1]
    assert not last["forced_neutral"] and {k: last[k] for k in APPLIED_COMMAND} == APPLIED_COMMAND
    assert _ticks(emulator) == COMMAND_PULSES                        # the valves really move


def test_neutral_within_the_firmwares_heartbeat_timeout_after_the_heartbeat_stops(emulator, bus_factory):
    timeout_s = firmware_lib.load().ccs_heartbeat_timeout_us() * 1e-6
    bus = _op(bus_factory, emulator)
    _run(bus, 0.4, heartbeat=lambda k: 1 + k)
    # frames keep coming (the SM watchdog stays happy), only the heartbeat stands still
    seen = _run(bus, timeout_s + 0.3)
    assert not seen[0][1]["forced_neutral"]
    lost_at = next(t for t, tx in seen if tx["heartbeat_lost"])
    print(f"[figure] heartbeat_lost {lost_at * 1000:.0f} ms after the heartbeat stopped "
          f"(firmware timeout {timeout_s * 1000:.0f} ms, master cycle 10 ms)")
    assert all(not tx["heartbeat_lost"] for t, tx in seen if t < 0.5 * timeout_s)
    # detection happens at the firmware's timeout: not early, and late only by scheduling slack
    assert 0.5 * timeout_s <= lost_at <= timeout_s + 0.1, f"heartbeat_lost after {lost_at * 1000:.0f} ms"
    last = seen[-1][1]
    assert last["forced_neutral"] and not last["watchdog_expired"]
    assert {k: last[k] for k in NEUTRAL} == NEUTRAL
    assert _ticks(emulator) == NEUTRAL_PULSES


def test_watchdog_expired_only_in_op_as_the_firmware_sets_it(emulator, bus_factory):
    bus = bus_factory(emulator, period_s=0.01, watchdog_ms=50.0)
    bus.config()                                                     # SAFEOP: no output frames
    time.sleep(0.3)
    wd_status = int.from_bytes(bus.slave(0)._fprd(0x0440, 2), "little")
    safeop = TX.decode(bus.slave(0)._fprd(0x1200, TX.size))
    assert wd_status & 1 == 0, "the ESC's watchdog has expired in SAFEOP"
    assert safeop["not_op"] and safeop["forced_neutral"]
    assert not safeop["watchdog_expired"]                           # the firmware flags it in OP only
    bus.request_op()
    _run(bus, 0.3, heartbeat=lambda k: 1 + k)
    stopped = TX.decode(bus.slave(0)._fprd(0x1200, TX.size))
    assert not stopped["watchdog_expired"] and not stopped["forced_neutral"]
    time.sleep(0.25)                                                 # master silent, ESC stays OP
    after = TX.decode(bus.slave(0)._fprd(0x1200, TX.size))
    assert after["watchdog_expired"] and after["forced_neutral"] and not after["not_op"]
    assert {k: after[k] for k in NEUTRAL} == NEUTRAL


def test_pca9685_fault_is_reported_without_forced_neutral_as_the_firmware_does(emulator, bus_factory):
    bus = _op(bus_factory, emulator)
    running = _run(bus, 0.4, heartbeat=lambda k: 1 + k)[-1][1]
    assert not running["pca_fault"] and running["pca_errors"] == 0
    assert emulator.command("device-fault output_slave pca absent on").startswith("ok")
    faulted = _run(bus, 0.4, heartbeat=lambda k: 100 + k)[-1][1]
    assert faulted["pca_fault"] and faulted["pca_errors"] > 0
    # The firmware keeps supervising the master: a PCA9685 fault is no comm fault, so it does
    # not set forced_neutral and applied_* stay what it tries to apply.
    assert not faulted["forced_neutral"]
    assert {k: faulted[k] for k in APPLIED_COMMAND} == APPLIED_COMMAND
    assert emulator.command("device-fault output_slave pca absent off").startswith("ok")
    back = _run(bus, 0.5, heartbeat=lambda k: 200 + k)[-1][1]
    assert not back["pca_fault"] and back["pca_reinits"] >= 1
    assert _ticks(emulator) == COMMAND_PULSES                        # re-initialised and driven again
