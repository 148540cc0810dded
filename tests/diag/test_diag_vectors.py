"""Diag protocol v1 vectors written from docs/diag-protocol.md (tests/diag/vectors/), checked
against the host parser here and against the firmware formatter / request parser in
test/test_diag_vectors (`pio test -e native`, run below). Checksums are computed from the spec's rule by
each test, never copied from firmware output."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from cranecat.diag.parser import StreamParser
from cranecat.diag.protocol import parse_int, parse_real

REPO = Path(__file__).resolve().parents[2]
VECTORS = REPO / "tests" / "diag" / "vectors" / "protocol_v1.txt"


def spec_checksum(text: str) -> int:
    """docs/diag-protocol.md: XOR of all bytes after '$' (or '?') and before '*'."""
    x = 0
    for ch in text.encode("latin-1"):
        x ^= ch
    return x


def with_checksum(text: str) -> str:
    star = text.rfind("*")
    marker = text[star + 1:]
    if star < 0 or marker not in ("HH", "hh", "XX"):
        return text
    s = spec_checksum(text[1:star])
    digits = {"HH": f"{s:02X}", "hh": f"{s:02x}", "XX": f"{s ^ 0xFF:02X}"}[marker]
    return text[:star + 1] + digits


@dataclass
class LineVector:
    name: str
    calls: list[list[str]] = field(default_factory=list)
    expect: str = ""


def load():
    lines, refuse, requests = [], [], []
    cur = None
    for raw in VECTORS.read_text(encoding="ascii").splitlines():
        if not raw.strip() or raw.startswith("#"):
            continue
        t = raw.split()
        if t[0] == "line":
            cur = LineVector(t[1])
            lines.append(cur)
        elif t[0] == "expect":
            cur.expect = with_checksum(raw[len("expect "):])
            cur = None
        elif t[0] == "refuse":
            refuse.append((t[1], t[2], with_checksum(t[3])))
        elif t[0] == "request":
            requests.append((t[1], t[2], with_checksum(t[-1])))
        else:
            cur.calls.append(t)
    return lines, refuse, requests


LINES, REFUSE, REQUESTS = load()


def _unescape(text: str) -> bytes:
    return text.encode("latin-1").decode("unicode_escape").encode("latin-1")


def test_vector_file_has_every_kind():
    assert len(LINES) >= 7 and len(REFUSE) >= 8 and len(REQUESTS) >= 10
    tags = {v.calls[0][1] for v in LINES}
    assert tags == {"ID", "VAL", "STA", "ESC", "EVT", "RSP"}
    for v in LINES:
        assert v.expect.startswith("$") and v.expect[-3] == "*" and v.expect[-2:] == v.expect[-2:].upper()


@pytest.mark.parametrize("vector", LINES, ids=[v.name for v in LINES])
def test_host_parser_decodes_every_spec_line(vector):
    parser = StreamParser()
    (line,) = parser.feed((vector.expect + "\r\n").encode("ascii"))
    begin = vector.calls[0]
    assert (line.tag, line.seq, line.ms) == (begin[1], int(begin[2]), int(begin[3]))
    assert line.keys == [c[1] for c in vector.calls[1:]]
    for op, key, arg, *rest in vector.calls[1:]:
        text = line.fields[key]
        if op in ("u32", "i32"):
            assert parse_int(text) == int(arg)
        elif op == "hex":
            assert parse_int(text) == int(arg, 16) and len(text) == 2 + int(rest[0])
            assert text[2:] == text[2:].upper()
        elif op == "real":
            want, got = float(arg), parse_real(text)
            if math.isnan(want):
                assert math.isnan(got)
            elif math.isinf(want) or abs(want) >= 1e9:
                assert got == pytest.approx(want, rel=1e-4)
            else:
                assert abs(got - want) <= 0.5e-4 and text.count(".") == 1 and len(text.split(".")[1]) == 4
        elif op == "text":
            raw = _unescape(arg)
            assert text == "".join("_" if b in b"$*," or b < 0x20 or b > 0x7E else chr(b) for b in raw)
    assert parser.counters.lines == 1 and parser.counters.errors == 0


@pytest.mark.parametrize("name,kind,text", REFUSE, ids=[r[0] for r in REFUSE])
def test_host_parser_refuses_lines_that_break_the_spec(name, kind, text):
    parser = StreamParser()
    assert parser.feed((text + "\r\n").encode("ascii")) == []
    counters = parser.counters.as_dict()
    assert counters[kind] == 1, (name, counters)
    assert counters["lines"] == 0


def test_lower_case_checksum_vector_differs_only_in_case():
    (_, _, lower), = [r for r in REFUSE if r[0] == "lower_case_checksum"]
    upper = lower[:-2] + lower[-2:].upper()
    assert lower != upper                                     # the vector's checksum has a letter
    assert len(StreamParser().feed((upper + "\r\n").encode())) == 1


# ---- the firmware side: formatter and request parser (pio test -e native -f test_diag_vectors) ----

def _pio(vectors: Path) -> subprocess.CompletedProcess:
    """The firmware suite test/test_diag_vectors through PlatformIO (the one firmware test
    build), reading `vectors`."""
    if not (REPO / ".piocore").is_dir():
        pytest.skip("offline PlatformIO core not provisioned (tools/setup.sh)")
    env = dict(os.environ, CC_DIAG_VECTORS=str(vectors), PLATFORMIO_DISABLE_UPGRADE_CHECK="1",
               PLATFORMIO_SETTING_ENABLE_TELEMETRY="No", PLATFORMIO_NO_ANSI="1")
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.setdefault("PLATFORMIO_CORE_DIR", str(REPO / ".piocore"))
    return subprocess.run([sys.executable, "-m", "platformio", "test", "-e", "native", "-f", "test_diag_vectors",
                           "-v"], cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


def test_firmware_formats_and_classifies_every_vector():
    proc = _pio(VECTORS)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    for case in ("FileIsThere", "FormatterWritesTheSpecLines", "RequestParserClassifiesTheSpecRequests"):
        assert f"[       OK ] SpecVectors.{case}" in out, out[-3000:]
    assert "3 test cases: 3 succeeded" in out


def test_firmware_check_fails_on_a_changed_vector(tmp_path):
    changed = tmp_path / "changed.txt"
    changed.write_text(VECTORS.read_text().replace("encoder2_rad=1.5000", "encoder2_rad=1.500")
                       .replace("request rate_value_missing BadArg", "request rate_value_missing SetRate"))
    proc = _pio(changed)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "vector val_reals_fixed_point" in out and "request rate_value_missing" in out
