"""Decide what `cranecat gen` produces and where; write it atomically or check it.

All outputs are rendered in memory first, so a bad input or a rendering error writes
nothing. Files whose bytes are unchanged are not rewritten (their mtimes stay).
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cranecat import REPO_ROOT
from cranecat.esi import cheader, pylayout
from cranecat.esi.model import Segment

HEADER_NAME = "cranecat_pdo.h"
LAYOUT_NAME = "generated_layout.py"
SEGMENT_LAYOUT_NAME = "generated_segment.py"
# Default places (docs/CONTRACTS.md), relative to the repository root.
DEFAULT_DIRS = {
    "esi": Path("esi/generated"),
    "sii": Path("esi/generated"),
    "header": Path("firmware/lib/pdo"),
    "layout": Path("host/cranecat/pdo"),
}


@dataclass(frozen=True)
class Output:
    kind: str          # esi, sii, header, layout
    path: Path
    data: bytes


def source_name(yaml_path: Path) -> str:
    """Stable name of the input for generated comments: repo-relative when possible."""
    resolved = yaml_path.resolve()
    if resolved.is_relative_to(REPO_ROOT.resolve()):
        return resolved.relative_to(REPO_ROOT.resolve()).as_posix()
    return yaml_path.name


def render_all(segment: Segment, yaml_path: Path) -> list[tuple[str, str, bytes]]:
    """(kind, file name, bytes) for every output, in a stable order."""
    from cranecat.esi import esixml, sii

    src = source_name(yaml_path)
    items: list[tuple[str, str, bytes]] = []
    for name, data in esixml.render_files(segment, src):
        items.append(("esi", name, data))
    for dev in segment.devices:
        items.append(("sii", f"{dev.name}.bin", sii.encode(segment, dev)))
    items.append(("header", HEADER_NAME, cheader.render(segment, src).encode()))
    items.append(("layout", LAYOUT_NAME, pylayout.render(segment, src).encode()))
    return items


def render_bus(bus, bus_path: Path) -> list[tuple[str, str, bytes]]:
    """Outputs of esi/segment.yaml: SII images of the third-party devices, the bus layout."""
    from cranecat.esi import segment_layout, sii

    items: list[tuple[str, str, bytes]] = []
    for tp in bus.third_party:
        items.append(("sii", f"{tp.name}.bin", sii.encode(tp.segment, tp.device)))
    items.append(("layout", SEGMENT_LAYOUT_NAME, segment_layout.render(bus, source_name(bus_path)).encode()))
    return items


def plan(segment: Segment, yaml_path: Path, out_dir: Path | None = None,
         root: Path = REPO_ROOT, bus=None, bus_path: Path | None = None) -> list[Output]:
    outputs = []
    items = render_all(segment, yaml_path)
    if bus is not None:
        items += render_bus(bus, bus_path or Path(bus.source))
    for kind, name, data in items:
        directory = out_dir if out_dir is not None else root / DEFAULT_DIRS[kind]
        outputs.append(Output(kind, directory / name, data))
    return outputs


def is_current(output: Output) -> bool:
    try:
        return output.path.read_bytes() == output.data
    except OSError:
        return False


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
