"""Errors raised by the EtherCAT transport. Every message names the slave and the values."""
from __future__ import annotations

from cranecat.errors import BusFault, EXIT_IO
from collections.abc import Sequence


class EtherCatError(BusFault):
    """Base class of every transport error."""


class InterfaceError(EtherCatError):
    """The network interface cannot be opened (missing, or no raw-socket permission)."""

    exit_code = EXIT_IO


class NoSlavesError(EtherCatError):
    """config_init found no slave on the interface."""


class SegmentMismatchError(EtherCatError):
    """The slaves found differ from the expected segment (count, identity or mapped sizes).

    `problems` holds one line per difference, each naming the slave, expected and found.
    """

    def __init__(self, problems: Sequence[str], source: str = "esi/slaves.yaml", hint: str = ""):
        self.problems = list(problems)
        text = f"segment does not match {source}:\n  " + "\n  ".join(self.problems)
        super().__init__(text + (f"\n{hint}" if hint else ""))


class StateError(EtherCatError):
    """A slave did not reach a requested AL state; the message carries its AL status code."""

    def __init__(self, message: str, slave_position: int | None = None, al_status: int | None = None):
        super().__init__(message)
        self.slave_position = slave_position
        self.al_status = al_status


class NotConfiguredError(EtherCatError):
    """An operation needs a configured (mapped) segment first."""


class EepromError(EtherCatError):
    """An SII EEPROM access failed or the image is unsuitable."""

    exit_code = EXIT_IO
