"""Fixtures for the simavr runs of the real firmware images.

* `harness`: tools/simavr/cc_simavr, built with make into build/simavr/ (C++, with the
  device models of firmware/lib/emu_i2c and emu_esc compiled in).
  Skipped when libsimavr's headers/library or libelf are missing.
* `images`: input_slave / output_slave .elf from `pio run` with the unchanged
  platformio.ini, built into a private build dir (build/simavr/pio) so that this suite
  never races the firmware suite, which deletes .pio/build/<env> before its own build.
  CC_SIMAVR_ELF_DIR=DIR uses DIR/<env>/program.elf (or firmware.elf) instead.
  Skipped, with the build output, when the images cannot be built.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .simavr_run import REPO, Simulator

BUILD = REPO / "build" / "simavr"
ENVS = ("input_slave", "output_slave")


def _pio_env(build_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    venv_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join([venv_bin, str(REPO / ".venv" / "bin"), env.get("PATH", "")])
    env.setdefault("PLATFORMIO_CORE_DIR", str(REPO / ".piocore"))
    env["PLATFORMIO_BUILD_DIR"] = str(build_dir)
    env["PLATFORMIO_DISABLE_UPGRADE_CHECK"] = "1"
    env["PLATFORMIO_NO_ANSI"] = "1"
    env["PLATFORMIO_SETTING_ENABLE_TELEMETRY"] = "No"
    return env


@pytest.fixture(scope="session")
def harness() -> Path:
    header = Path("/usr/include/simavr/sim_avr.h")
    if not header.is_file():
        pytest.skip("simavr headers missing (/usr/include/simavr/sim_avr.h): "
                    "apt-get install libsimavr-dev libelf-dev")
    if not Path("/usr/include/libelf.h").is_file() and not Path("/usr/include/gelf.h").is_file():
        pytest.skip("libelf headers missing: apt-get install libelf-dev")
    exe = BUILD / "cc_simavr"
    if not shutil.which("make") or not shutil.which(os.environ.get("CXX", "c++")):
        pytest.skip("make / a C++ compiler missing: the simavr harness cannot be built")
    cmd = ["make", "-s", "-C", str(REPO / "tools" / "simavr"), f"OUT={BUILD}"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if res.returncode != 0 or not exe.is_file():
        out = res.stdout + res.stderr
        if "cannot find -lsimavr" in out or "cannot find -lelf" in out:
            pytest.skip(f"libsimavr/libelf not installed: {out[-500:]}")
        pytest.fail(f"building the simavr harness failed:\n{out[-3000:]}")
    return exe


@pytest.fixture(scope="session")
def images() -> dict[str, Path]:
    given = os.environ.get("CC_SIMAVR_ELF_DIR")
    if given:
        found = {}
        for env in ENVS:
            for name in ("program.elf", "firmware.elf"):
                if (Path(given) / env / name).is_file():
                    found[env] = Path(given) / env / name
                    break
            else:
                pytest.skip(f"CC_SIMAVR_ELF_DIR={given} has no {env}/program.elf")
        return found
    build_dir = BUILD / "pio"
    env = _pio_env(build_dir)
    if not shutil.which("avr-gcc"):
        pytest.skip("avr-gcc not installed: the .elf images cannot be built")
    provision = REPO / "tools" / "pio-offline" / "provision.sh"
    if provision.is_file() and os.environ.get("CRANECAT_PIO_OFFLINE", "1") != "0":
        res = subprocess.run([str(provision)], cwd=REPO, env=env, capture_output=True, text=True,
                             timeout=300)
        if res.returncode != 0:
            pytest.skip(f"offline PlatformIO provisioning failed, no images:\n{res.stderr[-1500:]}")
    pio = shutil.which("pio", path=env["PATH"])
    cmd = [pio] if pio else [sys.executable, "-m", "platformio"]
    cmd += ["run"] + [a for e in ENVS for a in ("-e", e)]
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    elves = {e: build_dir / e / "program.elf" for e in ENVS}
    if res.returncode != 0 or not all(p.is_file() for p in elves.values()):
        pytest.skip("the firmware images cannot be built (pio run failed):\n"
                    + (res.stdout + res.stderr)[-2500:])
    return elves


@pytest.fixture(scope="session")
def sim(harness, images) -> Simulator:
    return Simulator(harness, images, BUILD / "runs")
