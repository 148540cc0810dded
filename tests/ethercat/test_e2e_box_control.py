"""`cranecat run` on the crane's bus: the emulated control box (EK1818 + EL3255) drives the
real master's control loop; its lamps show the mode. The box is operated through the
emulator's control socket at chosen loop times (the progress callback runs every 1/20 of
the session)."""
from __future__ import annotations

import pytest

from cranecat.control.base import MODE_CODES
from cranecat.ethercat import SegmentMismatchError
from cranecat.session.bus_session import run_session

pytestmark = pytest.mark.usefixtures("needs_netns")

NEUTRAL_APPLIED = "applied=350,350,350,350,335,340"


def _scheduled(emulator, plan):
    """progress callback: send each (t, command) once the loop reached t; keep the replies."""
    replies: dict[float, str] = {}

    def progress(now_s, _duration_s):
        for t, command in plan:
            if now_s >= t and t not in replies:
                replies[t] = emulator.command(command)
    return progress, replies


def _status_of(emulator, key):
    return next(part for part in emulator.command("status").split(" | ") if f"key={key}" in part)


@pytest.fixture
def crane(make_emulator):
    return make_emulator("--segment", "crane")


def test_manual_mode_from_the_box_moves_each_servo_as_the_seed_maps_it(crane):
    plan = [(0.0, "box manual_selector 1"), (0.8, "box left_x 20469"),
            (1.6, "box left_x neutral"), (1.61, "box left_y 20436"),
            (2.4, "box left_y neutral"), (2.41, "box right_x 20481"),
            (3.2, "box right_x neutral"), (3.21, "box right_y 20342"),
            (4.0, "box right_y neutral"), (4.01, "box button_left 1"), (4.02, "box button_right 1"),
            (4.8, "box button_left 0"), (4.81, "box button_right 0"), (4.82, "box left_x 20469"),
            (5.6, "box left_x.error 1"), (6.4, "box")]
    progress, replies = _scheduled(crane, plan)
    run = run_session(crane.iface, mode="manual", duration_s=8.0, netns=crane.segment.namespace,
                      segment="crane", progress=progress)
    c, t = run.log.columns, run.log.columns["t"]
    assert all(r.startswith("ok") for r in replies.values()), replies
    assert {m for m, tt in zip(c["mode"], t) if tt > 0.3} == {MODE_CODES["manual"]}

    def during(name, lo, hi):
        """The values in a phase; a cycle whose frame got lost on a loaded host reads as a lost
        wire (neutral), so a phase may hold its commanded value and neutral."""
        return {v for v, tt in zip(c[name], t) if lo + 0.3 <= tt < hi}

    def mostly(name, lo, hi):
        values = [v for v, tt in zip(c[name], t) if lo + 0.3 <= tt < hi]
        return max(set(values), key=values.count)
    # seed mapping at full deflection (+1): LX -> servo 1 (408), LY -> servo 2 (420),
    # RX -> servo 3 (430), RY -> servo 4 (420); left button telescope 340 - 80, right button claw 325 + 80
    assert mostly("cmd1", 0.8, 1.6) == 408 and during("cmd2", 0.8, 1.6) == {350}
    assert mostly("cmd2", 1.6, 2.4) == 420 and during("cmd1", 1.6, 2.4) == {351}
    assert mostly("cmd3", 2.4, 3.2) == 430
    assert mostly("cmd4", 3.2, 4.0) == 420
    assert mostly("cmd6", 4.0, 4.8) == 260 and mostly("cmd5", 4.0, 4.8) == 405
    assert mostly("cmd1", 4.8, 5.6) == 408
    # EL3255 error bit on channel 1: the lost-wire rule, raw 0 -> no deflection
    assert during("cmd1", 5.6, 8.0) == {351}
    assert "lamp_green=0 lamp_red=1" in replies[6.4]                  # a selector is on: red
    assert "lamp_green=0 lamp_red=0" in crane.command("box")          # loop stopped: off


def test_auto_selector_starts_the_path_and_an_el3255_error_stops_auto(crane):
    plan = [(0.4, "box"), (0.8, "box auto_selector 1"), (2.4, "box"), (4.0, "box right_y.error 1")]
    progress, replies = _scheduled(crane, plan)
    run = run_session(crane.iface, mode="path", duration_s=6.0, netns=crane.segment.namespace,
                      segment="crane", progress=progress)
    c, t = run.log.columns, run.log.columns["t"]
    modes = dict(zip(t, c["mode"]))
    assert modes[0.5] == MODE_CODES["idle"]
    auto = [tt for tt, m in modes.items() if m == MODE_CODES["auto"]]
    assert auto and 0.8 <= auto[0] < 1.5 and auto[-1] < 4.5
    assert any(p and 1.0 < tt < 4.0 for p, tt in zip(c["path_running"], t))          # the path started
    assert all(m == MODE_CODES["idle"] for tt, m in modes.items() if tt > 4.5)     # lost wire: no Auto
    assert "lamp_green=1 lamp_red=0" in replies[0.4]                  # no selector: green
    assert "lamp_green=0 lamp_red=1" in replies[2.4]


def test_unplugging_the_box_leaves_the_valves_neutral_and_the_master_recovers(crane):
    plan = [(0.0, "box manual_selector 1"), (0.01, "box left_x 20469"), (2.0, "unplug 0"),
            (2.8, "status"), (3.2, "plug 0")]
    progress, replies = _scheduled(crane, plan)
    run = run_session(crane.iface, mode="manual", duration_s=8.0, netns=crane.segment.namespace,
                      segment="crane", progress=progress)
    assert replies[2.0] == "ok unplugged 0" and replies[3.2] == "ok plugged 0"
    assert NEUTRAL_APPLIED in replies[2.8]                  # heartbeat / watchdog: valves neutral
    c, t = run.log.columns, run.log.columns["t"]
    while_out = {v for v, tt in zip(c["cmd1"], t) if 2.3 <= tt < 3.2}
    assert while_out <= {350, 351}          # nothing answers: Idle (350) or Manual at u = 0 (351)
    assert c["cmd1"][-1] == 408 and c["applied1"][-1] == 408   # box and output slave back
    assert run.bus.lost_frames > 0


def test_a_bus_without_the_box_is_refused_with_one_line_per_position(emulator):
    with pytest.raises(SegmentMismatchError) as info:
        run_session(emulator.iface, mode="manual", duration_s=1.0, netns=emulator.segment.namespace,
                    segment="crane")
    text = str(info.value)
    lines = info.value.problems
    assert text.startswith("segment does not match esi/segment.yaml")
    assert lines[0].startswith("slave count: expected 4")
    assert "slave 1 (EK1818): box_coupler not on the bus (expected EK1818 vendor 0x00000002 product 0x071A2C52" in lines[1]
    assert "slave 2 (EL3255): box_analog not on the bus" in lines[2]
    assert lines[3] == ("slave 3 (CRANECAT_OUTPUT): expected output_slave here (CRANECAT_OUTPUT vendor 0x0000079A "
                        "product 0x0CC00002 revision 0x00010000), found it at slave 1")
    assert "slave 4 (CRANECAT_INPUT): expected input_slave here" in lines[4] and len(lines) == 5
    assert "use --segment bench" in text


def test_an_el3255_pulled_off_the_ebus_is_a_lost_wire_while_the_crane_slaves_keep_working(crane):
    plan = [(0.0, "box manual_selector 1"), (0.01, "box left_x 20469"), (2.0, "pull 1"),
            (2.8, "status"), (3.2, "plug 1")]
    progress, replies = _scheduled(crane, plan)
    run = run_session(crane.iface, mode="manual", duration_s=7.0, netns=crane.segment.namespace,
                      segment="crane", progress=progress)
    assert replies[2.0] == "ok pulled 1" and replies[3.2] == "ok plugged 1"
    assert "key=box_analog" in replies[2.8] and "pos=1 key=box_analog state=0x08(OP) alcode=0x0000 station=0x1002 linked=0" in replies[2.8]
    c, t = run.log.columns, run.log.columns["t"]
    out = [(v, a) for v, a, tt in zip(c["cmd1"], c["applied1"], t) if 2.4 <= tt < 3.2]
    assert {v for v, _ in out} == {351}                     # EL3255 silent: no deflection
    assert {a for _, a in out} - {0} == {351}               # ... and the output slave applied it
    assert sum(1 for _, a in out if a == 351) > len(out) // 2
    assert c["cmd1"][-1] == 408 and c["applied1"][-1] == 408
    assert any("box_analog" in e or "EL3255" in e for e in run.events)
