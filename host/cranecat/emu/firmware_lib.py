"""The firmware built for the host: one shared library per input-slave tilt-filter build.

Sources: every firmware/lib/*/*.cpp of a library that may run on the host (a library.json
"platforms" list without "native" marks it AVR-only) plus the C ABI in firmware/hostsim/.
The build writes build/hostsim/libcc_hostsim_<filter>.so and a stamp with the digest of
every source and header; loading refuses a missing library or one whose stamp no longer
matches the sources, with the command that rebuilds it.

    tools/env.sh python -m cranecat.emu.firmware_lib          build (skipped when up to date)
    tools/env.sh python -m cranecat.emu.firmware_lib --check  exit 1 when missing or stale
"""
from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from cranecat import REPO_ROOT
from cranecat.errors import DeviceIOError

FIRMWARE = REPO_ROOT / "firmware"
SHIM_DIR = FIRMWARE / "hostsim"
OUT_DIR = REPO_ROOT / "build" / "hostsim"
BUILD_COMMAND = "tools/env.sh python -m cranecat.emu.firmware_lib"
ABI_VERSION = 3
# Input-slave builds: the cranecat complementary filter (default) and the seed's MA-32
# (platformio.ini env input_slave_ma32).
VARIANT_DEFINES = {"complementary": [], "ma32": ["-DCC_TILT_FILTER_MA32"]}
FLAGS = ["-std=gnu++11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra",
         "-DCC_NATIVE=1"]


class FirmwareBuildError(DeviceIOError):
    """The host build of the firmware is missing, stale or failed to compile."""


def _host_libraries() -> list[Path]:
    libs = []
    for folder in sorted(p for p in (FIRMWARE / "lib").iterdir() if p.is_dir()):
        manifest = folder / "library.json"
        if manifest.exists():
            platforms = json.loads(manifest.read_text()).get("platforms", "*")
            if platforms != "*" and "native" not in platforms:
                continue                    # AVR-only (Arduino glue, TWI)
        libs.append(folder)
    return libs


def sources() -> tuple[list[Path], list[Path]]:
    """(.cpp files to compile, include folders)."""
    libs = _host_libraries()
    cpp = [path for lib in libs for path in sorted(lib.glob("*.cpp"))]
    cpp += sorted(SHIM_DIR.glob("*.cpp"))
    return cpp, libs


def digest() -> str:
    """Digest of every file the build reads (sources, headers) and of the flags."""
    h = hashlib.sha256(json.dumps([FLAGS, VARIANT_DEFINES, ABI_VERSION]).encode())
    _, includes = sources()
    for folder in includes + [SHIM_DIR]:
        for path in sorted(folder.glob("*")):
            if path.suffix in (".cpp", ".h") and path.is_file():
                h.update(str(path.relative_to(FIRMWARE)).encode())
                h.update(path.read_bytes())
    return h.hexdigest()


def library_path(variant: str) -> Path:
    return OUT_DIR / f"libcc_hostsim_{variant}.so"


def _stamp_path() -> Path:
    return OUT_DIR / "stamp"


def status() -> str | None:
    """None when every variant is built from the current sources, else what is wrong."""
    missing = [v for v in VARIANT_DEFINES if not library_path(v).exists()]
    if missing or not _stamp_path().exists():
        return "missing"
    if _stamp_path().read_text().strip() != digest():
        return "stale (firmware sources changed since the build)"
    return None


def build(force: bool = False, echo=print) -> bool:
    """Compile every variant; returns False when already up to date."""
    if not force and status() is None:
        return False
    compiler = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        raise FirmwareBuildError("no C++ compiler (g++) found: apt-get install g++")
    cpp, includes = sources()
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    stamp = digest()

    def one(variant: str) -> None:
        target = library_path(variant)
        partial = target.with_suffix(".so.part")
        cmd = [compiler, *FLAGS, *VARIANT_DEFINES[variant], *(f"-I{p}" for p in includes),
               *map(str, cpp), "-o", str(partial)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            partial.unlink(missing_ok=True)
            raise FirmwareBuildError(f"firmware host build ({variant}) failed:\n{done.stderr.strip()}")
        partial.replace(target)            # never a half-written library

    echo(f"building the firmware for the host ({len(cpp)} sources, {', '.join(VARIANT_DEFINES)}) ...")
    _stamp_path().unlink(missing_ok=True)
    with ThreadPoolExecutor(max_workers=len(VARIANT_DEFINES)) as pool:
        list(pool.map(one, VARIANT_DEFINES))
    _stamp_path().write_text(stamp + "\n")
    echo(f"firmware host build ready: {OUT_DIR.relative_to(REPO_ROOT)}/")
    return True


_loaded: dict[str, ctypes.CDLL] = {}


def load(variant: str = "complementary") -> ctypes.CDLL:
    """The firmware library of `variant`; FirmwareBuildError (one line) when missing or stale."""
    if variant in _loaded:
        return _loaded[variant]
    if variant not in VARIANT_DEFINES:
        raise FirmwareBuildError(f"unknown firmware build {variant!r} (one of {', '.join(VARIANT_DEFINES)})")
    problem = status()
    if problem is not None:
        raise FirmwareBuildError(f"firmware host build {problem}: run `{BUILD_COMMAND}`")
    lib = ctypes.CDLL(str(library_path(variant)))
    _declare(lib)
    if lib.ccs_abi_version() != ABI_VERSION:
        raise FirmwareBuildError(f"firmware host build has ABI {lib.ccs_abi_version()}, "
                                 f"expected {ABI_VERSION}: run `{BUILD_COMMAND}`")
    _loaded[variant] = lib
    return lib


_c = ctypes
_p, _u8p, _u16p = _c.c_void_p, _c.POINTER(_c.c_uint8), _c.POINTER(_c.c_uint16)
# The ccs_* functions both back ends have (the simavr one: cranecat.emu.firmware_simavr):
# name -> (argument types, result type).
SHARED_ABI = {
    "ccs_abi_version": ([], _c.c_int),
    "ccs_pdo_sizes": ([_c.c_int], _c.c_uint32),
    "ccs_create": ([_c.c_int], _p),
    "ccs_destroy": ([_p], None),
    "ccs_attach_esc_memory": ([_p, _c.c_void_p, _c.c_uint32], None),
    "ccs_store_zero": ([_p, _c.POINTER(_c.c_int32)], _c.c_int),
    "ccs_begin": ([_p], None),
    "ccs_enable_diag": ([_p], None),
    "ccs_diag_read": ([_p, _u8p, _c.c_uint32], _c.c_uint32),
    "ccs_diag_write": ([_p, _c.c_char_p, _c.c_uint32], _c.c_uint32),
    "ccs_now_ns": ([_p], _c.c_uint64),
    "ccs_run_until_ns": ([_p, _c.c_uint64], _c.c_uint32),
    "ccs_pram_writes": ([_p], _c.c_uint32),
    "ccs_set_inputs": ([_p, _u16p, _c.c_uint16, _c.POINTER(_c.c_float), _c.POINTER(_c.c_float)], None),
    "ccs_set_tof_measurement_us": ([_p, _c.c_uint32], None),
    "ccs_pca_ticks": ([_p, _c.c_uint8, _c.c_uint8, _u16p], _c.c_int),
    "ccs_output_first_channel": ([], _c.c_uint8),
    "ccs_set_fault": ([_p, _c.c_int, _c.c_int, _c.c_int], _c.c_int),
}
# Only the host build: its virtual clock, the ideal master, the app's own constants.
HOST_BUILD_ABI = {
    "ccs_tilt_filter": ([], _c.c_char_p),
    "ccs_stall_until_ns": ([_p, _c.c_uint64], None),
    "ccs_master_set_al": ([_p, _c.c_uint8, _c.c_uint32], None),
    "ccs_master_write_outputs": ([_p, _c.c_char_p, _c.c_uint16], None),
    "ccs_master_read_inputs": ([_p, _u8p, _c.c_uint16], None),
    "ccs_set_set_overhead_us": ([_p, _c.c_uint32], None),
    "ccs_heartbeat_timeout_us": ([], _c.c_uint32),
}


def declare(lib: ctypes.CDLL, table: dict) -> None:
    for name, (args, result) in table.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = result


def _declare(lib: ctypes.CDLL) -> None:
    declare(lib, {**SHARED_ABI, **HOST_BUILD_ABI})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cranecat.emu.firmware_lib",
                                     description="Build the firmware for the host (emulated slaves).")
    parser.add_argument("--check", action="store_true", help="only report; exit 1 when missing or stale")
    parser.add_argument("--force", action="store_true", help="rebuild even when up to date")
    args = parser.parse_args(argv)
    if args.check:
        problem = status()
        print(f"firmware host build {problem or 'up to date'}")
        return 1 if problem else 0
    try:
        if not build(force=args.force):
            print("firmware host build up to date")
    except FirmwareBuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
