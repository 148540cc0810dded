"""The real .elf images in simavr behind the emulated segment (`cranecat emu --firmware
simavr`), with the real SOEM master: OP, the input PDO carries the plant's angles, and the
plant moves by the servo ticks the output slave's image writes into the PCA9685 model.

Margins: two AVRs at 16 MHz in simavr, the emulator and the master share a loaded 2-core
host; the AVRs may lag wall-clock time (their time is asserted, not wall time), angles are
compared with the slack of the plant's motion over one status round trip.
"""
from __future__ import annotations

import time

import pytest

from cranecat.control.base import measured_joints
from cranecat.emu import firmware_simavr
from cranecat.emu.firmware_lib import FirmwareBuildError
from cranecat.pdo import codec, servo_limits
from cranecat.plant import PlantParams
from cranecat.plant.crane import CHANNELS, JOINT_CHANNEL, valve_velocity
from cranecat.plant.params import JOINT_VALVES

pytestmark = pytest.mark.usefixtures("needs_netns")

OUT_RX, OUT_TX = codec("output_slave", "rx"), codec("output_slave", "tx")
IN_RX, IN_TX = codec("input_slave", "rx"), codec("input_slave", "tx")
LIMITS = {name: (lo, hi, neutral) for name, lo, hi, neutral in servo_limits()}
NEUTRAL = {name: neutral for name, (_lo, _hi, neutral) in LIMITS.items()}
# Slew (q1) full deflection; which way the plant's joint must then move.
JOINT = 0
CHANNEL = JOINT_CHANNEL[JOINT]
SERVO = f"servo_{CHANNELS[CHANNEL]}"
DEFLECTED = LIMITS[SERVO][1]
PERIOD_S = 0.01
SIM_S = 5.0                       # simulated time the checks must cover (AVR clock)
STILL_TOL_RAD = 0.003             # AS5600: 4096 counts a turn = 1.5 mrad; a still plant
MOVING_TOL_RAD = 0.05             # plant motion over one status round trip


@pytest.fixture(scope="module")
def simavr_ready():
    try:
        firmware_simavr.check_simavr()
    except FirmwareBuildError as exc:
        pytest.skip(str(exc))
    try:
        firmware_simavr.build(echo=lambda _line: None)
    except FirmwareBuildError as exc:
        pytest.skip(f"the simavr back end cannot be built here: {exc}")


def _slaves(emulator) -> tuple[dict, dict]:
    status = emulator.status()
    output = next(s for s in status if "applied" in s)
    inp = next(s for s in status if "q" in s)
    return output, inp


def test_simavr_images_on_the_emulated_segment(simavr_ready, make_emulator, bus_factory):
    emulator = make_emulator("--firmware", "simavr")
    bus = bus_factory(emulator, period_s=PERIOD_S, watchdog_ms=100.0)
    bus.config()
    bus.request_op()                                  # SOEM: every slave in OP
    assert all(s["backend"] == "simavr" for s in _slaves(emulator)), emulator.status()

    command = dict(NEUTRAL)
    samples = []                                      # (phase, firmware_s, q plant, q measured, applied)
    start = time.monotonic()
    k = 0
    phase = "still"
    first_s = moved_at = None
    deadline = start + 60.0
    while time.monotonic() < deadline:
        result = bus.exchange({"output_slave": OUT_RX.encode({"heartbeat": k & 0xFFFF, **command}),
                               "input_slave": IN_RX.encode({})})
        k += 1
        if k % 25 == 0:
            raw = result.inputs["input_slave"]
            output, inp = _slaves(emulator)
            fw_s = float(inp["firmware_s"])
            tx = IN_TX.decode(raw) if raw is not None else None
            if tx is not None and tx["enc1_ok"] and tx["enc2_ok"]:
                if first_s is None:
                    first_s = fw_s
                q_plant = [float(v) for v in inp["q"].split(",")]
                samples.append((phase, fw_s, q_plant, measured_joints(tx),
                                [int(v) for v in output["applied"].split(",")]))
                if phase == "still" and fw_s - first_s >= 2.0:
                    phase, moved_at = "moving", fw_s
                    command = {**NEUTRAL, SERVO: DEFLECTED}
                if phase == "moving" and fw_s - first_s >= SIM_S + 0.5:
                    break
        time.sleep(max(0.0, start + k * PERIOD_S - time.monotonic()))

    assert samples, "the input PDO never carried valid encoder readings"
    covered = samples[-1][1] - samples[0][1]
    wall = time.monotonic() - start
    print(f"[figure] simavr e2e: {covered:.2f} s of AVR time in {wall:.1f} s wall "
          f"(simulated/real {covered / wall:.2f}), {len(samples)} samples")
    assert covered >= SIM_S, f"only {covered:.2f} s of simulated time covered ({wall:.1f} s wall)"

    # the input PDO carries the plant's angles (q1, q2 from encoders 1 and 2)
    for phase, fw_s, q_plant, q_meas, _applied in samples:
        tol = STILL_TOL_RAD if phase == "still" else MOVING_TOL_RAD
        for j in (0, 1):
            assert q_meas[j] == pytest.approx(q_plant[j], abs=tol), (phase, fw_s, j, q_meas, q_plant)

    # the output image holds the deflection on the PCA9685 model and the plant follows it
    still = [s for s in samples if s[0] == "still"]
    moving = [s for s in samples if s[0] == "moving"]
    assert all(s[4][CHANNEL] == NEUTRAL[SERVO] for s in still), [s[4] for s in still]
    held = [s for s in moving if s[1] >= moved_at + 0.5]
    assert held and all(s[4][CHANNEL] == DEFLECTED for s in held), [s[4] for s in moving]
    params = PlantParams.load(None)
    q4 = samples[-1][2][3]
    direction = 1 if valve_velocity(params.valves[JOINT_VALVES[JOINT]], DEFLECTED, q4) > 0 else -1
    travel = (moving[-1][2][JOINT] - still[-1][2][JOINT]) * direction
    worst = max(abs(q_meas[j] - q_plant[j]) for _p, _t, q_plant, q_meas, _a in samples for j in (0, 1))
    print(f"[figure] simavr e2e: q{JOINT + 1} moved {travel:+.3f} rad the commanded way with "
          f"{SERVO} = {DEFLECTED} ticks; worst |PDO - plant| q1/q2 {worst * 1000:.1f} mrad")
    assert travel > 0.05, f"q{JOINT + 1} moved {travel:+.3f} rad the commanded way"
    assert abs(still[-1][2][JOINT] - still[0][2][JOINT]) < STILL_TOL_RAD, "the plant moved at neutral"
