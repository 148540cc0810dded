"""Assemble the emulated segment from a list of devices: bus order, SII images, applications.

`crane_devices()` is the crane's bus of esi/segment.yaml (Beckhoff control box, then our two
slaves); `bench_devices()` the two-slave bench. Each `EmulatedDevice` says where its SII image
comes from and how its AL state machine behaves; `build_segment` turns the list into ESCs and
gives each position its application: our slaves the slaves' firmware (cranecat.emu.apps / firmware_apps),
the Beckhoff positions the device models of cranecat.emu.beckhoff.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from cranecat import REPO_ROOT

from .apps import PlantSetup, SlaveApplication, build_applications
from .eeprom import EepromTiming
from .esc import Esc
from .segment import Segment
from .sii import EepromImage

# Bus order of the bench (docs/CONTRACTS.md): output slave first.
SLAVE_KEYS = ("output_slave", "input_slave")
_GENERATED_NAMES = {"output_slave": "CRANECAT_OUTPUT.bin", "input_slave": "CRANECAT_INPUT.bin"}
SEGMENT_KINDS = ("crane", "bench")


def default_image_path(key: str) -> Path:
    """The image `cranecat gen` writes for the device at this position (esi/generated/):
    our slaves' from esi/slaves.yaml, the Beckhoff devices' from esi/segment.yaml."""
    if key in _GENERATED_NAMES:
        return REPO_ROOT / "esi" / "generated" / _GENERATED_NAMES[key]
    from cranecat.pdo import generated_segment
    return REPO_ROOT / "esi" / "generated" / f"{generated_segment.DEVICES[key]['name']}.bin"


@dataclass(frozen=True)
class EmulatedDevice:
    key: str
    image: Path
    strict: bool | None = None      # None: the segment's --al-mode; True/False: the device's own
    ours: bool = True               # firmware model (apps) or third-party device model (beckhoff)


def bench_devices(sii_paths: dict[str, Path | None] | None = None) -> list[EmulatedDevice]:
    sii_paths = sii_paths or {}
    return [EmulatedDevice(key, Path(sii_paths.get(key) or default_image_path(key))) for key in SLAVE_KEYS]


def crane_devices(sii_paths: dict[str, Path | None] | None = None) -> list[EmulatedDevice]:
    """esi/segment.yaml's positions. The EK1818 has no microcontroller (device emulation);
    the EL3255 runs a full AL state machine."""
    from cranecat.pdo import generated_segment as layout
    sii_paths = sii_paths or {}
    devices = []
    for key in layout.POSITIONS:
        info = layout.DEVICES[key]
        image = Path(sii_paths.get(key) or default_image_path(key))
        if info["ours"]:
            devices.append(EmulatedDevice(key, image))
        else:
            devices.append(EmulatedDevice(key, image, strict=info["mailbox"] is not None, ours=False))
    return devices


@dataclass
class EmulatedSegment:
    segment: Segment
    applications: dict[str, SlaveApplication]
    images: dict[str, EepromImage]
    app_kind: str = "loopback"
    plant_setup: PlantSetup = PlantSetup()
    devices: list[EmulatedDevice] = field(default_factory=list)
    box: Any = None                 # cranecat.emu.beckhoff.BoxWorld when the box is emulated
    box_script: Path | None = None

    def restart_applications(self) -> None:
        """Freshly booted firmware and plant (initial pose, firmware time 0); the box keeps
        what the operator set, its script starts over."""
        self.applications = _applications(self.devices, self.app_kind, self.plant_setup, self.box, self.segment)
        if self.box is not None and self.box_script is not None:
            self.box.load_script(self.box_script)

    def flush_eeproms(self) -> None:
        for image in self.images.values():
            image.flush()


def _applications(devices: list[EmulatedDevice], app: str, setup: PlantSetup, box, segment: Segment) -> dict:
    ours = [d.key for d in devices if d.ours]
    apps = dict(build_applications(app, ours, setup)) if ours else {}
    third = [d.key for d in devices if not d.ours]
    if third:
        from .beckhoff import build_box_applications
        siis = {esc.key: esc.sii for esc in segment.slaves if esc.key in third}
        apps.update(build_box_applications(third, box, siis))
    return {d.key: apps[d.key] for d in devices}


def build_segment(*, app: str = "loopback", strict: bool = False, devices: list[EmulatedDevice] | None = None,
                  sii_paths: dict[str, Path | None] | None = None, eeprom_dir: Path | None = None,
                  plant_setup: PlantSetup = PlantSetup(), clock: Callable[[], float] = time.monotonic,
                  eeprom_timing: EepromTiming = EepromTiming(), box_script: Path | None = None,
                  box_joystick: str | None = None) -> EmulatedSegment:
    """`devices` in bus order (default: the bench); `sii_paths` overrides bench images."""
    devices = devices if devices is not None else bench_devices(sii_paths)
    images, slaves = {}, []
    for dev in devices:
        if not dev.image.exists():
            raise FileNotFoundError(f"SII image for {dev.key} not found: {dev.image} (run `cranecat gen`)")
        persist = eeprom_dir / f"{dev.key}.bin" if eeprom_dir is not None else None
        images[dev.key] = EepromImage.load(dev.image, persist)
        slaves.append(Esc(dev.key, images[dev.key], strict=strict if dev.strict is None else dev.strict,
                          clock=clock, eeprom_timing=eeprom_timing))
    segment = Segment(slaves, clock=clock)
    box = None
    if any(not d.ours for d in devices):
        from .beckhoff import BoxWorld
        box = BoxWorld()
        if box_script is not None:
            box.load_script(box_script)
        if box_joystick is not None:
            box.open_joystick(box_joystick)
    applications = _applications(devices, app, plant_setup, box, segment)
    return EmulatedSegment(segment, applications, images, app, plant_setup, list(devices), box, box_script)


__all__ = ["EmulatedDevice", "EmulatedSegment", "SEGMENT_KINDS", "SLAVE_KEYS", "bench_devices", "build_segment",
           "crane_devices", "default_image_path"]
