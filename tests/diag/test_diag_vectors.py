"""Diag protocol v1 vectors written from docs/diag-protocol.md (tests/diag/vectors/), checked
against the host parser here and against the firmware formatter / request parser in
test/test_diag_vectors (built and run below). Checksums are computed from the spec's rule by
each test, never copied from firmware output."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from cranecat.diag.parser import StreamParser
from cranecat.diag.protocol import parse_int, parse_real

REPO = Path(__file__).resolve().parents[2]
VECTORS = REPO / "tests" / "diag" / "vectors" / "protocol_v1.txt"
LIB = REPO / "firmware" / "lib"
SUITE = REPO / "test" / "test_diag_vectors" / "test_diag_vectors.cpp"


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


# ---- the firmware side: formatter and request parser, built on the host -----------------

def _gtest_available() -> bool:
    return any(Path(p).exists() for p in ("/usr/lib/x86_64-linux-gnu/libgtest.a", "/usr/lib/libgtest.a",
                                           "/usr/local/lib/libgtest.a", "/usr/lib/aarch64-linux-gnu/libgtest.a"))


@pytest.fixture(scope="module")
def firmware_vectors(tmp_path_factory) -> Path:
    if shutil.which("g++") is None or not _gtest_available():
        pytest.skip("g++ / libgtest-dev not installed (tools/setup.sh installs them)")
    exe = tmp_path_factory.mktemp("diag_vectors") / "test_diag_vectors"
    sources = [str(SUITE), str(LIB / "diag" / "diag_format.cpp"), str(LIB / "diag" / "diag_request.cpp")]
    includes = [f"-I{LIB / d}" for d in ("diag", "hal", "pdo")]
    proc = subprocess.run(["g++", "-std=gnu++17", "-Wall", "-Wextra", "-Werror", "-O1", *includes, *sources,
                           "-lgtest", "-lgtest_main", "-pthread", "-o", str(exe)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def _run(exe: Path, vectors: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, CC_DIAG_VECTORS=str(vectors))
    return subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=60)


def test_firmware_formats_and_classifies_every_vector(firmware_vectors):
    proc = _run(firmware_vectors, VECTORS)
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "[  PASSED  ] 3 tests." in proc.stdout


def test_firmware_check_fails_on_a_changed_vector(firmware_vectors, tmp_path):
    changed = tmp_path / "changed.txt"
    changed.write_text(VECTORS.read_text().replace("encoder2_rad=1.5000", "encoder2_rad=1.500")
                       .replace("request rate_value_missing BadArg", "request rate_value_missing SetRate"))
    proc = _run(firmware_vectors, changed)
    assert proc.returncode != 0
    assert "vector val_reals_fixed_point" in proc.stdout and "request rate_value_missing" in proc.stdout
