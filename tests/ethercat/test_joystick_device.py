"""Linux joystick events -> operator input (a FIFO stands in for /dev/input/js0)."""
import os
import struct

from cranecat.control import ControlConfig
from cranecat.control.joystick import OperatorInput, normalise_axis
from cranecat.hid.joystick_device import JoystickDevice

EVENT = struct.Struct("<IhBB")


def test_axes_and_buttons_become_calibrated_raw_counts(tmp_path):
    config = ControlConfig.load(None, "cranecat").joystick
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    device = JoystickDevice(str(fifo), config, OperatorInput(auto=True, heave=True))
    writer = os.open(fifo, os.O_WRONLY)
    try:
        assert device.poll().joystick_raw == tuple(
            int(round(config.calibration[a][1])) for a in ("left_x", "left_y", "right_x", "right_y"))
        os.write(writer, EVENT.pack(0, 32767, 0x02 | 0x80, 1)   # initial state: left Y full
                 + EVENT.pack(1, -16384, 0x02, 2)                # right X half left
                 + EVENT.pack(2, 1, 0x01, 1))                    # left-front button
        op = device.poll()
        assert normalise_axis(op.joystick_raw[1], config.calibration["left_y"], config.deadband) == 1.0
        u_rx = normalise_axis(op.joystick_raw[2], config.calibration["right_x"], config.deadband)
        assert abs(u_rx + 0.5) < 0.001
        assert op.button_left_front and not op.button_left
        assert op.auto and op.heave  # mode switches come from the command line
    finally:
        os.close(writer)
        device.close()
