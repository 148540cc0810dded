"""Operator input and lamps from the control box records (seed-facts §2)."""
from __future__ import annotations

from cranecat.control.joystick import OperatorInput, normalise
from cranecat.control import ControlConfig
from cranecat.ethercat.control_box import ControlBox


def _records(auto=False, manual=False, lx=16265, ch1_error=False, fault=None):
    analog = {f"ch{n}_{f}": False for n in range(1, 6) for f in ("underrange", "overrange", "error")}
    if fault:
        analog[fault] = True
    analog.update({"ch1_value": lx, "ch2_value": 16369, "ch3_value": 16370, "ch4_value": 16365, "ch1_error": ch1_error})
    coupler = {f"ch{n}": False for n in range(1, 9)}
    coupler.update({"ch3": auto, "ch4": manual})
    return {"box_coupler": coupler, "box_analog": analog}


def test_lamps_red_while_a_selector_is_on_green_otherwise_off_at_stop():
    box = ControlBox()
    box.update(_records())
    assert box.lamp_outputs() == {"box_coupler": {"ch9": True, "ch10": False}}
    box.update(_records(manual=True))
    assert box.lamp_outputs() == {"box_coupler": {"ch9": False, "ch10": True}}
    box.update(_records(auto=True, ch1_error=True))     # Auto blocked, but the selector is on
    assert box.lamp_outputs()["box_coupler"]["ch10"] is True
    assert box.lamp_outputs(on=False) == {"box_coupler": {"ch9": False, "ch10": False}}


def test_an_el3255_error_or_a_silent_terminal_is_a_lost_wire():
    config = ControlConfig.load(None, "cranecat").joystick
    box = ControlBox()
    op = box.operator(OperatorInput())
    box.update(_records(auto=True, lx=20469))
    op = box.operator(OperatorInput())
    assert op.auto and normalise(op, config).left_x == 1.0
    box.update(_records(auto=True, lx=20469, ch1_error=True))
    op = box.operator(OperatorInput())
    assert op.joystick_raw[0] == 0 and not op.auto and box.reading.lost == ("left_x",)
    records = _records(auto=True, manual=False)
    records["box_analog"] = None                         # the EL3255 did not answer
    box.update(records)
    op = box.operator(OperatorInput())
    assert op.joystick_raw == (0, 0, 0, 0) and not op.auto
    records = _records(manual=True, lx=20469)
    records["box_coupler"] = None                        # no coupler: no selector
    box.update(records)
    op = box.operator(OperatorInput())
    assert not op.manual and not op.auto


def test_underrange_and_overrange_are_lost_wires_too():
    box = ControlBox()
    for fault, axis in (("ch2_underrange", 1), ("ch4_overrange", 3)):
        box.update(_records(auto=True, fault=fault))
        op = box.operator(OperatorInput())
        assert op.joystick_raw[axis] == 0 and not op.auto
        assert [r for n, r in enumerate(op.joystick_raw) if n != axis] != [0, 0, 0]
