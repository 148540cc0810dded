"""Every safety limit of the host controllers, as behaviour: tilt window, workspace box, joint
end stops, servo clamp. Each test drives a controller past its limit and fails without it."""
from __future__ import annotations

import pytest

from cranecat.control import ControlConfig, CranecatController, OperatorInput
from cranecat.control.joystick import neutral_raw, raw_for
from cranecat.control.seed_controller import SeedController
from cranecat.control.valve_model import InverseValve
from cranecat.kinematics import forward_xyz
from cranecat.pdo.servo import COUNT_MAX, COUNT_MIN, LIMITS
from control_helpers import Q0, record

CFG = ControlConfig.load(None, "cranecat")
SEED_CFG = ControlConfig.load(None, "seed")
DT = 0.01


def _stick(config: ControlConfig, axis: str, u: float) -> tuple[int, int, int, int]:
    raw = list(neutral_raw(config.joystick))
    raw[("left_x", "left_y", "right_x", "right_y").index(axis)] = raw_for(config.joystick, axis, u)
    return tuple(raw)


def _auto(controller, q, cycles: int, op: OperatorInput, tilt_deg: float = 0.0, start: int = 0):
    out = None
    for k in range(start, start + cycles):
        out = controller.step({"input_slave": record(q, counter=k, tilt_deg=tilt_deg)}, op, k * DT)
    return out


def test_tilt_beyond_the_window_is_held_at_the_limit():
    limit = CFG.cranecat.tilt_limit_deg
    c = CranecatController(CFG)
    op = OperatorInput(auto=True, heave=True)
    _auto(c, Q0, 5, op)                                  # enter Auto with heave at zero tilt
    inside = _auto(c, Q0, 1, op, tilt_deg=0.5 * limit, start=5)
    assert inside.tilt_deg == pytest.approx(0.5 * limit)
    for tilt in (limit + 25.0, -(limit + 25.0)):
        out = _auto(c, Q0, 1, op, tilt_deg=tilt, start=6)
        assert out.tilt_deg == pytest.approx(limit if tilt > 0 else -limit)


@pytest.mark.parametrize("axis, u, index, side", [
    ("left_y", 1.0, 0, 1), ("left_y", -1.0, 0, 0), ("right_y", -1.0, 2, 1), ("right_y", 1.0, 2, 0)])
def test_joystick_reference_stops_at_the_workspace_box(axis, u, index, side):
    """20 s of full stick toward one face of the box moves the reference 0.4 m; it must stop
    at the face (one cycle's step over it at most)."""
    c = CranecatController(CFG)
    op = OperatorInput(auto=True, joystick_raw=_stick(CFG, axis, u))
    start = forward_xyz(*Q0)
    box = CFG.workspace
    assert box[index][0] < start[index] < box[index][1]
    out = None
    for k in range(2000):
        out = c.step({"input_slave": record(Q0, counter=k)}, op, k * DT)
        step = CFG.joystick.cartesian_speed * DT
        assert box[index][0] - step - 1e-9 <= out.pos_ref[index] <= box[index][1] + step + 1e-9
    face = box[index][side]
    assert out.pos_ref[index] == pytest.approx(face, abs=CFG.joystick.cartesian_speed * DT + 1e-9)


def _slew_commands(controller_factory, config, q):
    """The slew command u / w with the slew stick pushed each way while q1 sits at q[0]."""
    commands = {}
    for u in (1.0, -1.0):
        c = controller_factory()
        _auto(c, q, 3, OperatorInput(auto=True))     # sticks neutral: the reference takes the tool point
        out = _auto(c, q, 5, OperatorInput(auto=True, joystick_raw=_stick(config, "left_x", u)), start=3)
        commands[u] = out.u[0]
    return commands


@pytest.mark.parametrize("name", ["cranecat", "seed"])
@pytest.mark.parametrize("end", [0, 1])
def test_joint_at_its_end_stop_gets_no_command_toward_it(name, end):
    config = CFG if name == "cranecat" else SEED_CFG
    factory = (lambda: CranecatController(config)) if name == "cranecat" else (lambda: SeedController(config))
    lo, hi = config.joint_limits[0]
    free = _slew_commands(factory, config, Q0)
    assert free[1.0] != 0.0 and free[-1.0] != 0.0 and (free[1.0] > 0) != (free[-1.0] > 0)
    at_stop = (lo - 0.01, *Q0[1:]) if end == 0 else (hi + 0.01, *Q0[1:])
    commands = _slew_commands(factory, config, at_stop)
    # One stick direction drives into the stop: its command is exactly 0; the other moves away.
    assert sorted(commands.values(), key=abs)[0] == 0.0, commands
    away = [v for v in commands.values() if v != 0.0]
    assert len(away) == 1 and (away[0] > 0 if end == 0 else away[0] < 0), commands


def test_servo_limits_come_from_the_yaml():
    assert set(LIMITS) == {"servo_slew", "servo_jib", "servo_rotator", "servo_boom", "servo_claw",
                           "servo_telescope"}
    assert (COUNT_MIN, COUNT_MAX) == (250, 450)       # esi/slaves.yaml: min 250, max 450


@pytest.mark.parametrize("name", ["slew", "boom", "jib", "telescope"])
def test_valve_count_is_clamped_to_the_servo_range(name):
    """Far more velocity than the valve can give still sends a count the slave accepts."""
    valve = InverseValve(CFG.cranecat.valves[name], 1.0, 0.0)
    counts = {valve.command(w, 0.1, 0.0, 0.0, DT) for w in (-50.0, -5.0, 5.0, 50.0)}
    assert min(counts) == COUNT_MIN and max(counts) == COUNT_MAX


def test_cranecat_controller_counts_stay_in_the_servo_range_far_from_the_reference():
    """A reference far from the measured joints (the crane dragged away) saturates every valve;
    the counts stay in [min, max] of esi/slaves.yaml. The command limits are raised so the
    loop asks for more than the servo range whatever the valve estimators have learnt."""
    from dataclasses import replace
    c = CranecatController(replace(CFG, cranecat=replace(CFG.cranecat, velocity_limit=(3.0, 3.0, 3.0, 0.1))))
    op = OperatorInput(auto=True)
    _auto(c, Q0, 5, op)
    far = (Q0[0] + 0.8, Q0[1] - 0.6, Q0[2] + 0.8, Q0[3])
    for k in range(5, 50):
        out = c.step({"input_slave": record(far, counter=k)}, op, k * DT)
        for channel, count in zip(LIMITS, out.counts):
            lo, hi = LIMITS[channel]
            assert lo <= count <= hi, (channel, count)
    assert COUNT_MIN in out.counts or COUNT_MAX in out.counts
