"""The simulated segment: both slaves' firmware (host build) on the plant, host as master.

Every record crosses the firmware's own PDO structs (the same bytes SOEM would move), so
the controller sees what the boards publish, REALs rounded to float32 included.
"""
from __future__ import annotations

from cranecat.emu.firmware_slaves import FirmwareCrane
from cranecat.pdo import codec
from cranecat.plant import CranePlant


class FirmwareIO:
    def __init__(self, plant: CranePlant, filter: str = "complementary", faults=()):
        self.plant = plant
        self.crane = FirmwareCrane(plant, filter, faults)
        self.input_lost: list[tuple[float, float]] = []     # windows where the input slave is silent
        self._codecs = {key: (codec(key, "rx"), codec(key, "tx")) for key in ("output_slave", "input_slave")}
        self._slaves = {"output_slave": self.crane.output, "input_slave": self.crane.input}

    def exchange(self, outputs: dict[str, dict], now_s: float) -> dict[str, dict | None]:
        """Firmware and plant up to now_s, then one process-data exchange (inputs as the
        firmware last published them, outputs for the firmware's next iterations)."""
        self.crane.advance(now_s)
        inputs: dict[str, dict | None] = {}
        for key, slave in self._slaves.items():
            rx, tx = self._codecs[key]
            inputs[key] = tx.decode_fast(slave.master_read())
            slave.master_write(rx.encode_fast(outputs[key]))
        if any(start <= now_s < end for start, end in self.input_lost):
            inputs["input_slave"] = None
        return inputs

    def truth(self) -> dict:
        """What only a simulator knows: the true joints and tilt."""
        return {"q": tuple(self.plant.q), "tilt_deg": self.plant.tilt_deg}

    def close(self) -> None:
        self.crane.close()
