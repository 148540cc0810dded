"""A control session on the bus: controller + scenario (or joystick) through EtherCatIO.

Used by `cranecat run` (any interface) and `cranecat demo` (emulated segment). Reuses the
simulator's run_loop, log, summary and plots, so a session on the bus and `cranecat sim`
produce the same files and figures.
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from cranecat.ethercat.bus import BusConfig
from cranecat.ethercat.cyclic import RttSummary
from cranecat.ethercat.io import ethercat_io
from cranecat.realtime import fifo_priority

if TYPE_CHECKING:
    from cranecat.sim.log import CycleLog
    from cranecat.sim.scenarios import Scenario

MODES = ("manual", "auto", "path")
OPERATORS = ("box", "gamepad", "script")
DEVICE_SESSION_S = 120.0  # default length of a joystick-device or control-box session


@dataclass
class SessionResult:
    log: CycleLog
    scenario: Scenario
    summary: dict
    bus: RttSummary
    events: list[str]
    files: list[Path] = field(default_factory=list)


def build_scenario(mode: str, heave: bool, config, joystick=None):
    """The scenario for a mode: scripted operator (thesis path, heave hold, joystick script)
    or, with a JoystickDevice, the operator's live input in that mode."""
    from cranecat.sim import scenarios as sc

    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")
    if joystick is not None:
        return sc.Scenario(name=f"joystick-{mode}", duration_s=DEVICE_SESSION_S,
                           operator=lambda t: joystick.poll())
    if mode == "path":
        scenario = sc.path_scenario(config)
        if heave:
            base = scenario.operator
            scenario.operator = lambda t: replace(base(t), heave=base(t).auto)
            scenario.name = "path+heave"
        return scenario
    if mode == "auto" and heave:
        return sc.heave_scenario(config)
    scenario = sc.joystick_scenario(config)
    if heave:
        base = scenario.operator
        scenario.operator = lambda t: replace(base(t), heave=True)
    return scenario


def box_scenario(mode: str, heave: bool, box) -> "Scenario":
    """The operator at the crane's control box: selectors, joysticks and buttons as the box
    reads them; the HMI switches from the mode (path: PATH on, Start Path held while Auto is
    selected, so switching to Auto starts the path; heave: the Heave switch)."""
    from cranecat.control.joystick import OperatorInput
    from cranecat.sim import scenarios as sc

    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")

    def operator(t: float):
        hmi = OperatorInput(path_mode=mode == "path", heave=heave)
        op = box.operator(hmi)
        return replace(op, start_path=mode == "path" and op.auto)

    return sc.Scenario(name=f"box-{mode}", duration_s=DEVICE_SESSION_S, operator=operator)


def write_files(log, scenario, summary: dict, out_dir: Path) -> list[Path]:
    """The files `cranecat sim` writes, named like it: <scenario>_<controller>.csv,
    <scenario>_<controller>_summary.json and the simulator's plots."""
    from cranecat.sim.plots import write_plots

    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"{scenario.name}_{log.controller}"
    csv_path = out_dir / f"{stem}.csv"
    log.write_csv(csv_path)
    files = [csv_path, *write_plots(log, scenario, out_dir)]
    summary_path = out_dir / f"{stem}_summary.json"
    summary = dict(summary, files=[str(f) for f in files])
    summary_path.write_text(json.dumps(_finite(summary), indent=2) + "\n")
    return [*files, summary_path]


def write_outputs(result: SessionResult, out_dir: Path, period_s: float) -> list[Path]:
    """Session files plus the bus figures (RTT distribution, WKC errors, recovery events)."""
    bus = {**result.bus.__dict__, "period_s": period_s, "events": result.events}
    return write_files(result.log, result.scenario, {**result.summary, "ethercat": bus}, out_dir)


def _finite(value):
    """JSON has no NaN: write null instead."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def run_session(iface: str, *, mode: str = "path", heave: bool = False, period_s: float = 0.01,
                controller: str = "cranecat", config_file: Path | None = None,
                duration_s: float | None = None,
                watchdog_ms: float = 50.0, joystick: str | None = None, netns: str | None = None,
                out_dir: Path | None = None, progress: Callable[[float, float], None] | None = None,
                on_event: Callable | None = None, rt_priority: int | None = None,
                segment: str = "bench", operator: str | None = None, hooks=None) -> SessionResult:
    """`segment` "crane": all positions of esi/segment.yaml with the control box (operator
    "box" by default: its selectors and joysticks drive the crane, its lamps show the mode);
    "bench": our two slaves, operator "script" (or "gamepad" with `joystick`)."""
    from cranecat.control import ControlConfig, make_controller
    from cranecat.sim.log import summary as sim_summary
    from cranecat.session.loop import run_loop

    from cranecat.errors import InputError
    from cranecat.ethercat.control_box import ControlBox

    if operator is None:
        operator = "box" if segment == "crane" else "gamepad" if joystick else "script"
    if operator not in OPERATORS:
        raise InputError(f"unknown operator {operator!r}; choose one of {', '.join(OPERATORS)}")
    if operator == "box" and segment != "crane":
        raise InputError("--operator box needs the crane segment (the bench has no control box)")
    if operator == "gamepad" and not joystick:
        joystick = "/dev/input/js0"
    config = ControlConfig.load(config_file, controller)
    ctrl = make_controller(controller, config, dt=period_s)
    box = ControlBox() if segment == "crane" else None
    device = None
    if operator == "gamepad":
        from cranecat.control.joystick import OperatorInput

        from cranecat.hid.joystick_device import JoystickDevice

        device = JoystickDevice(joystick or "/dev/input/js0", config.joystick,
                                OperatorInput(manual=mode == "manual", auto=mode != "manual", heave=heave))
    scenario = box_scenario(mode, heave, box) if operator == "box" else build_scenario(mode, heave, config, device)
    options = BusConfig(period_s=period_s, watchdog_ms=watchdog_ms)
    try:
        with fifo_priority(rt_priority), ethercat_io(iface, options, netns=netns, on_event=on_event,
                                                     segment=segment, box=box) as io:
            log = run_loop(io, ctrl, scenario, period_s, duration_s=duration_s, progress=progress, hooks=hooks)
            bus_summary = io.stats.summary()
            events = [f"cycle {cycle}: {event}" for cycle, event in io.events]
    finally:
        if device is not None:
            device.close()
    result = SessionResult(log=log, scenario=scenario, summary=sim_summary(log, scenario),
                           bus=bus_summary, events=events)
    if out_dir is not None:
        result.files = write_outputs(result, out_dir, period_s)
    return result
