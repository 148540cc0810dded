"""The one exception base of cranecat and the CLI's exit-code table.

Every error meant for a user derives from `CranecatError`. The CLI prints such an error as a
single line on stderr (`cranecat: error: ...`) and exits with the error's `exit_code`;
anything else that escapes is a bug.

Exit codes (documented in docs/cli.md and applied by every command):

    0  success
    1  I/O or device error (file, serial port, network interface, EEPROM)
    2  usage, input or configuration error (bad argument, YAML, TOML, image)
    3  EtherCAT bus fault (slaves lost, WKC errors over the threshold, no OP)
  130  interrupted (Ctrl-C)
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_IO = 1
EXIT_USAGE = 2
EXIT_INPUT = 2
EXIT_BUS = 3
EXIT_INTERRUPTED = 130


class CranecatError(Exception):
    """Base of every user-facing cranecat error; `exit_code` is the CLI's exit status."""

    exit_code: int = EXIT_INPUT


class InputError(CranecatError):
    """Bad argument, file content or configuration (exit 2)."""

    exit_code = EXIT_INPUT


class DeviceIOError(CranecatError):
    """A file, port, interface or device could not be used (exit 1)."""

    exit_code = EXIT_IO


class BusFault(CranecatError):
    """The EtherCAT segment did not behave (exit 3)."""

    exit_code = EXIT_BUS
