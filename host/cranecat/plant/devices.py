"""What the crane's sensors physically see, from the plant state (no firmware here).

The firmware (built for the host, cranecat.emu.firmware_lib) reads these through its own
drivers from the emulated devices:
- three AS5600 magnet angles: encoder 1 = -q1, encoder 2 = -q2, encoder 3 = the knuckle
  linkage's joint-I angle for q3 (seed-facts 1, cranecat.kinematics.sensors), each on a
  magnet mounted at a random sub-count offset from mid-scale, so the 12-bit grid is not
  aligned with the zero pose and the angle never wraps in the working range;
- the VL53L0X distance that reads as q4, with a new noise draw per ranging period;
- the MPU9250's gravity vector for the tilt (pitch) plus a little roll noise, and the gyro's
  pitch rate with bias and noise.
"""
from __future__ import annotations

import math

from cranecat.kinematics import knuckle_encoder3, q4_to_tof

from .crane import CranePlant

ENCODER_COUNTS = 4096
MOUNT_COUNT = ENCODER_COUNTS // 2     # magnets sit at mid-scale at the zero pose


class SensorPhysics:
    def __init__(self, plant: CranePlant):
        self.plant = plant
        sensors = plant.params.sensors
        self.sensors = sensors
        self.rng = plant.rng
        self.counts = 1 << sensors.encoder_bits
        self.lsb = 2.0 * math.pi / self.counts
        # Mounting: whole counts (the calibrated zero) plus a sub-count offset.
        self.mount = [(MOUNT_COUNT + self.rng.uniform(0.0, 1.0)) * self.lsb for _ in range(3)]
        self.zero_counts = [MOUNT_COUNT] * 3       # what a zeroing at q = 0 stores
        self._tof_noise_mm = 0.0
        self._next_tof_draw_s = 0.0

    def angles(self) -> list[float]:
        """Magnet angles (rad) relative to the zero pose."""
        q1, q2, q3, _ = self.plant.q
        return [-q1, -q2, knuckle_encoder3(q3)]

    def encoder_raw(self) -> list[int]:
        """AS5600 RAW ANGLE (12 bit) of each encoder."""
        lsb = self.lsb
        return [int(math.floor((m + a) / lsb)) % ENCODER_COUNTS for m, a in zip(self.mount, self.angles())]

    def tof_mm(self, now_s: float) -> float:
        """Distance in front of the VL53L0X; the noise is drawn once per ranging period."""
        if now_s >= self._next_tof_draw_s:
            self._tof_noise_mm = self.rng.gauss(0.0, self.sensors.tof_noise_mm)
            self._next_tof_draw_s = now_s + self.sensors.tof_period_s
        return q4_to_tof(self.plant.q[3]) + self._tof_noise_mm

    def imu(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(accelerometer in g, gyro in deg/s) in the MPU9250's axes: pitch about y."""
        s, gauss = self.sensors, self.rng.gauss
        pitch = math.radians(self.plant.tilt_deg + gauss(0.0, s.accel_noise_deg))
        roll = math.radians(gauss(0.0, s.accel_noise_deg))
        accel = (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))
        rate = self.plant.tilt_rate_dps + s.gyro_bias_dps + gauss(0.0, s.gyro_noise_dps)
        return accel, (0.0, rate, 0.0)
