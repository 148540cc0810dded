"""`cranecat diag` time limits hold including the baud probe; checksums are upper-case only."""
from __future__ import annotations

import time

import pytest

from cranecat.cli.main import main as cranecat
from cranecat.diag.parser import StreamParser
from cranecat.diag.protocol import checksum, parse_line, LineError
from diag_fake_slave import FakeSlave, PtyPair

WRONG_BAUD = bytes([0xF0, 0x0F, 0xE6, 0x80]) * 16     # what a port at the wrong rate delivers
SLACK_S = 0.6   # open/close of the pty per probed rate, on a loaded host


@pytest.fixture
def garbage_port(tmp_path):
    pair = PtyPair(tmp_path / "ttyWRONG0")
    slave = FakeSlave(pair, "input_slave", script=[WRONG_BAUD], interval=0.01, follow_up=False,
                      repeat_script=True)
    slave.start()
    yield pair
    slave.stop()
    pair.unplug()


@pytest.mark.parametrize("mode", ["--once", "--identify"])
@pytest.mark.parametrize("timeout_s", [1.0, 3.0])
def test_timeout_is_a_hard_limit_including_the_baud_probe(garbage_port, capsys, mode, timeout_s):
    start = time.monotonic()
    code = cranecat(["diag", "--port", garbage_port.path, mode, "--timeout", str(timeout_s)])
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "nothing decodes" in err or "no " in err
    assert elapsed <= timeout_s + SLACK_S, f"took {elapsed:.2f} s for --timeout {timeout_s:g}"


def test_duration_is_a_hard_limit_including_the_baud_probe(garbage_port, capsys):
    start = time.monotonic()
    code = cranecat(["diag", "--port", garbage_port.path, "--duration", "3"])
    elapsed = time.monotonic() - start
    assert code == 0
    assert elapsed <= 3.0 + SLACK_S, f"took {elapsed:.2f} s for --duration 3"


@pytest.mark.parametrize("value", ["0", "-1", "nan"])
def test_timeout_and_duration_must_be_positive(capsys, value):
    assert cranecat(["diag", "--port", "loop://", "--once", "--timeout", value]) == 2
    assert cranecat(["diag", "--port", "loop://", "--duration", value]) == 2
    assert "must be positive" in capsys.readouterr().err


def _framed(body: bytes, digits: str) -> bytes:
    return b"$" + body + b"*" + digits.encode() + b"\r\n"


def test_lower_case_checksum_is_refused():
    body = b"STA,7,1000,dropped=0,rx_bad=0,txq_hw=108,rate=20"   # checksum 3E
    upper = f"{checksum(body):02X}"
    assert upper != upper.lower(), "pick a body whose checksum has a letter"
    assert parse_line(_framed(body, upper)).tag == "STA"
    with pytest.raises(LineError, match="upper-case"):
        parse_line(_framed(body, upper.lower()))
    parser = StreamParser()
    assert parser.feed(_framed(body, upper.lower())) == []
    assert parser.counters.bad_checksum == 1
