"""Reading a recording back, also one whose writer was killed (no summary, cut-off tail).

The file is read sequentially with the `mcap` package's StreamReader: every complete
chunk before the cut is used, the incomplete tail is reported, not raised.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from cranecat.errors import DeviceIOError, InputError


class RecordingError(InputError):
    """Not a cranecat recording (or not an MCAP file at all)."""


@dataclass
class Recording:
    path: Path
    metadata: dict[str, dict] = field(default_factory=dict)
    schemas: dict[str, dict] = field(default_factory=dict)       # topic -> JSON schema
    messages: dict[str, list[dict]] = field(default_factory=dict)  # topic -> decoded messages
    log_times: dict[str, list[int]] = field(default_factory=dict)
    complete: bool = False          # footer reached: the writer finished the file
    problem: str | None = None      # why reading stopped early (truncated tail, bad chunk)

    def topic(self, name: str) -> list[dict]:
        return self.messages.get(name, [])

    @property
    def end_reason(self) -> str:
        if "end" in self.metadata:
            return self.metadata["end"].get("reason", "?")
        return "no end record (the process was killed or crashed)"


def read_recording(path: Path, topics: set[str] | None = None) -> Recording:
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Metadata, Schema
    from mcap.stream_reader import CRCValidationError, StreamReader

    path = Path(path)
    rec = Recording(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise DeviceIOError(f"cannot read {path}: {exc.strerror}") from None
    schemas: dict[int, dict] = {}
    channels: dict[int, tuple[str, int]] = {}
    with fh:
        reader = StreamReader(fh, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Message):
                    topic, _ = channels.get(record.channel_id, (None, 0))
                    if topic is None or (topics is not None and topic not in topics):
                        continue
                    rec.messages.setdefault(topic, []).append(json.loads(record.data))
                    rec.log_times.setdefault(topic, []).append(record.log_time)
                elif isinstance(record, Schema):
                    schemas[record.id] = json.loads(record.data) if record.encoding == "jsonschema" else {}
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.schema_id)
                    rec.schemas[record.topic] = schemas.get(record.schema_id, {})
                elif isinstance(record, Metadata):
                    rec.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    rec.complete = True
        except McapError as exc:
            if not channels and not rec.metadata:
                raise RecordingError(f"{path} is not an MCAP recording: {exc or type(exc).__name__}") from None
            rec.problem = "file ends inside a record (writer stopped before finishing it)" \
                if type(exc).__name__ == "EndOfFile" else f"{type(exc).__name__}: {exc}"
        except (CRCValidationError, ValueError, json.JSONDecodeError) as exc:
            rec.problem = f"damaged chunk: {exc}"
    if not rec.metadata.get("run"):
        raise RecordingError(f"{path} has no cranecat run metadata")
    return rec
