"""EtherCAT AL states and AL status codes, as the master reports them."""
from __future__ import annotations

from .alcodes import ACK_FLAG, AL_STATUS_TEXT, ERROR_FLAG, STATE_MASK, AlState

__all__ = ["ACK_FLAG", "ERROR_FLAG", "AlState", "al_status_text", "base_state", "describe_al_status",
           "has_error", "state_name"]


def base_state(raw: int) -> int:
    """The state without the error bit."""
    return raw & STATE_MASK


def has_error(raw: int) -> bool:
    return bool(raw & ERROR_FLAG)


def state_name(raw: int) -> str:
    """'OP', 'SAFEOP+ERROR', or the hex value for an undefined state."""
    try:
        name = AlState(base_state(raw)).name
    except ValueError:
        name = f"0x{base_state(raw):02X}"
    return f"{name}+ERROR" if has_error(raw) else name


def al_status_text(code: int) -> str:
    """Human text of an AL status code (register 0x0134)."""
    try:
        import pysoem

        text = pysoem.al_status_code_to_string(code)
    except (ImportError, TypeError, ValueError, OverflowError):  # pysoem missing or code not 16-bit
        text = AL_STATUS_TEXT.get(code, "unknown AL status code")
    return text


def describe_al_status(code: int) -> str:
    """'0x001B (Sync manager watchdog)'."""
    return f"0x{code:04X} ({al_status_text(code)})"
