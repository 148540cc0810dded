"""run_loop talks to any SlaveIO; FirmwareIO wires the plant and the slaves' firmware."""
import math

import pytest

from cranecat.control import ControlConfig, OperatorInput, make_controller
from cranecat.plant import CranePlant, PlantParams
from cranecat.sim.firmware_io import FirmwareIO
from cranecat.sim.log import COLUMNS, error_stats, summary
from cranecat.session.loop import run_loop
from cranecat.sim.scenarios import Scenario, make_scenario


class RecordingIO:
    """A SlaveIO that is not the simulator: fixed inputs, remembers what it was sent."""

    def __init__(self, rec):
        self.rec = rec
        self.sent = []

    def exchange(self, outputs, now_s):
        self.sent.append(outputs)
        return {"input_slave": dict(self.rec, sample_counter=len(self.sent)), "output_slave": None}


def _sim_io(seed=0):
    plant = CranePlant(PlantParams.load(None), seed=seed)
    return FirmwareIO(plant, "complementary")


def test_loop_increments_the_heartbeat_and_sends_counts():
    io = _sim_io()
    rec = io.exchange({"output_slave": {"heartbeat": 1}, "input_slave": {}}, 0.0)["input_slave"]
    fake = RecordingIO(rec)
    scen = Scenario("idle", 0.1, operator=lambda t: OperatorInput())
    log = run_loop(fake, make_controller("seed"), scen, 0.01)
    beats = [o["output_slave"]["heartbeat"] for o in fake.sent]
    assert beats == list(range(1, 12))
    assert fake.sent[0]["output_slave"]["servo_boom"] == 0           # nothing decided yet
    assert fake.sent[1]["output_slave"]["servo_claw"] == 335         # then the Idle pulses
    assert len(log) == 11 and math.isnan(log.columns["q1_true"][0])  # no truth from a real bus


def test_lost_input_slave_returns_none_and_the_seed_drops_to_idle():
    io = _sim_io()
    io.input_lost = [(0.5, 5.0)]
    assert io.exchange({"output_slave": {"heartbeat": 1}, "input_slave": {}}, 0.6)["input_slave"] is None
    config = ControlConfig.load(None, "seed")
    scen = Scenario("hold", 1.4, operator=lambda t: OperatorInput(auto=True))
    io = _sim_io()
    io.input_lost = [(0.5, 5.0)]
    log = run_loop(io, make_controller("seed", config), scen, 0.01)
    modes = log.columns["mode"]
    # inputs freeze -> ToF unchanged -> sensors lost after > 50 cycles (0.5 s)
    assert modes[40] == 2 and modes[-1] == 1


def test_simulation_is_deterministic_and_logs_every_cycle():
    runs = []
    for _ in range(2):
        scen = make_scenario("path", ControlConfig.load(None, "cranecat"))
        log = run_loop(_sim_io(seed=3), make_controller("cranecat"), scen, 0.01, duration_s=4.0)
        runs.append(log)
    assert len(runs[0]) == 401 and list(runs[0].columns) == list(COLUMNS)
    assert runs[0].columns["x_true"] == runs[1].columns["x_true"]


def test_1_ms_loop_runs():
    scen = make_scenario("path", ControlConfig.load(None, "cranecat"))
    log = run_loop(_sim_io(), make_controller("cranecat", dt=0.001), scen, 0.001, duration_s=4.0)
    s = summary(log, scen)
    assert len(log) == 4001
    assert s["task_error"]["max_m"]["overall"] < 0.005


def test_error_stats_numbers():
    stats = error_stats([(0.003, 0.0, -0.004), (0.0, 0.0, 0.0)])
    assert stats.max["overall"] == pytest.approx(0.005)
    assert stats.max["z"] == pytest.approx(0.004)
    assert stats.rms["x"] == pytest.approx(math.sqrt(0.003 ** 2 / 2))
    assert stats.rms["overall"] == pytest.approx(math.sqrt(0.005 ** 2 / 2))


@pytest.mark.parametrize("controller", ["seed", "cranecat"])
def test_stuck_tof_in_auto_drops_to_idle(controller):
    from cranecat.sim.runner import simulate
    log = simulate("joystick-script", controller).log           # ToF frozen from 19 s on
    modes = dict(zip(log.columns["t"], log.columns["mode"]))
    assert modes[18.0] == 2                                      # Auto while the sensors are healthy
    assert modes[21.0] == 1                                      # Idle after the stale ToF is noticed
    assert modes[2.0] == 0                                       # Manual early in the script
