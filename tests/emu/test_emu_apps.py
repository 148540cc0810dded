"""Application side (loopback and the slaves' firmware) and the run-time control commands."""
from __future__ import annotations


import pytest

from cranecat.emu import control
from cranecat.emu import frame as fr
from cranecat.emu.apps import LoopbackApp, PdiPort, build_applications, counter_of
from emu_helpers import make_bus


def test_loopback_echoes_outputs_and_counts_steps(bus, clock):
    bus.configure_process_data()
    outputs = bytes(range(1, 15)) + b"\x07\x08"
    bus.one(fr.LRW, 0, outputs + bytes(74))
    ports = [PdiPort(esc) for esc in bus.segment.slaves]
    apps = [LoopbackApp(), LoopbackApp()]
    for _ in range(3):
        for app, port in zip(apps, ports):
            app.step(port, clock())
    data, wkc, _ = bus.one(fr.LRW, 0, outputs + bytes(74))
    assert wkc == 6
    in0, in1 = data[16:36], data[36:90]
    assert in0[:14] == outputs[:14] and counter_of(in0) == 3
    assert in1[:2] == b"\x07\x08" and counter_of(in1) == 3


def test_firmware_apps_drive_neutral_until_op_and_follow_commands_in_op(clock):
    from cranecat.pdo import codec
    bus = make_bus(clock)
    bus.emu.applications = build_applications("plant", ["output_slave", "input_slave"])
    bus.configure_process_data()
    rx = codec("output_slave", "rx")
    tx_out, tx_in = codec("output_slave", "tx"), codec("input_slave", "tx")
    ports = {esc.key: PdiPort(esc) for esc in bus.segment.slaves}

    def cycle(heartbeat: int, servo: int):
        out = rx.encode_fast({"heartbeat": heartbeat, "servo_slew": servo})
        image = out + bytes(2) + bytes(74)
        bus.one(fr.LRW, 0, image)
        clock.advance(0.001)
        bus.segment.refresh(clock())
        for key, app in bus.emu.applications.items():
            app.step(ports[key], clock())
        data, _, _ = bus.one(fr.LRW, 0, image)
        return tx_out.decode_fast(data[16:36]), tx_in.decode_fast(data[36:90])

    for _ in range(1, 200):                                      # firmware boot: PDI, sensors
        out, inp = cycle(1, 500)
    assert out["not_op"] and out["applied_slew"] == 350           # not OP yet: neutral
    assert bus.emu.applications["output_slave"].world.ticks[0] == 350   # the PCA9685 pulse
    for station in (0x1001, 0x1002):
        bus.fpwr(station, 0x0120, b"\x08\x00")                   # device emulation: OP
    first_counter = inp["sample_counter"]
    assert first_counter > 0
    for beat in range(2, 60):
        out, inp = cycle(beat, 500)
    assert not out["not_op"] and out["clamped"] and out["applied_slew"] == 450
    assert out["heartbeat_echo"] == 59
    assert inp["sample_counter"] > first_counter
    assert bus.emu.applications["output_slave"].world.ticks[0] == 450


def test_control_commands(bus):
    assert control.execute(bus.emu, "unplug 1") == "ok unplugged 1"
    assert bus.segment.break_before == 1
    status = control.execute(bus.emu, "status")
    assert "pos=1 key=input_slave" in status and "linked=0" in status and "app=loopback" in status
    assert status.startswith("ok frames=0 retransmissions=0 lost_replies=0")
    assert control.execute(bus.emu, "drop-replies 2") == "ok dropping the next 2 replies"
    assert bus.segment.drop_replies == 2
    assert control.execute(bus.emu, "plug 1 reset") == "ok plugged 1 reset"
    assert bus.segment.break_before is None
    assert control.execute(bus.emu, "unplug 7").startswith("error")
    assert control.execute(bus.emu, "fly away").startswith("error unknown command")
    before = bus.emu.applications["input_slave"]
    restarted = []
    assert control.execute(bus.emu, "restart-apps", lambda: restarted.append(1)) == "ok applications restarted"
    assert restarted == [1] and bus.emu.applications["input_slave"] is not before


def test_plant_setup_takes_the_scenario_tilt_and_faults():
    from cranecat.emu.apps import PlantSetup
    from cranecat.emu.firmware_apps import PlantWorld, _load_scenario
    world = PlantWorld(PlantSetup(scenario="heave"))
    scenario = _load_scenario("heave", "cranecat")
    for t in (0.0, 3.0, 7.5):
        assert world.plant.tilt_profile(t) == scenario.tilt(t)
    faulty = PlantWorld(PlantSetup(scenario="joystick-script"))
    assert faulty.drive.faults.faults == [(name, float(a), float(b))
                                          for name, a, b in _load_scenario("joystick-script", "cranecat").faults]
    assert faulty.drive.faults.faults[0][0] == "tof_stuck"
    assert world.variant == "complementary"
    world.advance(0.0105)
    assert world.plant.t == pytest.approx(0.0105)


def test_plant_app_names_the_build_command_when_the_firmware_is_not_built(monkeypatch):
    from cranecat.emu import firmware_lib
    monkeypatch.setattr(firmware_lib, "_loaded", {})
    monkeypatch.setattr(firmware_lib, "status", lambda: "missing")
    with pytest.raises(firmware_lib.FirmwareBuildError, match="python -m cranecat.emu.firmware_lib"):
        firmware_lib.load("complementary")


@pytest.mark.parametrize("argv", [["sim", "--scenario", "path", "--duration", "0.1", "--no-plots"],
                                  ["emu", "--iface", "lo"], ["demo", "--sim", "--duration", "0.1"]])
def test_commands_stop_with_one_line_naming_the_build_command_on_a_stale_build(monkeypatch, capsys, tmp_path, argv):
    from cranecat.cli.main import main
    from cranecat.emu import firmware_lib
    monkeypatch.setattr(firmware_lib, "_loaded", {})
    monkeypatch.setattr(firmware_lib, "status", lambda: "stale (firmware sources changed since the build)")
    monkeypatch.chdir(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1
    assert "stale" in err[0] and "tools/env.sh python -m cranecat.emu.firmware_lib" in err[0]
