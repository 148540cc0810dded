"""The control loop, independent of what is on the other side of the PDOs.

run_loop only sees PDO records through a SlaveIO: SimulatedIO here (plant + firmware models),
the EtherCAT bus in `cranecat run`. The heartbeat is incremented here, every cycle.
"""
from __future__ import annotations

import math
from typing import Callable, Protocol

from cranecat.control.base import Controller
from cranecat.kinematics import crane_to_frame_xyz, forward_xyz
from cranecat.plant import CranePlant, InputSlaveModel, OutputSlaveModel

from .log import CycleLog
from .scenarios import Scenario

SERVO_KEYS = ("servo_slew", "servo_jib", "servo_rotator", "servo_boom", "servo_claw", "servo_telescope")
PLANT_SUBSTEP_S = 0.001     # the plant integrates at <= 1 ms whatever the loop period


class SlaveIO(Protocol):
    def exchange(self, outputs: dict[str, dict], now_s: float) -> dict[str, dict | None]:
        """Send the outputs, return each slave's inputs (None = slave did not answer)."""
        ...


class SimulatedIO:
    """In-process segment: output-slave model -> plant -> input-slave model.

    With `wire=True` every record goes through the PDO codecs, so the controller sees REALs
    rounded to float32 exactly as on the bus.
    """

    def __init__(self, plant: CranePlant, input_model: InputSlaveModel, output_model: OutputSlaveModel,
                 wire: bool = True):
        self.plant = plant
        self.input_model = input_model
        self.output_model = output_model
        self.t = 0.0
        self.input_lost: list[tuple[float, float]] = []     # windows where the input slave is silent
        self._codecs = None
        if wire:
            from cranecat.pdo import codec
            self._codecs = {key: (codec(key, "rx"), codec(key, "tx")) for key in ("input_slave", "output_slave")}

    def _through_wire(self, key: str, direction: int, record: dict) -> dict:
        if self._codecs is None:
            return record
        c = self._codecs[key][direction]
        return c.decode_fast(c.encode_fast(record))

    def exchange(self, outputs: dict[str, dict], now_s: float) -> dict[str, dict | None]:
        # The plant ran since the last exchange with the counts applied then (zero-order hold).
        while self.t < now_s - 1e-12:
            h = min(PLANT_SUBSTEP_S, now_s - self.t)
            self.plant.step(h, self.output_model.applied)
            self.t += h
        out_rx = self._through_wire("output_slave", 0, outputs["output_slave"])
        out_tx = self.output_model.process(out_rx, now_s)
        in_rx = self._through_wire("input_slave", 0, outputs["input_slave"])
        in_tx = self.input_model.process(in_rx, now_s)
        silent = any(start <= now_s < end for start, end in self.input_lost)
        return {
            "output_slave": self._through_wire("output_slave", 1, out_tx),
            "input_slave": None if silent else self._through_wire("input_slave", 1, in_tx),
        }

    def truth(self) -> dict:
        """What only a simulator knows: the true joints and tilt."""
        return {"q": tuple(self.plant.q), "tilt_deg": self.plant.tilt_deg}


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
