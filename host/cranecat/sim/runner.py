"""Build a simulated session (plant, the slaves' firmware, controller, scenario) and run it."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cranecat.control import ControlConfig, make_controller
from cranecat.plant import CranePlant, PlantParams
from cranecat.session.loop import run_loop

from .firmware_io import FirmwareIO
from .log import CycleLog, summary
from .scenarios import Scenario, make_scenario

# Each controller runs with the input firmware build it was made for: the seed's MA-32 tilt
# average (env input_slave_ma32) or the cranecat complementary filter.
FIRMWARE_FILTER = {"seed": "ma32", "cranecat": "complementary"}
REALTIME_PRIORITY = 40      # SCHED_FIFO of a paced simulation's loop thread (as `cranecat demo`)


@dataclass
class SimResult:
    log: CycleLog
    scenario: Scenario
    summary: dict


def simulate(scenario: str, controller: str, *, dt: float = 0.01,
             plant: PlantParams | str | Path | None = None,
             config: ControlConfig | str | Path | None = None,
             duration_s: float | None = None, seed: int = 0, input_filter: str | None = None,
             progress: Callable[[float, float], None] | None = None, hooks=None,
             realtime: bool = False) -> SimResult:
    """`hooks`: see run_loop; `realtime`: one cycle per dt of wall-clock time (for the HMI)."""
    params = plant if isinstance(plant, PlantParams) else PlantParams.load(plant)
    if not isinstance(config, ControlConfig):
        config = ControlConfig.load(config, controller)
    ctrl = make_controller(controller, config, dt=dt)
    scen = make_scenario(scenario, config)
    crane = CranePlant(params, seed=seed, tilt=scen.tilt)
    io = FirmwareIO(crane, input_filter or FIRMWARE_FILTER[controller], scen.faults)
    io.input_lost = list(scen.input_lost)
    try:
        if not realtime:
            log = run_loop(io, ctrl, scen, dt, duration_s=duration_s, progress=progress, hooks=hooks)
        else:
            from cranecat.realtime import fifo_priority, steady_gc
            from cranecat.hmi.pacing import PacedIO

            # Paced like `cranecat run`: SCHED_FIFO when permitted, short GC pauses.
            with fifo_priority(REALTIME_PRIORITY), steady_gc():
                log = run_loop(PacedIO(io, dt), ctrl, scen, dt, duration_s=duration_s, progress=progress,
                               hooks=hooks)
    finally:
        io.close()
    return SimResult(log=log, scenario=scen, summary=summary(log, scen))
