"""A running `cranecat sim|demo --hmi` process for the page tests: its URL and its recording."""
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
URL_LINE = re.compile(r"operator station at (http://\S+)")


class Station:
    def __init__(self, args: list[str], record: Path):
        self.record = record
        self.proc = subprocess.Popen([sys.executable, "-m", "cranecat", *args, "--hmi", "--hmi-port", "0",
                                      "--record", str(record)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.stderr: list[str] = []
        self.stdout: list[str] = []
        self._url = threading.Event()
        self.url = None
        threading.Thread(target=self._read, args=(self.proc.stderr, self.stderr, True), daemon=True).start()
        threading.Thread(target=self._read, args=(self.proc.stdout, self.stdout, False), daemon=True).start()
        if not self._url.wait(60):
            self.proc.kill()
            raise AssertionError("no operator station URL:\n" + "".join(self.stderr + self.stdout))

    def _read(self, stream, lines, look):
        for line in stream:
            lines.append(line)
            m = URL_LINE.search(line) if look else None
            if m:
                self.url = m.group(1)
                self._url.set()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def wait(self, timeout: float = 120) -> int:
        return self.proc.wait(timeout)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture
def station_factory(tmp_path):
    started = []

    def start(args: list[str], name: str = "run.mcap") -> Station:
        s = Station(args + ["--out", str(tmp_path / "out"), "--no-plots"] if args[0] == "sim" else
                    args + ["--out", str(tmp_path / "out")], tmp_path / name)
        started.append(s)
        return s

    yield start
    for s in started:
        s.stop()


def wait_until(predicate, timeout: float, step: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()
