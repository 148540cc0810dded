"""cranecat.pdo: PDO records <-> bytes for the cranecat slaves (see docs/CONTRACTS.md).

    from cranecat.pdo import codec, device_info, servo_limits, PdoLengthError
    c = codec("input_slave", "tx"); rec = c.decode_fast(data)

Layouts come from cranecat.pdo.generated_layout, written by `cranecat gen`.
"""
from __future__ import annotations

from functools import lru_cache
from types import ModuleType

from cranecat.pdo.codec import Codec, PdoLengthError, PdoValueError

__all__ = ["codec", "bus_codec", "device_info", "servo_limits", "Codec", "PdoLengthError", "PdoValueError",
           "codecs_for_layout"]


def _layout() -> ModuleType:
    from cranecat.pdo import generated_layout
    return generated_layout


def _pdo(layout, device: str, direction: str):
    try:
        dev = layout.DEVICES[device]
    except KeyError:
        raise KeyError(f"unknown device {device!r} (known: {', '.join(layout.DEVICES)})") from None
    try:
        return dev["pdos"][direction]
    except KeyError:
        raise KeyError(f"{device} has no {direction!r} PDO (has: {', '.join(dev['pdos'])})") from None


@lru_cache(maxsize=None)
def codec(device: str, direction: str) -> Codec:
    """Cached codec of `device` ("input_slave"/"output_slave"), `direction` ("tx"/"rx")."""
    return Codec(device, direction, _pdo(_layout(), device, direction))


@lru_cache(maxsize=None)
def bus_codec(key: str, direction: str) -> Codec:
    """Codec of any position of the crane's bus (generated_segment: our devices and the
    Beckhoff control box)."""
    from cranecat.pdo import generated_segment
    return Codec(key, direction, _pdo(generated_segment, key, direction))


def codecs_for_layout(layout) -> dict[tuple[str, str], Codec]:
    """Codecs of every PDO in another layout module (e.g. one generated from a profile)."""
    return {(key, d): Codec(key, d, pdo) for key, dev in layout.DEVICES.items()
            for d, pdo in dev["pdos"].items()}


def device_info(device: str) -> dict:
    layout = _layout()
    if device not in layout.DEVICES:
        raise KeyError(f"unknown device {device!r} (known: {', '.join(layout.DEVICES)})")
    dev = layout.DEVICES[device]
    pdos = dev["pdos"]
    return {
        "name": dev["name"],
        "vendor_id": layout.VENDOR_ID,
        "product_code": dev["product_code"],
        "revision": dev["revision"],
        "tx_size": pdos["tx"]["size"] if "tx" in pdos else 0,
        "rx_size": pdos["rx"]["size"] if "rx" in pdos else 0,
        "position": dev["position"],
    }


def servo_limits() -> list[tuple[str, int, int, int]]:
    """(name, min, max, neutral) of the output slave's limited rx entries, channel order."""
    fields = _pdo(_layout(), "output_slave", "rx")["fields"]
    return [(f["name"], f["min"], f["max"], f["neutral"]) for f in fields if "min" in f]
