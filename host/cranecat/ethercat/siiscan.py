"""A quick SII summary of a live slave: header fields and the category list, read through SOEM.

Reads only the header and one word pair per category, so `cranecat scan` stays fast.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

from cranecat.esi import sii

FIRST_CATEGORY_WORD = sii.CATEGORIES_START // 2
MAX_CATEGORIES = 32


@dataclass
class SiiSummary:
    config_crc_ok: bool
    eeprom_kbit: int  # from word 0x3E: (size + 1) kbit
    version: int
    categories: list[tuple[str, int]] = field(default_factory=list)  # (name, size in words)

    def describe(self) -> str:
        cats = ", ".join(f"{n}({w})" for n, w in self.categories) or "none"
        return (f"EEPROM {self.eeprom_kbit} kbit, SII version {self.version}, config CRC "
                f"{'ok' if self.config_crc_ok else 'BAD'}, categories: {cats}")


def _words(slave, word: int) -> tuple[int, int]:
    return struct.unpack("<HH", slave.eeprom_read(word))


def read_summary(slave) -> SiiSummary:
    header = b"".join(slave.eeprom_read(w) for w in range(0, 8, 2))
    size_word, version = _words(slave, 0x3E)
    summary = SiiSummary(
        config_crc_ok=sii.header_crc_ok(header),
        eeprom_kbit=size_word + 1,
        version=version,
    )
    word = FIRST_CATEGORY_WORD
    for _ in range(MAX_CATEGORIES):
        cat_type, cat_words = _words(slave, word)
        if cat_type == sii.CAT_END:
            break
        summary.categories.append((sii.CATEGORY_NAMES.get(cat_type & 0x7FFF, f"type{cat_type}"), cat_words))
        word += 2 + cat_words
    return summary


def read_to_end(slave, max_bytes: int = 4096) -> bytes:
    """The SII from word 0 through its end marker, read through SOEM (category by category,
    so a 4 KiB EEPROM holding 900 bytes costs 900 bytes of reads). A walk that finds no end
    marker within `max_bytes` returns what it read."""
    out = bytearray()

    def fill(nbytes: int) -> None:
        while len(out) < min(nbytes, max_bytes):
            out.extend(slave.eeprom_read(len(out) // 2))

    fill(sii.CATEGORIES_START)
    pos = sii.CATEGORIES_START
    while pos + 4 <= max_bytes:
        fill(pos + 4)
        cat_type, cat_words = struct.unpack_from("<HH", out, pos)
        if cat_type == sii.CAT_END:
            return bytes(out[:pos + 2])
        pos += 4 + 2 * cat_words
        fill(pos)
    return bytes(out[:max_bytes])
