"""What the segment should look like (esi/slaves.yaml for the bench, esi/segment.yaml for the
crane) and how the found one compares."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .errors import SegmentMismatchError

#: Device keys of esi/slaves.yaml (docs/CONTRACTS.md); bus order comes from device_info.
DEVICE_KEYS = ("output_slave", "input_slave")


@dataclass(frozen=True)
class ExpectedSlave:
    """One device of the YAML. Sizes are the master's view: inputs = TxPDO, outputs = RxPDO."""

    key: str
    name: str
    vendor_id: int
    product_code: int
    revision: int
    input_bytes: int
    output_bytes: int
    position: int  # 0-based bus position

    @property
    def soem_index(self) -> int:
        """SOEM numbers slaves from 1 (slave 0 is the whole group)."""
        return self.position + 1


@dataclass(frozen=True)
class FoundSlave:
    """One slave as config_init / config_map saw it."""

    position: int  # 0-based
    name: str
    vendor_id: int
    product_code: int
    revision: int
    state: int = 0
    al_status: int = 0
    input_bytes: int | None = None  # None until config_map ran
    output_bytes: int | None = None

    @property
    def soem_index(self) -> int:
        return self.position + 1


SEGMENTS = ("crane", "bench")


def expected_segment(segment: str = "bench") -> list[ExpectedSlave]:
    """The slaves in bus order. "bench": our two devices of esi/slaves.yaml; "crane": every
    position of esi/segment.yaml (Beckhoff control box first)."""
    if segment == "crane":
        from cranecat.pdo import generated_segment as layout

        slaves = []
        for key in layout.POSITIONS:
            dev: dict[str, Any] = layout.DEVICES[key]
            pdos: dict[str, Any] = dev["pdos"]
            slaves.append(ExpectedSlave(
                key=key, name=dev["name"], vendor_id=int(dev["vendor_id"]), product_code=int(dev["product_code"]),
                revision=int(dev["revision"]), input_bytes=int(pdos["tx"]["size"]) if "tx" in pdos else 0,
                output_bytes=int(pdos["rx"]["size"]) if "rx" in pdos else 0, position=int(dev["position"])))
        return slaves
    if segment != "bench":
        raise ValueError(f"unknown segment {segment!r} ({', '.join(SEGMENTS)})")
    from cranecat.pdo import device_info

    slaves = []
    for key in DEVICE_KEYS:
        info = device_info(key)
        slaves.append(
            ExpectedSlave(
                key=key,
                name=info["name"],
                vendor_id=int(info["vendor_id"]),
                product_code=int(info["product_code"]),
                revision=int(info["revision"]),
                input_bytes=int(info["tx_size"]),
                output_bytes=int(info["rx_size"]),
                position=int(info["position"]),
            )
        )
    return sorted(slaves, key=lambda s: s.position)


def _label(expected: ExpectedSlave) -> str:
    return f"slave {expected.soem_index} ({expected.name})"


def _identity(slave) -> str:
    return (f"{slave.name or '(no name)'} vendor 0x{slave.vendor_id:08X} product 0x{slave.product_code:08X}"
            f" revision 0x{slave.revision:08X}")


def _same_device(exp, got) -> bool:
    return exp.vendor_id == got.vendor_id and exp.product_code == got.product_code


def identity_problems(expected: Sequence[ExpectedSlave], found: Sequence[FoundSlave]) -> list[str]:
    """One line per difference, naming the position, the expected and the found identity: a
    count line when the numbers differ, then per expected position: the device is missing,
    sits at another position, or differs in vendor / product / revision / name; last, found
    slaves beyond the expected ones."""
    problems = []
    if len(found) != len(expected):
        names = ", ".join(f"{s.soem_index}:{s.name or '?'}" for s in found) or "none"
        problems.append(
            f"slave count: expected {len(expected)} ({', '.join(e.name for e in expected)}), "
            f"found {len(found)} ({names})"
        )
    expected_at = {e.position: e for e in expected}
    for exp in expected:
        label = _label(exp)
        got = found[exp.position] if exp.position < len(found) else None
        if got is not None and _same_device(exp, got):
            if got.revision != exp.revision:
                problems.append(f"{label}: revision expected 0x{exp.revision:08X}, found 0x{got.revision:08X}")
            if got.name != exp.name:
                problems.append(f"{label}: name expected {exp.name!r}, found {got.name!r}")
            continue
        elsewhere = next((f for f in found if _same_device(exp, f)), None)
        if elsewhere is not None:
            problems.append(f"{label}: expected {exp.key} here ({_identity(exp)}), found it at slave "
                            f"{elsewhere.soem_index}")
        elif got is None or any(_same_device(e, got) for e in expected):
            there = f"; slave {exp.soem_index} is {got.name or '?'}" if got is not None else ""
            problems.append(f"{label}: {exp.key} not on the bus (expected {_identity(exp)}){there}")
        else:                           # an unknown device in its place: what differs
            if got.vendor_id != exp.vendor_id:
                problems.append(f"{label}: vendor id expected 0x{exp.vendor_id:08X}, found 0x{got.vendor_id:08X}")
            if got.product_code != exp.product_code:
                problems.append(
                    f"{label}: product code expected 0x{exp.product_code:08X}, found 0x{got.product_code:08X}"
                    f" (name in SII: {got.name!r})"
                )
            if got.revision != exp.revision:
                problems.append(f"{label}: revision expected 0x{exp.revision:08X}, found 0x{got.revision:08X}")
    for got in found[len(expected):]:
        if not any(_same_device(e, got) for e in expected) and got.position not in expected_at:
            problems.append(f"slave {got.soem_index}: {_identity(got)} is not part of the segment")
    return problems


def size_problems(expected: Sequence[ExpectedSlave], found: Sequence[FoundSlave]) -> list[str]:
    """Mapped input / output size differences (after config_map)."""
    problems = []
    for exp, got in zip(expected, found):
        label = _label(exp)
        if got.input_bytes is not None and got.input_bytes != exp.input_bytes:
            problems.append(
                f"{label}: mapped inputs (TxPDO) expected {exp.input_bytes} bytes, found {got.input_bytes}"
            )
        if got.output_bytes is not None and got.output_bytes != exp.output_bytes:
            problems.append(
                f"{label}: mapped outputs (RxPDO) expected {exp.output_bytes} bytes, found {got.output_bytes}"
            )
    return problems


def source_of(expected: Sequence[ExpectedSlave]) -> str:
    """Which file describes this expected segment."""
    return "esi/slaves.yaml" if all(e.key in DEVICE_KEYS for e in expected) else "esi/segment.yaml"


def bench_hint(expected: Sequence[ExpectedSlave], found: Sequence[FoundSlave]) -> str:
    """What to do when the crane's control box is absent but our two slaves answer."""
    box = [e for e in expected if e.key not in DEVICE_KEYS]
    ours = [(e.vendor_id, e.product_code) for e in expected if e.key in DEVICE_KEYS]
    on_bus = [(f.vendor_id, f.product_code) for f in found]
    if box and on_bus == ours:
        return ("the bus is the two-slave bench without the control box "
                f"({', '.join(e.name for e in box)}): use --segment bench to run without it")
    return ""


def check_identities(expected: Sequence[ExpectedSlave], found: Sequence[FoundSlave]) -> None:
    problems = identity_problems(expected, found)
    if problems:
        raise SegmentMismatchError(problems, source_of(expected), bench_hint(expected, found))


def check_sizes(expected: Sequence[ExpectedSlave], found: Sequence[FoundSlave]) -> None:
    problems = size_problems(expected, found)
    if problems:
        raise SegmentMismatchError(problems, source_of(expected))
