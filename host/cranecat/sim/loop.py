"""The simulated side of the PDOs: the output-slave model, the crane plant and the input-slave
model behind the SlaveIO exchange that cranecat.session.loop.run_loop drives."""
from __future__ import annotations

from cranecat.plant import CranePlant, InputSlaveModel, OutputSlaveModel

PLANT_SUBSTEP_S = 0.001     # the plant integrates at <= 1 ms whatever the loop period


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
