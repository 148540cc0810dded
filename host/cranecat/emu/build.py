"""Assemble the emulated cranecat segment: slave order, SII images, applications."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cranecat import REPO_ROOT

from .apps import PlantSetup, SlaveApplication, build_applications
from .eeprom import EepromTiming
from .esc import Esc
from .segment import Segment
from .sii import EepromImage

# Bus order as on the crane (docs/CONTRACTS.md): output slave first.
SLAVE_KEYS = ("output_slave", "input_slave")
_GENERATED_NAMES = {"output_slave": "CRANECAT_OUTPUT.bin", "input_slave": "CRANECAT_INPUT.bin"}


def default_image_path(key: str) -> Path:
    """The image `cranecat gen` writes for this slave (esi/generated/)."""
    return REPO_ROOT / "esi" / "generated" / _GENERATED_NAMES[key]


@dataclass
class EmulatedSegment:
    segment: Segment
    applications: dict[str, SlaveApplication]
    images: dict[str, EepromImage]
    app_kind: str = "loopback"
    plant_setup: PlantSetup = PlantSetup()

    def restart_applications(self) -> None:
        """Freshly booted firmware and plant (initial pose, firmware time 0)."""
        self.applications = build_applications(self.app_kind, list(SLAVE_KEYS), self.plant_setup)

    def flush_eeproms(self) -> None:
        for image in self.images.values():
            image.flush()


def build_segment(*, app: str = "loopback", strict: bool = False,
                  sii_paths: dict[str, Path] | None = None, eeprom_dir: Path | None = None,
                  plant_setup: PlantSetup = PlantSetup(), clock: Callable[[], float] = time.monotonic,
                  eeprom_timing: EepromTiming = EepromTiming()) -> EmulatedSegment:
    sii_paths = sii_paths or {}
    images, slaves = {}, []
    for key in SLAVE_KEYS:
        source = Path(sii_paths.get(key) or default_image_path(key))
        if not source.exists():
            raise FileNotFoundError(f"SII image for {key} not found: {source} (run `cranecat gen`)")
        persist = eeprom_dir / f"{key}.bin" if eeprom_dir is not None else None
        images[key] = EepromImage.load(source, persist)
        slaves.append(Esc(key, images[key], strict=strict, clock=clock, eeprom_timing=eeprom_timing))
    segment = Segment(slaves, clock=clock)
    applications = build_applications(app, list(SLAVE_KEYS), plant_setup)
    return EmulatedSegment(segment, applications, images, app, plant_setup)
