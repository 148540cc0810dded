"""cranecat diag protocol v1: framing, checksum, line objects (docs/diag-protocol.md).

Pure functions, no I/O. The firmware counterpart is firmware/lib/diag/diag_format.cpp.
"""
from __future__ import annotations

from cranecat.errors import InputError
import re
from dataclasses import dataclass, field

PROTOCOL_VERSION = 1
DEFAULT_BAUD = 115200
MAX_LINE = 512                      # bytes including '$' and CR LF
TAGS = ("ID", "VAL", "EVT", "ESC", "STA", "RSP")
REAL_DECIMALS = 4
MAX_RATE_HZ = 50

_KEY_RE = re.compile(r"[a-z0-9_]+\Z")
_TAG_RE = re.compile(r"[A-Z][A-Z0-9]{0,7}\Z")


class LineError(InputError, ValueError):
    """A framed line that is not valid; `kind` is the counter it belongs to."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def checksum(body: bytes) -> int:
    """XOR of every byte (the bytes between '$' and '*')."""
    x = 0
    for b in body:
        x ^= b
    return x


@dataclass
class Line:
    tag: str
    seq: int
    ms: int
    fields: dict[str, str]
    raw: bytes = b""
    host_time: float = 0.0
    known: bool = True
    keys: list[str] = field(default_factory=list)   # field order as received

    def get_int(self, key: str, default: int | None = None) -> int | None:
        try:
            return parse_int(self.fields[key])
        except (KeyError, ValueError):
            return default


def parse_int(text: str) -> int:
    """Decimal (optionally negative) or 0x hex, as the firmware writes them."""
    if text.startswith(("0x", "0X")):
        if len(text) < 3:
            raise ValueError(text)
        return int(text[2:], 16)
    if not text or not (text.isdigit() or (text[0] == "-" and text[1:].isdigit())):
        raise ValueError(f"not an integer: {text!r}")
    return int(text)


def parse_real(text: str) -> float:
    """A REAL as the firmware writes it: fixed point, d.dddde+NN, nan, inf, -inf."""
    if text in ("nan", "inf", "-inf"):
        return float(text)
    if not re.fullmatch(r"-?\d+(\.\d+)?(e[+-]\d+)?", text):
        raise ValueError(f"not a number: {text!r}")
    return float(text)


def parse_line(raw: bytes) -> Line:
    """Parse one framed line ('$' ... '*HH', CR LF optional). Raises LineError."""
    line = raw.rstrip(b"\r\n")
    if not line.startswith(b"$"):
        raise LineError("malformed", "line does not start with '$'")
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 3:
        raise LineError("truncated", "no '*HH' checksum at the end")
    body = line[1:star]
    try:
        want = int(line[star + 1:].decode("ascii"), 16)
    except (UnicodeDecodeError, ValueError):
        raise LineError("bad_checksum", "checksum is not two hex digits") from None
    if checksum(body) != want:
        raise LineError("bad_checksum", f"checksum {want:02X}, computed {checksum(body):02X}")
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError:
        raise LineError("malformed", "non-ASCII byte in a line") from None
    parts = text.split(",")
    if len(parts) < 3:
        raise LineError("malformed", "fewer than TAG,SEQ,MS")
    tag, seq_s, ms_s = parts[0], parts[1], parts[2]
    if not _TAG_RE.match(tag):
        raise LineError("malformed", f"bad tag {tag!r}")
    if not (seq_s.isdigit() and ms_s.isdigit()):
        raise LineError("malformed", "SEQ/MS not decimal")
    seq, ms = int(seq_s), int(ms_s)
    if seq > 0xFFFF or ms > 0xFFFFFFFF:
        raise LineError("malformed", "SEQ/MS out of range")
    fields: dict[str, str] = {}
    keys: list[str] = []
    for part in parts[3:]:
        key, sep, value = part.partition("=")
        if not sep or not _KEY_RE.match(key):
            raise LineError("malformed", f"bad field {part!r}")
        if key in fields:
            raise LineError("malformed", f"duplicate field {key!r}")
        fields[key] = value
        keys.append(key)
    return Line(tag=tag, seq=seq, ms=ms, fields=fields, raw=raw, known=tag in TAGS, keys=keys)


def format_line(tag: str, seq: int, ms: int, fields) -> bytes:
    """Build a line exactly as the firmware does (for fake slaves and tests).

    `fields`: iterable of (key, value) with value already text, or a dict.
    """
    items = fields.items() if isinstance(fields, dict) else fields
    body = ",".join([tag, str(seq & 0xFFFF), str(ms & 0xFFFFFFFF)] + [f"{k}={v}" for k, v in items])
    raw = body.encode("ascii")
    return b"$" + raw + b"*" + f"{checksum(raw):02X}".encode() + b"\r\n"


def format_real(value: float, decimals: int = REAL_DECIMALS) -> str:
    """Text of a REAL as the firmware writes it (same rounding for exactly representable values)."""
    if value != value:
        return "nan"
    if value in (float("inf"), float("-inf")):
        return "inf" if value > 0 else "-inf"
    a = abs(value)
    if a >= 1e9:
        exp = 0
        while a >= 10.0:
            a /= 10.0
            exp += 1
        mant = f"{a:.{decimals}f}"
        if mant.startswith("10"):
            mant, exp = f"{1.0:.{decimals}f}", exp + 1
        return ("-" if value < 0 else "") + f"{mant}e+{exp:02d}"
    text = f"{a:.{decimals}f}"
    if value < 0 and float(text) != 0.0:
        text = "-" + text
    return text


def format_request(command: str, with_checksum: bool = False) -> bytes:
    """A request ("ID", "STATUS", "RATE=20") as bytes, CR LF terminated."""
    body = command.encode("ascii")
    if with_checksum:
        return b"?" + body + b"*" + f"{checksum(body):02X}".encode() + b"\r\n"
    return b"?" + body + b"\r\n"
