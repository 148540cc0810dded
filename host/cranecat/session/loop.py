"""The control loop, independent of what is on the other side of the PDOs.

run_loop only sees PDO records through a SlaveIO: cranecat.sim.firmware_io.FirmwareIO (the
plant and the slaves' firmware built for the host) in `cranecat sim`,
cranecat.ethercat.io.EtherCatIO (the bus) in `cranecat run` and `demo`. It imports neither
the plant nor the bus. The heartbeat is incremented here, every cycle.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Protocol

from cranecat.control.base import Controller
from cranecat.kinematics import crane_to_frame_xyz, forward_xyz
from cranecat.sim.log import CycleLog

if TYPE_CHECKING:
    from cranecat.sim.scenarios import Scenario

SERVO_KEYS = ("servo_slew", "servo_jib", "servo_rotator", "servo_boom", "servo_claw", "servo_telescope")


class SlaveIO(Protocol):
    def exchange(self, outputs: dict[str, dict], now_s: float) -> dict[str, dict | None]:
        """Send the outputs, return each slave's inputs (None = slave did not answer)."""
        ...


def ground_point(pos_s: tuple[float, float, float], tilt_rad: float) -> tuple[float, float, float]:
    """Tool point in the ground frame {f}, shifted by r2a so it equals {s} at zero tilt."""
    f = crane_to_frame_xyz(*pos_s, tilt_rad)
    base = crane_to_frame_xyz(0.0, 0.0, 0.0, 0.0)     # = r2a
    return f[0] - base[0], f[1] - base[1], f[2] - base[2]


def run_loop(io: SlaveIO, controller: Controller, scenario: Scenario, dt: float,
             duration_s: float | None = None,
             progress: Callable[[float, float], None] | None = None, hooks=None) -> CycleLog:
    """Run `scenario` for its duration (or `duration_s`) at period dt; return the cycle log.

    `hooks` (cranecat.record.LoopHooks) sees every cycle and may set the HMI switches.
    """
    duration = scenario.duration_s if duration_s is None else min(duration_s, scenario.duration_s)
    cycles = int(round(duration / dt)) + 1
    log = CycleLog(controller=controller.name, scenario=scenario.name, dt=dt)
    truth = getattr(io, "truth", None)
    heartbeat = 0
    counts = [0] * 6                    # 0 = "no command": the output slave applies neutral
    report_every = max(1, cycles // 20)
    if hooks is not None:
        hooks.start(io, controller, scenario, dt)
    for k in range(cycles):
        now = k * dt
        heartbeat = (heartbeat + 1) & 0xFFFF
        outputs = {
            "output_slave": {"heartbeat": heartbeat, **dict(zip(SERVO_KEYS, counts))},
            "input_slave": scenario.input_command(now),
        }
        inputs = io.exchange(outputs, now)
        op = scenario.operator(now)
        if hooks is not None:
            op = hooks.operator(op, now)
        out = controller.step(inputs, op, now)
        counts = out.counts
        if hooks is not None:
            hooks.on_cycle(k, now, outputs, inputs, op, out)
        measured_tilt = inputs["input_slave"]["tilt_deg"] if inputs["input_slave"] else math.nan
        if truth is not None:
            state = truth()
            q_true, tilt_true = state["q"], state["tilt_deg"]
            pos_true = forward_xyz(*q_true)
            ground = ground_point(pos_true, math.radians(tilt_true))
        else:
            q_true, tilt_true, pos_true = (math.nan,) * 4, measured_tilt, out.pos
            ground = ground_point(out.pos, math.radians(measured_tilt) if op.heave else 0.0)
        applied = inputs["output_slave"]
        log.append(now, out, op, counts=counts,
                   applied=[applied[f"applied_{key[6:]}"] for key in SERVO_KEYS] if applied else [0] * 6,
                   q_true=q_true, pos_true=pos_true, ground=ground, tilt_true=tilt_true,
                   tilt_measured=measured_tilt)
        if progress is not None and (k % report_every == 0 or k == cycles - 1):
            progress(now, duration)
    return log
