"""cranecat.hid: operator input devices (the Linux joystick API)."""
