"""Operator input from a Linux joystick (/dev/input/jsN, the kernel's joystick API).

The seed's control box had two 2-axis potentiometer joysticks on an EL3255 and four
buttons. A gamepad stands in for it: axes 0..3 = left X, left Y, right X, right Y; buttons
0..3 = left, left-front, right, right-front. Each js_event is 8 bytes: u32 time (ms),
s16 value, u8 type (1 button, 2 axis, 0x80 = initial state), u8 number.
"""
from __future__ import annotations

import os
import struct
from dataclasses import replace

from cranecat.control.joystick import OperatorInput, raw_for

JS_EVENT = struct.Struct("<IhBB")
JS_BUTTON, JS_AXIS, JS_INIT = 0x01, 0x02, 0x80
AXES = ("left_x", "left_y", "right_x", "right_y")
BUTTONS = ("button_left", "button_left_front", "button_right", "button_right_front")
AXIS_FULL_SCALE = 32767.0


class JoystickDevice:
    """Non-blocking reader: poll() drains pending events and returns the current OperatorInput."""

    def __init__(self, path: str, joystick_config, base: OperatorInput):
        try:
            self._fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        except OSError as exc:
            raise OSError(f"cannot open joystick {path}: {exc.strerror}") from None
        self._config = joystick_config
        self._deflection = [0.0] * len(AXES)
        self._buttons = [False] * len(BUTTONS)
        self._base = base

    def _drain(self) -> None:
        while True:
            try:
                data = os.read(self._fd, JS_EVENT.size * 32)
            except BlockingIOError:
                return
            if not data:
                return
            for offset in range(0, len(data) - JS_EVENT.size + 1, JS_EVENT.size):
                _time, value, kind, number = JS_EVENT.unpack_from(data, offset)
                kind &= ~JS_INIT
                if kind == JS_AXIS and number < len(AXES):
                    self._deflection[number] = max(-1.0, min(1.0, value / AXIS_FULL_SCALE))
                elif kind == JS_BUTTON and number < len(BUTTONS):
                    self._buttons[number] = bool(value)

    def poll(self) -> OperatorInput:
        self._drain()
        raw = tuple(raw_for(self._config, axis, u) for axis, u in zip(AXES, self._deflection))
        return replace(self._base, joystick_raw=raw, **dict(zip(BUTTONS, self._buttons)))

    def close(self) -> None:
        os.close(self._fd)
