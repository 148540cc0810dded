"""SII EEPROM content of one emulated slave: the image bytes (`EepromImage`, optionally
persisted) and the few facts the ESC and the application side take from them.

Parsing is cranecat.esi.sii's (`parse(..., lenient=True)`: an ESC must come up with whatever
the EEPROM holds, so damaged categories are tolerated rather than raised); this module only
derives what the emulated ESC needs from the resulting `SiiImage`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cranecat.esi.model import SM_KINDS
from cranecat.esi.sii import SiiImage, parse

SM_TYPE_OUTPUTS = SM_KINDS["outputs"][0]     # SII SyncM type byte: 3
SM_TYPE_INPUTS = SM_KINDS["inputs"][0]       # 4


def read_sii(image: bytes) -> SiiImage:
    """The SII as the emulated ESC / firmware reads it (tolerant; SiiError only for an image
    shorter than the identity words)."""
    return parse(image, lenient=True)


@dataclass(frozen=True)
class ProcessDataSm:
    """A process-data SyncManager as the SII describes it."""
    index: int          # position in the SyncM category = SM number
    start: int
    control: int
    length: int         # bytes mapped by the TxPDOs/RxPDOs assigned to this SM


def process_data_sm(sii: SiiImage, sm_type: int) -> ProcessDataSm | None:
    """The first SyncManager of `sm_type` (SM_TYPE_OUTPUTS / SM_TYPE_INPUTS), None if absent."""
    for index, sm in enumerate(sii.syncm):
        if sm.type == sm_type:
            bits = sum(pdo.bit_len for pdo in sii.txpdo + sii.rxpdo if pdo.sm == index)
            return ProcessDataSm(index, sm.start, sm.control, (bits + 7) // 8)
    return None


class EepromImage:
    """The EEPROM contents as a word-addressable store, optionally persisted to a file.

    The chip has the size the image's size word (0x3E: KiBit - 1) declares — 4 KiB (24C32
    class) for our slaves, 2 KiB for the Beckhoff images — or 4 KiB when the word is not
    sane, at least the next power of two that holds the file. It acknowledges every address,
    ignores the address bits above its size (an address past the end wraps to the start,
    also in the middle of an 8-byte read) and reads 0xFF where the file ends before the chip."""

    CHIP_DEFAULT_BYTES = 4096

    def __init__(self, image: bytes, persist_path: Path | None = None):
        if len(image) % 2:
            raise ValueError("SII image length must be even")
        self.data = bytearray(image)
        self.persist_path = persist_path
        self.dirty = False
        size_word = int.from_bytes(self.data[0x7C:0x7E], "little") if len(self.data) >= 0x7E else 0xFFFF
        declared = (size_word + 1) * 128 if size_word < 0x100 else self.CHIP_DEFAULT_BYTES
        self.capacity = 128
        while self.capacity < max(declared, len(self.data)):
            self.capacity *= 2

    @classmethod
    def load(cls, path: Path, persist_path: Path | None = None) -> "EepromImage":
        source = persist_path if persist_path is not None and persist_path.exists() else path
        return cls(source.read_bytes(), persist_path)

    @property
    def words(self) -> int:
        return len(self.data) // 2

    def _byte(self, address: int) -> int:
        address %= self.capacity
        return self.data[address] if address < len(self.data) else 0xFF

    def read(self, word_address: int, n_bytes: int) -> bytes:
        """n_bytes from word_address as the chip returns them (wrapping, 0xFF past the file)."""
        start = word_address * 2
        return bytes(self._byte(start + i) for i in range(n_bytes))

    def write_word(self, word_address: int, value: bytes) -> bool:
        start = (word_address * 2) % self.capacity
        if start + 2 > len(self.data):                  # the chip is larger than the file
            self.data.extend(b"\xff" * (start + 2 - len(self.data)))
        self.data[start:start + 2] = value[:2]
        self.dirty = True
        return True

    def flush(self) -> None:
        if self.dirty and self.persist_path is not None:
            tmp = self.persist_path.with_suffix(self.persist_path.suffix + ".tmp")
            tmp.write_bytes(self.data)
            tmp.replace(self.persist_path)
            self.dirty = False
