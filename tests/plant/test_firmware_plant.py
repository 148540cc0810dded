"""The plant drives the slaves' firmware (host build) and the firmware's PDOs read back as
the plant's joints and tilt; scenario faults reach the firmware through its devices."""
import math

import pytest

from cranecat.kinematics import joints_from_sensors, knuckle_q3, tof_to_q4
from cranecat.plant import CranePlant, PlantParams, SensorPhysics, SineTilt
from cranecat.sim.firmware_io import FirmwareIO

LSB = 2 * math.pi / 4096
HEALTH_TOF_OK = 1 << 3


def _io(filter_name="complementary", tilt=None, faults=(), seed=0):
    plant = CranePlant(PlantParams.load(None), seed=seed, tilt=tilt)
    return plant, FirmwareIO(plant, filter_name, faults)


def _cycle(io, t, heartbeat=0, input_cmd=None, **servos):
    out = {"output_slave": {"heartbeat": heartbeat, **servos}, "input_slave": input_cmd or {}}
    return io.exchange(out, t)


def test_encoders_read_back_as_the_joints_in_whole_counts():
    plant, io = _io()
    rec = _cycle(io, 0.0)["input_slave"]
    q = joints_from_sensors(rec["encoder1_rad"], rec["encoder2_rad"], rec["encoder3_rad"], rec["tof_mm"])
    assert abs(q[0] - plant.q[0]) <= LSB and abs(q[1] - plant.q[1]) <= LSB
    assert abs(knuckle_q3(rec["encoder3_rad"]) - plant.q[2]) < 3 * LSB
    assert rec["encoder2_rad"] / LSB == pytest.approx(round(rec["encoder2_rad"] / LSB), abs=1e-3)
    assert rec["zero_valid"] and rec["enc1_ok"] and rec["imu_ok"] and rec["tof_ok"]


def test_sensor_physics_signs_follow_the_seed():
    plant = CranePlant(PlantParams.load(None), seed=1)
    physics = SensorPhysics(plant)
    q1 = plant.q[0]
    raw = physics.encoder_raw()[0]
    # encoder 1 counts the other way round: q1 = -encoder1
    assert (raw - physics.zero_counts[0]) * LSB == pytest.approx(-q1, abs=LSB)
    accel, gyro = physics.imu()
    assert math.degrees(math.atan2(-accel[0], math.hypot(accel[1], accel[2]))) == pytest.approx(plant.tilt_deg, abs=1.0)


def test_tof_ranges_carry_noise_around_q4():
    plant, io = _io()
    values = [tof_to_q4(_cycle(io, k * 0.01)["input_slave"]["tof_mm"]) for k in range(200)]
    assert len(set(values)) > 1                                   # noise, whole millimetres
    assert sum(values) / len(values) == pytest.approx(plant.q[3], abs=0.002)


def test_complementary_build_follows_a_tilt_wave():
    tilt = SineTilt(offset_deg=6.0, amplitude_deg=6.0, period_s=4.0, start_s=0.0)
    plant, io = _io("complementary", tilt=tilt)
    worst = 0.0
    for k in range(1, 601):
        rec = _cycle(io, k * 0.01, heartbeat=k)["input_slave"]
        if k > 200:
            worst = max(worst, abs(rec["tilt_deg"] - plant.tilt_deg))
    assert worst < 1.0


def test_a_failing_tof_clears_its_health_bit_counts_errors_and_recovers():
    _, io = _io(faults=[("tof_fail", 0.2, 0.4)])
    rec = None
    for k in range(31):
        rec = _cycle(io, k * 0.01)["input_slave"]
    assert not rec["tof_ok"] and rec["tof_errors"] > 0 and rec["enc1_ok"] and rec["imu_ok"]
    for k in range(31, 120):
        rec = _cycle(io, k * 0.01)["input_slave"]
    assert rec["tof_ok"]
    with pytest.raises(ValueError, match="fault must be one of"):
        _io(faults=[("gremlins", 0.0, 1.0)])


def test_zero_command_runs_once_per_sequence_number():
    plant, io = _io()
    _cycle(io, 0.0, input_cmd={"command": 0, "command_seq": 0})     # first frame: seq adopted
    rec = None
    for k in range(1, 30):
        rec = _cycle(io, k * 0.01, input_cmd={"command": 1, "command_seq": 1})["input_slave"]
    assert rec["command_ack"] == 1 and rec["command_result"] == 0
    assert abs(rec["encoder1_rad"]) <= LSB                            # zero at the current pose
    for k in range(30, 40):
        rec = _cycle(io, k * 0.01, input_cmd={"command": 9, "command_seq": 2})["input_slave"]
    assert rec["command_ack"] == 2 and rec["command_result"] == 2


def test_output_firmware_clamps_after_the_heartbeat_moves_and_the_plant_follows():
    plant, io = _io()
    out = _cycle(io, 0.0, heartbeat=5, servo_boom=460)["output_slave"]
    out = _cycle(io, 0.01, heartbeat=5, servo_boom=460)["output_slave"]
    assert out["forced_neutral"] and out["applied_boom"] == 350      # heartbeat not moved yet
    q2 = plant.q[1]
    for k in range(2, 60):
        out = _cycle(io, k * 0.01, heartbeat=5 + k, servo_boom=460)["output_slave"]
    assert not out["forced_neutral"] and out["clamped"] and out["applied_boom"] == 450
    assert plant.q[1] != q2                                          # the PCA9685 pulse moved the boom


def _tof_half_step_s(variant: str) -> float:
    """Time the published ToF range takes to reach half of a 70 mm step."""
    from cranecat.emu.firmware_slaves import FirmwareInputSlave
    from cranecat.pdo import codec

    tx = codec("input_slave", "tx")
    slave = FirmwareInputSlave(variant)
    slave.set_inputs([100, 200, 300], 80.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    slave.begin()
    slave.run_until(3.0)
    slave.set_inputs([100, 200, 300], 150.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    t = 3.0
    while t < 6.0:
        t += 0.01
        slave.run_until(t)
        if tx.decode(bytes(slave.master_read()))["tof_mm"] >= 115.0:
            break
    slave.close()
    return t - 3.0


def test_seed_comparison_build_averages_the_tof_like_the_seed():
    # seed-facts: the seed publishes a 32-sample moving average of the completed ranges;
    # the default build publishes each range itself.
    assert _tof_half_step_s("ma32") > 0.4
    assert _tof_half_step_s("complementary") < 0.1
