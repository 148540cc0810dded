"""The control loop through the real master against the emulated slaves and plant."""
from __future__ import annotations

import pytest

from cranecat.control.base import MODE_CODES
from cranecat.session.bus_session import run_session

pytestmark = pytest.mark.usefixtures("needs_netns")

RT_PRIORITY = 40
DROP_AT_S = 10.0     # the first progress report after this (~12.7 s) drops a reply: mid-path
SEGMENT_2_END = 1500  # cycle at t = 15 s: Start Path at 3 s, then +x 0.10 m and +y 0.10 m


def test_thesis_path_over_ethercat_tracks_like_the_simulation(emulator):
    from cranecat.realtime import set_fifo
    from cranecat.sim.runner import simulate

    # FIFO priority for emulator and master: on a loaded 2-core host, scheduling delays would
    # otherwise show up in the plant's real-time integration as extra "noise".
    set_fifo(emulator.process.pid, RT_PRIORITY - 1)
    dropped = []

    def drop_one_reply_mid_path(now_s, _duration_s):
        if not dropped and now_s >= DROP_AT_S:
            dropped.append(emulator.command("drop-replies 1"))

    # The whole thesis path (63.5 s of real time): settle, Auto, Start Path, 58.5 s, hold.
    bus_run = run_session(emulator.iface, mode="path", period_s=0.01,
                          netns=emulator.segment.namespace, rt_priority=RT_PRIORITY,
                          progress=drop_one_reply_mid_path)
    sim_run = simulate("path", "cranecat", dt=0.01)
    bus = bus_run.bus
    print(f"\nbus: {bus.lost_frames} lost frames ({len(dropped)} dropped on purpose), "
          f"{bus.wkc_errors} WKC errors, RTT p50 {bus.p50_us:.0f} us, max {bus.max_us:.0f} us")
    assert dropped and dropped[0].startswith("ok")
    # Every working-counter error is a missing frame (none came back miscounted), and only the
    # dropped one plus, on a loaded shared host, a rare late one (<= 1 %) went missing.
    assert bus.wkc_errors == bus.lost_frames and 1 <= bus.lost_frames <= 1 + bus.cycles // 100
    assert bus_run.events == []
    # The loop rode through the lost frame: once in Auto it never fell back to Idle.
    modes = bus_run.log.columns["mode"]
    first_auto = modes.index(MODE_CODES["auto"])
    assert all(m == MODE_CODES["auto"] for m in modes[first_auto:])
    ecat, sim = bus_run.summary["tracking_error"], sim_run.summary["tracking_error"]
    print(f"\ntracking rms: EtherCAT {ecat['rms_m']['overall'] * 1e3:.3f} mm, sim {sim['rms_m']['overall'] * 1e3:.3f} mm;"
          f" max: EtherCAT {ecat['max_m']['overall'] * 1e3:.3f} mm, sim {sim['max_m']['overall'] * 1e3:.3f} mm")
    assert ecat["samples"] == sim["samples"]  # same number of Auto cycles
    # Same figures within noise (sensor noise, one-cycle bus latency, scheduling jitter).
    assert ecat["rms_m"]["overall"] == pytest.approx(sim["rms_m"]["overall"], rel=0.25, abs=1e-4)
    assert ecat["max_m"]["overall"] == pytest.approx(sim["max_m"]["overall"], rel=0.5, abs=3e-4)
    task_bus, task_sim = bus_run.summary["task_error"], sim_run.summary["task_error"]
    print(f"task (ground frame) rms: EtherCAT {task_bus['rms_m']['overall'] * 1e3:.3f} mm, "
          f"sim {task_sim['rms_m']['overall'] * 1e3:.3f} mm; max: EtherCAT "
          f"{task_bus['max_m']['overall'] * 1e3:.3f} mm, sim {task_sim['max_m']['overall'] * 1e3:.3f} mm")
    assert task_bus["rms_m"]["overall"] == pytest.approx(task_sim["rms_m"]["overall"], rel=0.25, abs=1e-4)
    # The path really moved the tool point: +0.10 m in x, then y, as in the simulation, and it
    # ended where the simulated one did.
    c_bus, c_sim = bus_run.log.columns, sim_run.log.columns
    assert len(c_bus["x"]) == len(c_sim["x"]) == 6351
    for axis in ("x", "y"):
        moved_bus = c_bus[axis][SEGMENT_2_END] - c_bus[axis][300]
        moved_sim = c_sim[axis][SEGMENT_2_END] - c_sim[axis][300]
        assert moved_bus == pytest.approx(moved_sim, abs=0.005)
        assert moved_bus == pytest.approx(0.10, abs=0.01)
    for axis in ("x", "y", "z"):
        assert c_bus[axis][-1] == pytest.approx(c_sim[axis][-1], abs=0.003)


class UnplugDuring:
    """SlaveIO wrapper: pulls the input slave's cable for a window of the session."""

    def __init__(self, io, emulator, unplug_s: float, replug_s: float):
        self.io, self.emulator = io, emulator
        self.unplug_s, self.replug_s = unplug_s, replug_s
        self.unplug_cycle = self.replug_cycle = None
        self.cycle = 0

    def exchange(self, outputs, now_s):
        if self.unplug_cycle is None and now_s >= self.unplug_s:
            self.emulator.command("unplug 1")
            self.unplug_cycle = self.cycle
        if self.replug_cycle is None and now_s >= self.replug_s:
            self.emulator.command("plug 1")
            self.replug_cycle = self.cycle
        self.cycle += 1
        return self.io.exchange(outputs, now_s)


def test_unplugged_input_slave_sends_the_loop_to_idle_within_3_cycles_and_it_recovers(emulator):
    from cranecat.control import ControlConfig, make_controller
    from cranecat.ethercat import BusConfig, ethercat_io
    from cranecat.session.loop import run_loop
    from cranecat.sim.scenarios import path_scenario

    config = ControlConfig.load(None, "cranecat")
    scenario = path_scenario(config)
    with ethercat_io(emulator.iface, BusConfig(period_s=0.01), netns=emulator.segment.namespace) as io:
        wrapped = UnplugDuring(io, emulator, unplug_s=5.0, replug_s=6.0)
        log = run_loop(wrapped, make_controller("cranecat", config, dt=0.01), scenario, 0.01, duration_s=9.0)
        whats = [e.what for _, e in io.events]
    modes = log.columns["mode"]
    u = wrapped.unplug_cycle
    assert modes[u - 1] == MODE_CODES["auto"]
    idle_after = next(k for k in range(u, len(modes)) if modes[k] == MODE_CODES["idle"]) - u
    print(f"\nIdle {idle_after} cycle(s) after the unplug cycle")
    assert idle_after <= 2  # the unplug cycle itself or one of the next two: within 3 cycles
    # Idle holds while the slave is away, and the servos get the Idle pulses.
    assert all(m == MODE_CODES["idle"] for m in modes[u + 3:wrapped.replug_cycle])
    assert "lost" in whats and whats[-1] == "op"
    assert modes[-1] == MODE_CODES["auto"]  # back in Auto after the slave returned to OP


def test_demo_runs_the_heave_scenario_through_the_real_master(needs_netns, tmp_path, capsys):
    import json

    from cranecat.cli.main import main as cranecat

    assert cranecat(["demo", "--duration", "8", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "through the real master" in out and "WKC errors" in out
    summary = json.loads((tmp_path / "heave_cranecat_summary.json").read_text())
    bus = summary["ethercat"]
    assert bus["cycles"] == 801
    # No miscounted frame; a rare late one on a loaded shared host (<= 1 %) is ridden through.
    assert bus["wkc_errors"] == bus["lost_frames"] <= 8
    assert summary["task_error"]["max_m"]["overall"] < 0.01  # the hold point holds (mm level)
    assert {p.name for p in tmp_path.iterdir()} >= {"heave_cranecat.csv", "heave_cranecat_cartesian.png"}
