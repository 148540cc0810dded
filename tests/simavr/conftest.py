"""Fixtures for the simavr runs of the real firmware images.

* `harness`: tools/simavr/cc_simavr, built with make into build/simavr/ (C++, with the
  device models of firmware/lib/emu_i2c and emu_esc compiled in).
  Skipped when libsimavr's headers/library or libelf are missing.
* `images`: input_slave / output_slave .elf from `pio run` with the unchanged
  platformio.ini, built by cranecat.emu.firmware_simavr into a private build dir
  (build/simavr/pio, with a stamp of the sources) so that this suite never races the
  firmware suite, which deletes .pio/build/<env> before its own build.
  CC_SIMAVR_ELF_DIR=DIR uses DIR/<env>/program.elf (or firmware.elf) instead.
  Skipped, with the build output, when the images cannot be built.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from cranecat.emu import firmware_simavr
from cranecat.emu.firmware_lib import FirmwareBuildError

from .simavr_run import REPO, Simulator

BUILD = REPO / "build" / "simavr"
ENVS = ("input_slave", "output_slave")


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
    if not shutil.which("avr-gcc"):
        pytest.skip("avr-gcc not installed: the .elf images cannot be built")
    try:
        if firmware_simavr.images_status(list(ENVS)) is not None:
            firmware_simavr.build_images(list(ENVS), echo=lambda _line: None)
    except FirmwareBuildError as exc:
        pytest.skip(f"the firmware images cannot be built: {exc}")
    return {e: firmware_simavr.image_path(e) for e in ENVS}


@pytest.fixture(scope="session")
def sim(harness, images) -> Simulator:
    return Simulator(harness, images, BUILD / "runs")
