"""SII EEPROM read / write / verify through SOEM, and checks of an image before writing it.

SOEM's primitives (pysoem CdefSlave): eeprom_read(word) -> 4 bytes (two words),
eeprom_write(word, 2 bytes). The SII header keeps the identity at word 0x08 (vendor),
0x0A (product code), 0x0C (revision); bytes 0..13 are the ESC configuration area, guarded by
the CRC-8 in byte 14. The layout itself is cranecat.esi.sii's.
"""
from __future__ import annotations

import struct

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from cranecat import REPO_ROOT
from cranecat.esi import sii

from .errors import EepromError
from .segment import ExpectedSlave

SII_BYTES = 4096
READ_CHUNK_WORDS = 2  # pysoem returns 32 bits per read

Progress = Callable[[int, int], None]  # (done, total) in bytes


def generated_dir() -> Path:
    """esi/generated of the source tree this package belongs to."""
    return REPO_ROOT / "esi" / "generated"


def default_image_path(expected: ExpectedSlave) -> Path:
    return generated_dir() / f"{expected.name}.bin"


@dataclass(frozen=True)
class ImageIdentity:
    vendor_id: int
    product_code: int
    revision: int
    serial: int
    name: str | None  # from the Strings/General categories when cranecat.esi.sii can parse it
    crc_ok: bool

    def describe(self) -> str:
        name = self.name or "?"
        crc = "ok" if self.crc_ok else "BAD"
        return (f"{name}: vendor 0x{self.vendor_id:08X}, product 0x{self.product_code:08X}, "
                f"revision 0x{self.revision:08X}, serial {self.serial}, config CRC {crc}")


def _sii_name(image: bytes) -> str | None:
    """Device name (General category's name string), None when the image does not parse."""
    try:
        parsed = sii.parse(image)
        if parsed.general is None:
            return None
        return parsed.string(parsed.general.name_idx) or None
    except (sii.SiiError, struct.error, IndexError, UnicodeDecodeError):  # an unparsable image still has an identity
        return None


def image_identity(image: bytes) -> ImageIdentity:
    if len(image) < sii.IDENTITY_END:
        raise EepromError(f"SII image too short: {len(image)} bytes")
    header = sii.parse(image, lenient=True)     # the header words; categories may be damaged
    return ImageIdentity(
        vendor_id=header.vendor_id,
        product_code=header.product_code,
        revision=header.revision,
        serial=header.serial,
        name=_sii_name(image),
        crc_ok=header.crc_ok,
    )


def image_problems(image: bytes, expected: ExpectedSlave, eeprom_bytes: int = SII_BYTES) -> list[str]:
    """Why `image` is not the YAML's image for `expected` (empty list: it is)."""
    label = f"slave {expected.soem_index} ({expected.name})"
    if len(image) > eeprom_bytes or len(image) % 2:
        return [f"image is {len(image)} bytes; the EEPROM takes an even size up to {eeprom_bytes}"]
    ident = image_identity(image)
    problems = []
    for what, want, got in (("vendor id", expected.vendor_id, ident.vendor_id),
                            ("product code", expected.product_code, ident.product_code),
                            ("revision", expected.revision, ident.revision)):
        if want != got:
            problems.append(f"{label}: image {what} 0x{got:08X}, YAML expects 0x{want:08X}")
    if ident.name is not None and ident.name != expected.name:
        problems.append(f"{label}: image device name {ident.name!r}, YAML expects {expected.name!r}")
    if not ident.crc_ok:
        problems.append(f"image configuration-area CRC 0x{image[sii.HEADER_CRC_BYTES]:02X} is wrong "
                        f"(computed 0x{sii.crc8(image[:sii.HEADER_CRC_BYTES]):02X})")
    return problems


def read_sii(slave, nbytes: int = SII_BYTES, progress: Progress | None = None) -> bytes:
    """Read the first `nbytes` of the slave's EEPROM."""
    out = bytearray()
    words = (nbytes + 1) // 2
    for word in range(0, words, READ_CHUNK_WORDS):
        out += slave.eeprom_read(word)
        if progress and (len(out) % 256 == 0 or len(out) >= nbytes):
            progress(min(len(out), nbytes), nbytes)
    return bytes(out[:nbytes])


def write_sii(slave, image: bytes, progress: Progress | None = None,
              current: bytes | None = None) -> int:
    """Write `image` word by word; words already equal to `current` are skipped.

    Returns the number of words written. EEPROM cells wear and each write costs a few ms on a
    real LAN9252, so an unchanged word is not rewritten.
    """
    import pysoem

    total = len(image)
    written = 0
    for offset in range(0, total, 2):
        chunk = image[offset:offset + 2]
        if current is None or current[offset:offset + 2] != chunk:
            try:
                slave.eeprom_write(offset // 2, chunk)
            except pysoem.EepromError as exc:
                raise EepromError(f"EEPROM write failed at word 0x{offset // 2:04X}: {exc.message}") from exc
            written += 1
        if progress and ((offset + 2) % 256 == 0 or offset + 2 >= total):
            progress(offset + 2, total)
    return written


def differing_words(a: bytes, b: bytes) -> list[int]:
    n = min(len(a), len(b))
    diffs = [i // 2 for i in range(0, n, 2) if a[i:i + 2] != b[i:i + 2]]
    if len(a) != len(b):
        diffs.append(n // 2)
    return diffs


def verify_sii(slave, image: bytes, progress: Progress | None = None) -> list[int]:
    """Word addresses where the EEPROM differs from `image` (empty: identical)."""
    return differing_words(read_sii(slave, len(image), progress), image)
