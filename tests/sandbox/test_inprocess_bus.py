"""The in-process Bus back end: the master logic above the Bus (identity and size checks, AL
state machine, WKC validity, recovery, EtherCatIO, the control loop) without root."""
from __future__ import annotations

import pytest

from cranecat.control import make_controller
from cranecat.emu.build import build_segment
from cranecat.ethercat import BusConfig, EtherCatIO, SegmentMismatchError, expected_segment, open_bus
from cranecat.ethercat.eeprom import image_identity, read_sii
from cranecat.ethercat.states import AlState
from cranecat.session.loop import run_loop
from cranecat.sim.scenarios import make_scenario

PERIOD = 0.01


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


def _bus(clock: FakeClock, **kwargs):
    bus = open_bus("inprocess", "emulated", BusConfig(period_s=PERIOD), clock=clock, sleep=clock.advance, **kwargs)
    bus.open()
    return bus


class ClockedIO:
    """EtherCatIO with the fake clock advanced one period per cycle (firmware time runs)."""

    def __init__(self, io: EtherCatIO, clock: FakeClock):
        self.io, self.clock = io, clock

    def exchange(self, outputs, now_s):
        self.clock.advance(PERIOD)
        return self.io.exchange(outputs, now_s)


def test_config_finds_the_yaml_segment_and_reaches_op():
    clock = FakeClock()
    bus = _bus(clock)
    found = bus.config()
    expected = expected_segment()
    assert [(f.name, f.product_code, f.input_bytes, f.output_bytes) for f in found] == \
        [(e.name, e.product_code, e.input_bytes, e.output_bytes) for e in expected]
    assert all(s.state == AlState.SAFEOP for s in bus.state())
    bus.request_op()
    assert all(s.state == AlState.OP for s in bus.state())
    result = bus.exchange({})
    assert result.ok and result.inputs["input_slave"] is not None
    bus.close()


def test_a_foreign_segment_is_refused():
    clock = FakeClock()
    wrong = [e.__class__(**{**e.__dict__, "product_code": 0xDEADBEEF}) for e in expected_segment()]
    bus = _bus(clock, expected=wrong)
    with pytest.raises(SegmentMismatchError) as info:
        bus.config()
    assert "product code expected 0xDEADBEEF" in str(info.value)


def test_closed_loop_over_the_bus_interface_tracks_the_path():
    """run_loop -> EtherCatIO -> Bus -> emulated ESCs -> firmware models -> plant, in process."""
    clock = FakeClock()
    bus = _bus(clock)
    bus.config()
    bus.request_op()
    io = EtherCatIO(bus, pace=False)
    controller = make_controller("cranecat", dt=PERIOD)
    scenario = make_scenario("path", controller.config)
    log = run_loop(ClockedIO(io, clock), controller, scenario, PERIOD, duration_s=12.0)
    bus.close()
    assert io.stats.wkc_errors == 0
    modes = log.columns["mode"]
    assert modes[-1] == 2                  # Auto at the end: every sensor healthy through the bus
    errors = [abs(r - m) for r, m, mode in zip(log.columns["x_ref"], log.columns["x"], modes) if mode == 2]
    assert len(errors) > 300 and max(errors[-200:]) < 0.01


def test_a_lost_slave_is_reported_and_brought_back():
    clock = FakeClock()
    emulated = build_segment(app="plant", clock=clock)
    bus = _bus(clock, emulated=emulated)
    bus.config()
    bus.request_op()
    io = EtherCatIO(bus, pace=False)
    outputs = {"output_slave": {}, "input_slave": {}}
    for k in range(5):
        clock.advance(PERIOD)
        assert io.exchange(outputs, k * PERIOD)["input_slave"] is not None
    emulated.segment.unplug(1)             # the input slave's cable
    clock.advance(PERIOD)
    assert io.exchange(outputs, 0.05)["input_slave"] is None
    assert any(e.what == "lost" and e.position == 1 for _, e in io.events)
    emulated.segment.plug(1)
    for k in range(20):
        clock.advance(PERIOD)
        inputs = io.exchange(outputs, 0.06 + k * PERIOD)
    assert inputs["input_slave"] is not None
    assert any(e.what == "recovered" and e.position == 1 for _, e in io.events)


def test_eeprom_reads_through_the_bus_interface():
    """What `cranecat eeprom read` does, on the Bus interface only."""
    clock = FakeClock()
    bus = _bus(clock)
    bus.scan()
    data = read_sii(bus.slave(1), 64)
    assert image_identity(data).product_code == expected_segment()[1].product_code
