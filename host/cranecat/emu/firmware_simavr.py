"""The simavr back end: the real firmware images (.elf) in simavr, behind the same ccs_*
C ABI as the host build (tools/simavr/cc_simavr_lib.cpp -> build/simavr/libcc_simavr.so).

    tools/env.sh python -m cranecat.emu.firmware_simavr           build library + images
    tools/env.sh python -m cranecat.emu.firmware_simavr --check   exit 1 when missing or stale

The library is built with `make -C tools/simavr` (Debian's simavr, libsimavr-dev and
libelf-dev), the images with PlatformIO into build/simavr/pio (the unchanged
platformio.ini, a build dir of their own). A stamp beside the images holds the digest of
every AVR source they are built from. Loading refuses, with one line naming the fix, a
simavr that is not installed, a library missing or older than its sources, and images
missing or built from other sources.
"""
from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from cranecat import REPO_ROOT

from .firmware_lib import SHARED_ABI, FirmwareBuildError, declare

BUILD = REPO_ROOT / "build" / "simavr"
LIBRARY = BUILD / "libcc_simavr.so"
PIO_DIR = BUILD / "pio"
STAMP = PIO_DIR / "stamp.json"
ABI_VERSION = 1
BUILD_COMMAND = "tools/env.sh python -m cranecat.emu.firmware_simavr"
DEBIAN_PACKAGES = "simavr libsimavr-dev libelf-dev"
# Input-slave builds (cranecat.emu.firmware_lib.VARIANT_DEFINES) -> PlatformIO environment.
INPUT_ENVS = {"complementary": "input_slave", "ma32": "input_slave_ma32"}
OUTPUT_ENV = "output_slave"
FIRMWARE = REPO_ROOT / "firmware"


class SimavrMissing(FirmwareBuildError):
    """simavr (library, headers) is not installed."""


def _shown(path: Path) -> str:
    """path as the user types it from the checkout."""
    try:
        return str(path.relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def envs_for(variant: str) -> list[str]:
    if variant not in INPUT_ENVS:
        raise FirmwareBuildError(f"unknown firmware build {variant!r} (one of {', '.join(INPUT_ENVS)})")
    return [INPUT_ENVS[variant], OUTPUT_ENV]


def build_command(variant: str = "complementary") -> str:
    return BUILD_COMMAND + ("" if variant == "complementary" else f" --variant {variant}")


def _avr_sources() -> list[Path]:
    """What the images are built from: platformio.ini, both sketches, every library that
    is not host-only (library.json "platforms" without an AVR one)."""
    roots = [FIRMWARE / "input_slave", FIRMWARE / "output_slave"]
    for folder in sorted(p for p in (FIRMWARE / "lib").iterdir() if p.is_dir()):
        manifest = folder / "library.json"
        if manifest.exists():
            platforms = json.loads(manifest.read_text()).get("platforms", "*")
            if platforms != "*" and "atmelavr" not in platforms:
                continue
        roots.append(folder)
    files = [REPO_ROOT / "platformio.ini"]
    for root in roots:
        files += sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in (".cpp", ".c", ".h", ".json"))
    return files


def sources_digest() -> str:
    h = hashlib.sha256()
    for path in _avr_sources():
        h.update(str(path.relative_to(REPO_ROOT)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def image_path(env: str) -> Path:
    return PIO_DIR / env / "program.elf"


def images_status(envs: list[str]) -> str | None:
    """None when every image of envs is built from the current sources."""
    missing = [env for env in envs if not image_path(env).is_file()]
    if missing:
        return f"{_shown(image_path(missing[0]))} missing"
    try:
        stamp = json.loads(STAMP.read_text())
    except (OSError, ValueError):
        return "built without a stamp (sources unknown)"
    stale = [env for env in envs if stamp.get(env) != sources_digest()]
    if stale:
        return f"{_shown(image_path(stale[0]))} stale (firmware sources changed since the build)"
    return None


def check_simavr() -> None:
    """SimavrMissing naming the Debian packages when libsimavr is not there."""
    if ctypes.util.find_library("simavr") is None:
        raise SimavrMissing(f"simavr is not installed (no libsimavr): apt-get install {DEBIAN_PACKAGES}")
    if not Path("/usr/include/simavr/sim_avr.h").is_file():
        raise SimavrMissing("simavr headers missing (/usr/include/simavr/sim_avr.h): "
                            f"apt-get install {DEBIAN_PACKAGES}")


def _make(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "-s", "-C", str(REPO_ROOT / "tools" / "simavr"), f"OUT={BUILD}", *args],
                          capture_output=True, text=True)


def library_status() -> str | None:
    """None when build/simavr/libcc_simavr.so is built from the current sources."""
    if not LIBRARY.is_file():
        return f"{_shown(LIBRARY)} missing"
    if shutil.which("make") is not None and _make("-q", str(LIBRARY)).returncode != 0:
        return f"{_shown(LIBRARY)} stale (its sources changed since the build)"
    return None


def check(variant: str = "complementary") -> None:
    """Everything `--firmware simavr` needs, or the one-line reason (FirmwareBuildError)."""
    envs = envs_for(variant)
    check_simavr()
    problem = library_status() or images_status(envs)
    if problem is not None:
        raise FirmwareBuildError(f"simavr back end: {problem}: run `{build_command(variant)}`")


def pio_env() -> dict[str, str]:
    """PlatformIO in this checkout (.piocore), building into build/simavr/pio."""
    env = dict(os.environ)
    venv_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join([venv_bin, str(REPO_ROOT / ".venv" / "bin"), env.get("PATH", "")])
    env.setdefault("PLATFORMIO_CORE_DIR", str(REPO_ROOT / ".piocore"))
    env["PLATFORMIO_BUILD_DIR"] = str(PIO_DIR)
    env["PLATFORMIO_DISABLE_UPGRADE_CHECK"] = "1"
    env["PLATFORMIO_NO_ANSI"] = "1"
    env["PLATFORMIO_SETTING_ENABLE_TELEMETRY"] = "No"
    return env


def build_images(envs: list[str], echo=print) -> None:
    """pio run for envs into build/simavr/pio (offline provisioning first, as CI has no
    PlatformIO registry); then the stamp. FirmwareBuildError with pio's output on failure."""
    env = pio_env()
    digest = sources_digest()
    provision = REPO_ROOT / "tools" / "pio-offline" / "provision.sh"
    if provision.is_file() and os.environ.get("CRANECAT_PIO_OFFLINE", "1") != "0":
        done = subprocess.run([str(provision)], cwd=REPO_ROOT, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            raise FirmwareBuildError(f"offline PlatformIO provisioning failed:\n{done.stderr[-1500:]}")
    pio = shutil.which("pio", path=env["PATH"])
    cmd = [pio] if pio else [sys.executable, "-m", "platformio"]
    cmd += ["run"] + [a for e in envs for a in ("-e", e)]
    echo(f"building the firmware images ({', '.join(envs)}) into {_shown(PIO_DIR)}/ ...")
    done = subprocess.run(cmd, cwd=REPO_ROOT, env=env, capture_output=True, text=True)
    if done.returncode != 0 or not all(image_path(e).is_file() for e in envs):
        raise FirmwareBuildError("pio run failed:\n" + (done.stdout + done.stderr)[-2500:])
    try:
        stamp = json.loads(STAMP.read_text())
    except (OSError, ValueError):
        stamp = {}
    stamp.update({e: digest for e in envs})
    partial = STAMP.with_suffix(".part")
    partial.write_text(json.dumps(stamp, indent=1) + "\n")
    partial.replace(STAMP)


def build(variant: str = "complementary", echo=print) -> None:
    """The library (make) and the images of variant, each only when missing or stale."""
    check_simavr()
    if library_status() is not None:
        echo(f"building {_shown(LIBRARY)} ...")
        done = _make()
        if done.returncode != 0:
            raise FirmwareBuildError(f"make -C tools/simavr failed:\n{(done.stdout + done.stderr)[-2500:]}")
    envs = envs_for(variant)
    if images_status(envs) is not None:
        build_images(envs, echo)


_loaded: ctypes.CDLL | None = None


def load(variant: str = "complementary") -> ctypes.CDLL:
    """The simavr back-end library after check(variant)."""
    global _loaded
    check(variant)
    if _loaded is None:
        lib = ctypes.CDLL(str(LIBRARY))
        _declare(lib)
        if lib.ccs_abi_version() != ABI_VERSION:
            raise FirmwareBuildError(f"simavr back end has ABI {lib.ccs_abi_version()}, expected {ABI_VERSION}: "
                                     f"run `{BUILD_COMMAND}`")
        _loaded = lib
    return _loaded


def _declare(lib: ctypes.CDLL) -> None:
    c, p = ctypes, ctypes.c_void_p
    declare(lib, {**SHARED_ABI,
                  "ccs_load_elf": ([p, c.c_char_p, c.c_char_p, c.c_uint32], c.c_int),
                  "ccs_wait_ns": ([p, c.c_uint64], c.c_int),
                  "ccs_error": ([p], c.c_char_p),
                  "ccs_inputs_image": ([p, c.POINTER(c.c_uint8), c.c_uint16], c.c_uint32)})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cranecat.emu.firmware_simavr",
                                     description="Build the simavr back end (library and firmware images).")
    parser.add_argument("--check", action="store_true", help="only report; exit 1 when missing or stale")
    parser.add_argument("--variant", choices=sorted(INPUT_ENVS), default="complementary",
                        help="input-slave build (complementary = cranecat, ma32 = seed comparison)")
    args = parser.parse_args(argv)
    action = check if args.check else build
    try:
        action(args.variant)
    except FirmwareBuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print("simavr back end up to date" if args.check else f"simavr back end ready: {_shown(BUILD)}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
