"""JSON schemas of the recording's channels (MCAP `jsonschema` encoding, one schema per topic).

Foxglove and the `mcap` tools read these from the file; tests validate every message against
them. Field names follow the log CSV (cranecat.sim.log) so the two read the same.
"""
from __future__ import annotations

import json

_NUM = {"type": ["number", "null"]}          # null = NaN / not available
_INT = {"type": "integer"}
_BOOL = {"type": "boolean"}


def _vec(n: int, item=_NUM) -> dict:
    return {"type": "array", "items": item, "minItems": n, "maxItems": n}


def _vec_or_null(n: int) -> dict:
    return {"anyOf": [_vec(n), {"type": "null"}]}


def _object(properties: dict, required=None, extra: bool = False) -> dict:
    return {"type": "object", "properties": properties,
            "required": list(properties) if required is None else list(required),
            "additionalProperties": extra}


_STAMP = {"cycle": _INT, "t": {"type": "number"}}
_HEX = {"type": ["string", "null"], "pattern": "^([0-9a-f]{2})*$"}
_RECORD = {"type": ["object", "null"]}      # a decoded PDO record (fields per esi/slaves.yaml)

TOPICS: dict[str, tuple[str, dict]] = {
    "/pdo/frames": ("cranecat.PdoFrames", _object({
        **_STAMP,
        # Other devices of a full crane segment (esi/segment.yaml) appear beside these two.
        "out": _object({"output_slave": _HEX, "input_slave": _HEX}, extra=True),
        "in": _object({"output_slave": _HEX, "input_slave": _HEX}, extra=True),
        "wkc": {"type": ["integer", "null"]},
        "expected_wkc": {"type": ["integer", "null"]},
        "rtt_us": _NUM,
        "period_us": _NUM,
        "source": {"enum": ["bus", "re-encoded"]},
    })),
    "/pdo/decoded": ("cranecat.PdoRecords", _object({
        **_STAMP,
        "out": _object({"output_slave": _RECORD, "input_slave": _RECORD}, extra=True),
        "in": _object({"output_slave": _RECORD, "input_slave": _RECORD}, extra=True),
    })),
    "/controller/state": ("cranecat.ControllerState", _object({
        **_STAMP,
        "mode": {"enum": ["manual", "idle", "auto"]},
        "sensors_ok": _BOOL, "ik_ok": _BOOL, "heave_active": _BOOL,
        "path_running": _BOOL, "path_finished": _BOOL,
        "q": _vec(4), "q_ref": _vec_or_null(4),
        "pos": _vec(3), "pos_ref": _vec_or_null(3),
        "u": {"anyOf": [{"type": "array", "items": _NUM}, {"type": "null"}]},
        "counts": _vec(6, _INT),
        "tilt_deg": _NUM,
    })),
    "/operator/input": ("cranecat.OperatorInput", _object({
        **_STAMP,
        "manual": _BOOL, "auto": _BOOL, "joystick_raw": _vec(4, _INT),
        "button_left": _BOOL, "button_left_front": _BOOL, "button_right": _BOOL, "button_right_front": _BOOL,
        "path_mode": _BOOL, "start_path": _BOOL, "heave": _BOOL,
        "hmi": _object({"path_mode": {"type": ["boolean", "null"]}, "start_path": {"type": ["boolean", "null"]},
                        "heave": {"type": ["boolean", "null"]}}),
    })),
    "/bus/events": ("cranecat.BusEvent", _object({
        **_STAMP,
        "kind": {"enum": ["loop-start", "loop-stop", "wkc-error", "lost-frame", "late-frame",
                          "slave-silent", "slave-answers", "recovery", "hmi-command", "mode",
                          "sensors-lost", "sensors-ok", "ik"]},
        "slave": {"type": ["string", "null"]},
        "detail": {"type": "string"},
    })),
    "/sim/truth": ("cranecat.SimTruth", _object({
        **_STAMP, "q": _vec(4), "tilt_deg": _NUM,
    })),
}


def schema_bytes(topic: str) -> bytes:
    name, schema = TOPICS[topic]
    return json.dumps({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": name, **schema}).encode()
