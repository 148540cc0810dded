"""EtherCatIO and the working-counter attribution, with fakes (no network)."""
from __future__ import annotations

from cranecat.ethercat.bus import BusConfig, ExchangeResult, RecoveryEvent
from cranecat.ethercat.io import EtherCatIO
from cranecat.ethercat.pysoem_bus import PysoemBus, wkc_contribution
from cranecat.ethercat.segment import expected_segment
from cranecat.pdo import codec


class FakeBus:
    """Records what EtherCatIO hands it; answers with scripted working counters."""

    def __init__(self, wkcs):
        self.options = BusConfig(period_s=0.01)
        self.expected = expected_segment()
        self.sent = []
        self.maintained = 0
        self._wkcs = list(wkcs)
        self.degraded = False

    def exchange(self, outputs):
        self.sent.append(outputs)
        wkc = self._wkcs.pop(0)
        good = wkc == 6
        inputs = {
            "output_slave": codec("output_slave", "tx").encode({"heartbeat_echo": 7, "applied_slew": 350}) if good else None,
            "input_slave": codec("input_slave", "tx").encode({"sample_counter": 42, "tof_mm": 100.5}) if good else None,
        }
        return ExchangeResult(wkc, 6, inputs, 0.0002)

    def maintain(self):
        self.maintained += 1
        return [RecoveryEvent(1, "CRANECAT_INPUT", "lost", "does not answer")]


def test_encodes_outputs_decodes_inputs_and_counts_cycles():
    bus = FakeBus([6])
    io = EtherCatIO(bus, pace=False)
    outputs = {"output_slave": {"heartbeat": 5, "servo_slew": 400}, "input_slave": {"command": 1, "command_seq": 2}}
    inputs = io.exchange(outputs, 0.0)
    sent = bus.sent[0]
    assert codec("output_slave", "rx").decode(sent["output_slave"])["servo_slew"] == 400
    assert codec("output_slave", "rx").decode(sent["output_slave"])["heartbeat"] == 5
    assert codec("input_slave", "rx").decode(sent["input_slave"]) == {"command": 1, "command_seq": 2}
    assert inputs["input_slave"]["sample_counter"] == 42
    assert inputs["input_slave"]["tof_mm"] == 100.5
    assert inputs["output_slave"]["applied_slew"] == 350
    assert io.stats.cycles == 1 and io.stats.wkc_errors == 0 and bus.maintained == 0


def test_heartbeat_is_supplied_when_the_caller_has_none():
    bus = FakeBus([6, 6, 6])
    io = EtherCatIO(bus, pace=False)
    for _ in range(3):
        io.exchange({"output_slave": {}, "input_slave": {}}, 0.0)
    beats = [codec("output_slave", "rx").decode(s["output_slave"])["heartbeat"] for s in bus.sent]
    assert beats == [1, 2, 3]


def test_failed_cycle_returns_none_and_triggers_recovery():
    bus = FakeBus([3, 6])
    io = EtherCatIO(bus, pace=False)
    first = io.exchange({"output_slave": {}, "input_slave": {}}, 0.0)
    assert first == {"output_slave": None, "input_slave": None}
    assert bus.maintained == 1
    assert [(cycle, e.what) for cycle, e in io.events] == [(1, "lost")]
    second = io.exchange({"output_slave": {}, "input_slave": {}}, 0.01)
    assert second["input_slave"] is not None and bus.maintained == 1
    assert io.stats.wkc_errors == 1


class _Slave:
    def __init__(self, data):
        self.input = data


class _Master:
    expected_wkc = 6

    def __init__(self):
        self.slaves = [_Slave(b"\x01" * 20), _Slave(b"\x02" * 54)]


class _Supervisor:
    def __init__(self, down):
        self.down = set(down)
        self.lost = set()


def _bus_with(down):
    bus = PysoemBus("none0", expected=expected_segment())
    bus._master = _Master()
    bus._supervisor = _Supervisor(down)
    return bus


def test_wkc_contribution_follows_soem_lrw_rule():
    assert wkc_contribution(20, 14) == 3
    assert wkc_contribution(4, 0) == 1
    assert wkc_contribution(0, 2) == 2


def test_all_up_inputs_valid_only_at_full_working_counter():
    bus = _bus_with(down=())
    assert bus._valid_inputs(6) == {"output_slave": b"\x01" * 20, "input_slave": b"\x02" * 54}
    assert bus._valid_inputs(3) == {"output_slave": None, "input_slave": None}
    assert bus._valid_inputs(-1) == {"output_slave": None, "input_slave": None}


def test_with_a_slave_known_down_the_others_are_valid_from_their_share_on():
    bus = _bus_with(down={1})
    assert bus._valid_inputs(3) == {"output_slave": b"\x01" * 20, "input_slave": None}
    assert bus._valid_inputs(6) == {"output_slave": b"\x01" * 20, "input_slave": None}  # SAFEOP+ERROR still counts
    assert bus._valid_inputs(2) == {"output_slave": None, "input_slave": None}


def test_servo_commands_are_clamped_to_the_yaml_limits_before_encoding():
    from cranecat.pdo import clamp_servo_record, servo_limits

    limits = {name: (lo, hi, neutral) for name, lo, hi, neutral in servo_limits()}
    rec = clamp_servo_record({"heartbeat": 9, "servo_slew": 0, "servo_jib": 249, "servo_rotator": 451,
                              "servo_boom": 65535, "servo_claw": float("nan"), "servo_telescope": 300.6})
    assert rec == {"heartbeat": 9, "servo_slew": 0, "servo_jib": limits["servo_jib"][0],
                   "servo_rotator": limits["servo_rotator"][1], "servo_boom": limits["servo_boom"][1],
                   "servo_claw": limits["servo_claw"][2], "servo_telescope": 301}
    bus = FakeBus([6])
    io = EtherCatIO(bus, pace=False)
    io.exchange({"output_slave": {"servo_boom": 65535, "servo_jib": -4}, "input_slave": {}}, 0.0)
    sent = codec("output_slave", "rx").decode(bus.sent[0]["output_slave"])
    assert sent["servo_boom"] == limits["servo_boom"][1] and sent["servo_jib"] == limits["servo_jib"][0]


def test_outputs_go_neutral_from_the_second_cycle_without_valid_inputs():
    from cranecat.pdo import servo_limits

    neutral = {name: n for name, lo, hi, n in servo_limits()}
    bus = FakeBus([6, 3, 3, 3, 6, 6])
    io = EtherCatIO(bus, pace=False)
    command = {name: hi for name, lo, hi, n in servo_limits()}
    for _ in range(6):
        io.exchange({"output_slave": command, "input_slave": {}}, 0.0)
    rx = codec("output_slave", "rx")
    sent = [rx.decode(s["output_slave"]) for s in bus.sent]
    is_neutral = [all(s[k] == neutral[k] for k in neutral) for s in sent]
    # cycle 1 ok; 2 lost (the controller may ride through one); 3 still commanded (1 invalid
    # before it), 4 and 5 neutral (2 and 3 invalid before them); 6 commanded again.
    assert is_neutral == [False, False, False, True, True, False]
    beats = [s["heartbeat"] for s in sent]
    assert beats == sorted(beats) and len(set(beats)) == 6      # the heartbeat keeps counting
    assert [(o.cycles, o.wkc_errors) for o in io.outages] == [(3, 3)]
