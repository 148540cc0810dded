"""Build a simulated session (plant, firmware models, controller, scenario) and run it."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cranecat.control import ControlConfig, make_controller
from cranecat.plant import CranePlant, InputSlaveModel, OutputSlaveModel, PlantParams

from .log import CycleLog, summary
from .loop import SimulatedIO, run_loop
from .scenarios import Scenario, make_scenario

# Each controller runs with the input firmware it was built with: the seed's MA-32 sketch at
# ~20 Hz, or the cranecat firmware's complementary filter at 200 Hz.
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
    input_model = InputSlaveModel(crane, filter=input_filter or FIRMWARE_FILTER[controller])
    for fault in scen.faults:
        input_model.inject(*fault)
    io = SimulatedIO(crane, input_model, OutputSlaveModel())
    io.input_lost = list(scen.input_lost)
    if not realtime:
        log = run_loop(io, ctrl, scen, dt, duration_s=duration_s, progress=progress, hooks=hooks)
    else:
        from cranecat.ethercat.realtime import fifo_priority, steady_gc
        from cranecat.hmi.pacing import PacedIO

        # Paced like `cranecat run`: SCHED_FIFO when permitted, short GC pauses.
        with fifo_priority(REALTIME_PRIORITY), steady_gc():
            log = run_loop(PacedIO(io, dt), ctrl, scen, dt, duration_s=duration_s, progress=progress, hooks=hooks)
    return SimResult(log=log, scenario=scen, summary=summary(log, scen))
