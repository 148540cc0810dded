"""The real SOEM master (pysoem) against the emulated segment, in a private namespace."""
from __future__ import annotations

import pytest

from cranecat.ethercat import AlState, SegmentMismatchError, expected_segment
from cranecat.ethercat.io import EtherCatIO

from .conftest import REFERENCE

pytestmark = pytest.mark.usefixtures("needs_netns")


def neutral_outputs():
    return {"output_slave": {}, "input_slave": {}}  # 0 = "no command" = neutral on every channel


def test_finds_both_slaves_with_yaml_identities_maps_sizes_and_reaches_op(emulator, bus_factory):
    bus = bus_factory(emulator, period_s=0.01)
    found = bus.config()
    expected = expected_segment()
    assert [s.name for s in found] == ["CRANECAT_OUTPUT", "CRANECAT_INPUT"]
    for exp, got in zip(expected, found):
        assert (got.vendor_id, got.product_code, got.revision) == (exp.vendor_id, exp.product_code, exp.revision)
        assert (got.input_bytes, got.output_bytes) == (exp.input_bytes, exp.output_bytes)
    assert [(s.input_bytes, s.output_bytes) for s in found] == [(20, 14), (54, 2)]
    assert bus.expected_wkc == 6  # LRW: 3 per slave with inputs and outputs
    # Both slaves have outputs, so both carry the armed process-data watchdog.
    assert [bus.watchdog_ms(i) for i in range(2)] == [50.0, 50.0]
    bus.request_op()
    assert [s.state for s in bus.state()] == [AlState.OP, AlState.OP]


def _ten_thousand_cycles(io, emulator):
    from cranecat.realtime import fifo_priority, set_fifo, steady_gc

    valid = 0
    set_fifo(emulator.process.pid, 39)  # 1 kHz on a shared 2-core host: keep both ahead of batch jobs
    with fifo_priority(40), steady_gc():
        for k in range(10_000):
            inputs = io.exchange(neutral_outputs(), k * 0.001)
            valid += all(v is not None for v in inputs.values())
    return valid, inputs


def test_ten_thousand_cycles_at_1khz_without_wkc_errors(emulator, bus_factory):
    bus = bus_factory(emulator, period_s=0.001, watchdog_ms=50.0)
    bus.config()
    bus.request_op()
    # A frame that misses its 20 ms receive window on a shared, non-RT CI host says nothing about
    # the protocol; a miscounted one does. So one more run of 10k is allowed, only after a run
    # whose every error was a missing frame.
    for attempt in (1, 2):
        io = EtherCatIO(bus)
        valid, inputs = _ten_thousand_cycles(io, emulator)
        summary = io.stats.summary()
        print(f"\nrun {attempt}: " + "\n".join(summary.lines()) + f"\noverruns {io.overruns}")
        assert summary.cycles == 10_000
        assert summary.wkc_errors == summary.lost_frames, "a frame came back with a wrong working counter"
        if summary.wkc_errors == 0:
            break
    assert summary.wkc_errors == 0 and summary.lost_frames == 0
    assert valid == 10_000
    assert io.events == []
    # The input slave's sample counter advanced: the data are live, not a stale buffer.
    assert inputs["input_slave"]["sample_counter"] > 0


def test_identity_mismatch_names_slave_expected_and_found(make_emulator, bus_factory):
    emu = make_emulator("--sii-input", str(REFERENCE / "INPUT_SLAVE.bin"))
    bus = bus_factory(emu)
    with pytest.raises(SegmentMismatchError) as info:
        bus.config()
    text = str(info.value)
    assert "slave 2 (CRANECAT_INPUT): product code expected 0x0CC00001, found 0xDEADBEEF" in text
    assert "revision expected 0x00010000, found 0x00000001" in text
    assert not any("slave 1" in p for p in info.value.problems)


def _yaml_without_last_input_entry(tmp_path):
    """A copy of esi/slaves.yaml whose input slave lacks its last TxPDO entry (1 byte)."""
    from .conftest import REPO

    lines = (REPO / "esi" / "slaves.yaml").read_text().splitlines(keepends=True)
    victim = next(i for i, line in enumerate(lines) if "name: command_result" in line)
    path = tmp_path / "short.yaml"
    path.write_text("".join(lines[:victim] + lines[victim + 1:]))
    return path


def test_size_mismatch_names_slave_direction_expected_and_found(make_emulator, bus_factory, tmp_path):
    from cranecat.cli.main import main as cranecat

    out = tmp_path / "gen"
    assert cranecat(["gen", "--yaml", str(_yaml_without_last_input_entry(tmp_path)), "--out", str(out)]) == 0
    emu = make_emulator("--sii-input", str(out / "CRANECAT_INPUT.bin"))
    bus = bus_factory(emu)
    with pytest.raises(SegmentMismatchError) as info:
        bus.config()
    assert info.value.problems == [
        "slave 2 (CRANECAT_INPUT): mapped inputs (TxPDO) expected 54 bytes, found 53"
    ]


def _output_slave_tx(bus):
    """The output slave's TxPDO read straight from its SM1 buffer (FPRD: no watchdog trigger)."""
    from cranecat.pdo import codec

    c = codec("output_slave", "tx")
    return c.decode(bus.slave(0)._fprd(0x1200, c.size))


def test_master_stop_drives_output_slave_neutral_within_100ms(emulator, bus_factory):
    import time

    from cranecat.pdo import servo_limits

    bus = bus_factory(emulator, period_s=0.01, watchdog_ms=50.0)
    bus.config()
    bus.request_op()
    io = EtherCatIO(bus)
    command = {name: int(hi) for name, lo, hi, neutral in servo_limits()}  # full deflection
    for k in range(30):
        io.exchange({"output_slave": command, "input_slave": {}}, k * 0.01)
    running = _output_slave_tx(bus)
    assert running["applied_slew"] == command["servo_slew"]
    assert not running["forced_neutral"]
    expiries_before = bus.slave(0)._fprd(0x0442, 1)[0]
    stopped_at = time.monotonic()
    # The master stops here (no more frames): only the SM watchdog can make it safe.
    time.sleep(max(0.0, stopped_at + 0.1 - time.monotonic()))
    after = _output_slave_tx(bus)
    wd_status = int.from_bytes(bus.slave(0)._fprd(0x0440, 2), "little")
    assert wd_status & 1 == 0, "process-data watchdog should have expired"
    assert bus.slave(0)._fprd(0x0442, 1)[0] == expiries_before + 1
    assert after["forced_neutral"] and after["watchdog_expired"]
    neutral = {f"applied_{name.removeprefix('servo_')}": int(n) for name, lo, hi, n in servo_limits()}
    assert {k: after[k] for k in neutral} == neutral


def _cycles_until(io, predicate, limit, outputs=None):
    """Run cycles until predicate(inputs) holds; returns the number of cycles it took."""
    for n in range(1, limit + 1):
        inputs = io.exchange(outputs or neutral_outputs(), 0.0)
        if predicate(inputs):
            return n
    raise AssertionError(f"condition not reached within {limit} cycles; events: {io.events}")


@pytest.mark.parametrize("replug", ["plug 1", "plug 1 reset"])
def test_unplugged_slave_is_lost_within_3_cycles_and_returns_to_op(emulator, bus_factory, replug):
    bus = bus_factory(emulator, period_s=0.01, watchdog_ms=50.0)
    bus.config()
    bus.request_op()
    io = EtherCatIO(bus)
    _cycles_until(io, lambda i: all(v is not None for v in i.values()), 5)
    emulator.command("unplug 1")
    lost_after = _cycles_until(io, lambda i: i["input_slave"] is None, 3)
    assert lost_after <= 3
    # The output slave stays in OP and its data stay valid while the input slave is away.
    _cycles_until(io, lambda i: i["output_slave"] is not None and i["input_slave"] is None, 10)
    assert {e.what for _, e in io.events} >= {"dropped", "lost"}
    emulator.command(replug)
    back_after = _cycles_until(io, lambda i: all(v is not None for v in i.values()), 300)
    assert [s.state for s in bus.state()] == [AlState.OP, AlState.OP]
    whats = [e.what for _, e in io.events]
    assert whats[-1] == "op"
    assert back_after < 300
    # A power-cycled slave lost its watchdog setting; re-configuration armed it again.
    assert bus.watchdog_ms(1) == 50.0
    # After recovery the cycle is clean again.
    errors = io.stats.wkc_errors
    for _ in range(50):
        io.exchange(neutral_outputs(), 0.0)
    assert io.stats.wkc_errors == errors


def test_strict_al_mode_reaches_op_and_reports_al_codes_when_a_transition_fails(make_emulator, bus_factory):
    from cranecat.ethercat import StateError

    emu = make_emulator("--al-mode", "strict")
    bus = bus_factory(emu, period_s=0.01, state_timeout_s=3.0)
    bus.config()
    # SAFEOP -> OP without any process data: a strict slave waits for outputs, then refuses
    # with the SM-watchdog code. The message names both slaves with state and AL code.
    bus.master.state = AlState.OP
    bus.master.write_state()
    with pytest.raises(StateError) as info:
        bus.wait_for_state(AlState.OP)
    text = str(info.value)
    assert "slave 1 (CRANECAT_OUTPUT) is in SAFEOP+ERROR, AL status 0x001B (Sync manager watchdog)" in text
    assert "slave 2 (CRANECAT_INPUT) is in SAFEOP+ERROR" in text
    assert info.value.slave_position == 0 and info.value.al_status == 0x001B
    # Recovery acknowledges the error and brings both to OP while the cycle runs.
    # (This ESC keeps counting the LRW in SAFEOP+ERROR: the periodic AL-state check finds it.)
    io = EtherCatIO(bus, state_check_s=0.05)
    _cycles_until(io, lambda i: any(e.what == "op" for _, e in io.events) and not bus.degraded, 100)
    assert [s.state for s in bus.state()] == [AlState.OP, AlState.OP]
    assert {"dropped", "ack-error", "request-op"} <= {e.what for _, e in io.events}


NEUTRAL_COUNTS = "350,350,350,350,335,340"


def test_killed_master_process_leaves_the_output_slave_neutral_within_100ms(emulator):
    """The master as its own process (`cranecat run`), killed with SIGKILL mid-session."""
    import signal
    import subprocess
    import sys
    import time

    cmd = [*emulator.segment.exec_prefix(), sys.executable, "-m", "cranecat", "run", "--iface", emulator.iface,
           "--mode", "path", "--period-ms", "10", "--watchdog-ms", "50", "--duration", "60", "--segment", "bench"]
    master = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # wait until the path makes the valves move
            out = emulator.status()[0]
            if out["state"].startswith("0x08") and out["applied"] != NEUTRAL_COUNTS:
                break
            time.sleep(0.05)
        else:
            raise AssertionError(f"master never drove the valves: {emulator.status()}")
        killed_at = time.monotonic()
        master.send_signal(signal.SIGKILL)
        master.wait(5)
        time.sleep(max(0.0, killed_at + 0.1 - time.monotonic()))
        out = emulator.status()[0]
    finally:
        if master.poll() is None:
            master.kill()
            master.wait(5)
    assert out["watchdog_ok"] == "0"
    assert out["applied"] == NEUTRAL_COUNTS
    assert int(out["status"], 16) & 0b101 == 0b101  # forced_neutral + watchdog_expired
