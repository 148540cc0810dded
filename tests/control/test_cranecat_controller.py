"""cranecat controller parts: inverse velocity kinematics, valve inversion, health, limits."""
import math

import pytest

from cranecat.control import AUTO, IDLE, ControlConfig, CranecatController, OperatorInput
from cranecat.control.cranecat_controller import SensorHealth, planned_telescope
from cranecat.control.joint_velocity import joint_rates
from cranecat.control.valve_model import DeadbandAdapter, InverseValve
from cranecat.kinematics import forward_xyz
from cranecat.plant import PlantParams, valve_velocity
from control_helpers import Q0, record

CFG = ControlConfig.load(None, "cranecat")


@pytest.mark.parametrize("q", [Q0, (0.4, -0.6, 0.9, 0.15), (-1.0, 0.2, 1.8, 0.0)])
def test_joint_rates_reproduce_the_cartesian_velocity(q):
    v, q4_dot = (0.01, -0.02, 0.015), 0.004
    rates = joint_rates(q, v, q4_dot)
    h = 1e-6
    moved = forward_xyz(*(qi + h * r for qi, r in zip(q, (*rates, q4_dot))))
    here = forward_xyz(*q)
    assert [(m - p) / h for m, p in zip(moved, here)] == pytest.approx(v, abs=1e-6)


@pytest.mark.parametrize("name", ["slew", "boom", "jib", "telescope"])
@pytest.mark.parametrize("q4", [0.0, 0.12])
def test_inverse_valve_inverts_the_nominal_plant(name, q4):
    valve = PlantParams.load(None).valves[name]
    inverse = InverseValve(CFG.cranecat.valves[name], 1.0, 0.0)
    vmax = min(valve.vmax_pos, valve.vmax_neg) * (1 - valve.vmax_q4_drop * q4 / 0.2)
    for w in (-0.8 * vmax, -0.2 * vmax, 0.05 * vmax, 0.6 * vmax):
        assert valve_velocity(valve, inverse.counts(w, q4), q4) == pytest.approx(w, rel=1e-6)


def test_deadband_adapter_shrinks_only_while_the_joint_limit_cycles():
    adapter = DeadbandAdapter(0.6, 1.0, travel_ratio=1.6, shrink_per_s=0.6, grow_per_s=0.03, floor=0.01)
    for k in range(300):                    # tracking a slow ramp: no change
        adapter.update(0.01 * k * 0.01, 0.01 * k * 0.01, 0.01)
    assert adapter.factor == 1.0
    for k in range(300):                    # oscillating 20 mrad around a fixed reference
        adapter.update(0.02 * math.sin(k * 0.6), 0.0, 0.01)
    assert adapter.factor == pytest.approx(0.6)


def test_health_needs_ok_bits_advancing_counter_and_tof():
    health = SensorHealth(stale_timeout_s=0.1, tof_timeout_s=0.3)
    assert health.update(record(Q0, counter=1), 0.0)
    assert not health.update(record(Q0, counter=2, imu_ok=False), 0.01)
    assert health.update(record(Q0, counter=3), 0.02)
    assert health.update(record(Q0, counter=3), 0.12)            # 100 ms without a new sample: still ok
    assert not health.update(record(Q0, counter=3), 0.13)        # stale
    assert not health.update(None, 0.14)                          # slave lost


def test_entering_auto_holds_the_current_tool_point_and_stale_data_idles():
    c = CranecatController(CFG)
    c.step({"input_slave": record(Q0, 0)}, OperatorInput(), 0.0)
    out = c.step({"input_slave": record(Q0, 1)}, OperatorInput(auto=True), 0.01)
    assert out.mode == AUTO
    assert out.pos_ref == pytest.approx(forward_xyz(*Q0), abs=1e-9)
    for k in range(2, 20):                                        # counter stops advancing
        out = c.step({"input_slave": record(Q0, 1, tof_fresh=False)}, OperatorInput(auto=True), k * 0.01)
    assert out.mode == IDLE and out.counts == [350, 350, 350, 350, 335, 340]


def test_end_stop_blocks_motion_toward_it_but_not_away():
    c = CranecatController(CFG)
    q_low = (CFG.joint_limits[0][0] - 0.01, *Q0[1:])
    w = c._joint_loop(q_low, (q_low[0] - 0.1, *Q0[1:]), (0.0, 0.0, 0.0, 0.0), 0.25, [0] * 6)
    assert w[0] == 0.0
    w = c._joint_loop(q_low, (q_low[0] + 0.1, *Q0[1:]), (0.0, 0.0, 0.0, 0.0), 0.25, [0] * 6)
    assert w[0] > 0.0


def test_integral_is_bounded_and_frozen_while_saturated():
    c = CranecatController(CFG)
    q_ref = (Q0[0] + 0.5, *Q0[1:])                # huge error: command saturates
    for _ in range(500):
        w = c._joint_loop(Q0, q_ref, (0.0, 0.0, 0.0, 0.0), 0.25, [0] * 6)
    assert w[0] == pytest.approx(CFG.cranecat.velocity_limit[0])
    assert c.integral[0] == 0.0


def test_telescope_plan_keeps_the_arm_bent_and_inside_its_limits():
    near = planned_telescope((0.22, -0.04, 0.05), 0.9, (0.01, 0.19), 0.03)
    far = planned_telescope((0.42, -0.04, 0.15), 0.9, (0.01, 0.19), 0.03)
    very_far = planned_telescope((0.60, 0.0, 0.15), 0.9, (0.01, 0.19), 0.03)
    assert 0.01 < near < far < very_far < 0.19
    assert far == pytest.approx(math.hypot(math.hypot(0.42, 0.04) + 0.02745, 0.15 - 0.1569) / 0.9
                                - 0.17942 - 0.16725, abs=1e-9)


def _lagged_valve_run(valve, plant_valve, w_of_t, seconds, q4=0.05):
    """Drive `plant_valve` (servo lag 30 ms, flow lag 60 ms) with the inverse of `valve`'s model."""
    dt, servo, qdot, q = 0.01, 0.0, 0.0, 0.0
    for k in range(int(seconds / dt)):
        counts = valve.command(w_of_t(k * dt), q4, q, 0.0, dt)
        servo += (counts - plant_valve.centre - servo) * (dt / (0.03 + dt))
        qdot += (valve_velocity(plant_valve, plant_valve.centre + servo, q4) - qdot) * (dt / (0.06 * 1.2 + dt))
        q += qdot * dt
    return valve


@pytest.mark.parametrize("real_deadband, fitted_scale", [(7.0, 0.7), (13.0, 1.3)])
def test_valve_identifier_fits_the_real_deadband_below_or_above_the_model(real_deadband, fitted_scale):
    from dataclasses import replace
    from cranecat.control.valve_model import ValveIdentifier
    model = CFG.cranecat.valves["boom"]       # modelled deadband: 10 counts per side
    real = replace(PlantParams.load(None).valves["boom"], deadband_pos=real_deadband, deadband_neg=real_deadband)
    valve = InverseValve(model, 1.0, 0.004, identifier=ValveIdentifier(model, 0.03, 0.06, 0.8, 0.8, 0.5, 1.5, 0.6, 0.1))
    _lagged_valve_run(valve, real, lambda t: 0.08 * math.sin(1.5 * t), 60.0)
    assert valve.identifier.db == pytest.approx([fitted_scale, fitted_scale], abs=0.12)


def test_gain_estimator_measures_delivered_over_commanded_velocity():
    from cranecat.control.valve_model import GainEstimator
    est = GainEstimator(0.09, 0.15, 0.06, 0.5, 0.6, 1.6)
    dt, lagged, q = 0.01, 0.0, 0.0
    for k in range(3000):
        w = 0.2 if (k // 200) % 2 == 0 else -0.15
        lagged += (w - lagged) * (dt / (0.09 + dt))
        q += (1.3 if lagged > 0 else 0.8) * lagged * dt
        est.update(w, q, dt)
    assert est.gain == pytest.approx([1.3, 0.8], abs=0.05)


PUSHED = OperatorInput(auto=True, joystick_raw=(26000, 16369, 16370, 16365))


def _auto_controller(ride_through: int):
    from dataclasses import replace
    config = replace(CFG, cranecat=replace(CFG.cranecat, ride_through_cycles=ride_through))
    c = CranecatController(config)
    for k in range(5):   # Auto, Cartesian stick pushed: the valves are commanded off neutral
        out = c.step({"input_slave": record(Q0, k)}, PUSHED, k * 0.01)
    assert out.mode == AUTO and out.counts[:4] != [350] * 4
    return c, out


@pytest.mark.parametrize("ride_through", [0, 1, 2])
def test_auto_rides_through_lost_frames_then_idles(ride_through):
    c, last = _auto_controller(ride_through)
    for k in range(ride_through):      # lost frames: Auto holds exactly the last output
        out = c.step({"input_slave": None}, PUSHED, (5 + k) * 0.01)
        assert out.mode == AUTO and out.counts == last.counts
    out = c.step({"input_slave": None}, PUSHED, (5 + ride_through) * 0.01)
    assert out.mode == IDLE and out.counts == [350, 350, 350, 350, 335, 340]


def test_ride_through_budget_refills_only_after_a_frame_arrives_and_never_overrides_the_operator():
    c, _ = _auto_controller(1)
    assert c.step({"input_slave": None}, PUSHED, 0.05).mode == AUTO
    assert c.step({"input_slave": record(Q0, 5)}, PUSHED, 0.06).mode == AUTO
    assert c.step({"input_slave": None}, PUSHED, 0.07).mode == AUTO
    assert c.step({"input_slave": None}, PUSHED, 0.08).mode == IDLE
    c, _ = _auto_controller(1)
    # Operator leaves Auto in the same cycle a frame is lost: the switch wins over the hold.
    assert c.step({"input_slave": None}, OperatorInput(auto=False), 0.05).mode == IDLE
