"""Bus events in the recording of a session on the emulated segment: a pulled cable shows as
a silent slave, WKC errors, the supervisor's recovery steps and the slave answering again."""
import pytest

from cranecat.netns import namespace_support
from cranecat.record import LoopHooks, Recorder, read_recording

from .test_recording import validate_all

pytestmark = pytest.mark.skipif(namespace_support() is not None, reason=f"needs a network namespace: "
                                f"{namespace_support()}")


class UnplugDuring:
    """SlaveIO wrapper: pulls the input slave's cable between two times; the rest is the real io."""

    def __init__(self, io, emulator, unplug_s: float, replug_s: float):
        self._io, self._emulator = io, emulator
        self.unplug_s, self.replug_s = unplug_s, replug_s
        self.state = "plugged"

    def exchange(self, outputs, now_s):
        if self.state == "plugged" and now_s >= self.unplug_s:
            self._emulator.command("unplug 1")
            self.state = "unplugged"
        if self.state == "unplugged" and now_s >= self.replug_s:
            self._emulator.command("plug 1")
            self.state = "replugged"
        return self._io.exchange(outputs, now_s)

    def __getattr__(self, name):
        return getattr(self._io, name)


def test_unplug_and_recovery_are_recorded(tmp_path):
    from cranecat.control import ControlConfig, make_controller
    from cranecat.ethercat import BusConfig, ethercat_io
    from cranecat.sandbox.emulator import emulated_segment
    from cranecat.session.loop import run_loop
    from cranecat.sim.scenarios import path_scenario

    config = ControlConfig.load(None, "cranecat")
    path = tmp_path / "unplug.mcap"
    hooks = LoopHooks([Recorder(path)])
    with emulated_segment(["--scenario", "path"]) as emu:
        with ethercat_io(emu.iface, BusConfig(period_s=0.01), netns=emu.segment.namespace) as io:
            wrapped = UnplugDuring(io, emu, unplug_s=3.0, replug_s=4.0)
            run_loop(wrapped, make_controller("cranecat", config, dt=0.01), path_scenario(config), 0.01,
                     duration_s=7.0, hooks=hooks)
            recoveries = [str(e) for _, e in io.events]
    hooks.stop("finished")
    rec = read_recording(path)
    validate_all(rec)
    events = rec.topic("/bus/events")
    kinds = [e["kind"] for e in events]
    silent = next(e for e in events if e["kind"] == "slave-silent" and e["slave"] == "input_slave")
    assert 3.0 <= silent["t"] < 3.1
    assert "wkc-error" in kinds
    back = [e for e in events if e["kind"] == "slave-answers" and e["slave"] == "input_slave"]
    assert back and back[-1]["t"] > 4.0
    recorded = [e["detail"] for e in events if e["kind"] == "recovery"]
    assert recorded == recoveries and any("lost" in r for r in recorded)
    assert all(e["slave"] == "input_slave" for e in events if e["kind"] == "recovery")
    frames = rec.topic("/pdo/frames")
    cut = [f for f in frames if 3.2 < f["t"] < 3.8]
    assert cut and all(f["in"]["input_slave"] is None for f in cut)
    assert all(f["wkc"] < f["expected_wkc"] for f in cut)
    assert frames[50]["source"] == "bus" and frames[50]["wkc"] == frames[50]["expected_wkc"]
