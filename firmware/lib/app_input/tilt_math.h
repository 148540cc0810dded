// Accelerometer angles in integer arithmetic: atan2 of two raw accelerometer axes in
// degrees without soft-float (the AVR has no FPU: atan2f + sqrtf cost ~0.2 ms per call).
// atan(z) for z in [0, 1] from a table of atan(i / 128), i = 0..128, interpolated
// linearly; other octants by symmetry. Error below 0.002 deg for atan2, below 0.005 deg
// for the pitch of a vector of at least 0.5 g (the rounded square root), less than one
// LSB of the accelerometer at +-2 g (test_tilt checks both against libm).
#pragma once
#include <stdint.h>

#include "cc_progmem.h"

namespace cc {
namespace tilt_math {

// atan(i / 128) in degrees x 1024, i = 0..128 (45 deg = 46080)
static const uint16_t kAtanQ10[129] CC_PROGMEM = {
    0, 458, 917, 1375, 1833, 2291, 2748, 3205, 3662, 4119, 4574, 5030,
    5484, 5938, 6392, 6844, 7296, 7747, 8197, 8646, 9094, 9541, 9986, 10431,
    10875, 11317, 11758, 12197, 12635, 13072, 13507, 13941, 14373, 14804, 15233, 15660,
    16086, 16510, 16932, 17352, 17771, 18187, 18602, 19015, 19426, 19835, 20242, 20647,
    21049, 21450, 21849, 22246, 22640, 23032, 23423, 23811, 24196, 24580, 24962, 25341,
    25718, 26092, 26465, 26835, 27203, 27568, 27931, 28292, 28651, 29007, 29361, 29713,
    30062, 30409, 30754, 31096, 31437, 31774, 32110, 32443, 32774, 33102, 33428, 33752,
    34073, 34393, 34710, 35024, 35337, 35647, 35955, 36260, 36564, 36865, 37164, 37460,
    37755, 38047, 38337, 38625, 38911, 39194, 39476, 39755, 40032, 40307, 40580, 40851,
    41120, 41386, 41651, 41914, 42174, 42433, 42690, 42944, 43197, 43448, 43696, 43943,
    44188, 44431, 44672, 44911, 45149, 45384, 45618, 45850, 46080,
};

const int32_t kDeg90Q10 = 90L * 1024;
const int32_t kDeg180Q10 = 180L * 1024;

// floor(a * 65536 / b) for a <= b, b > 0, a and b below 2^16: shift-subtract, 17 steps
// of 32-bit compare (a library 32-bit division costs ~3x that on the AVR).
inline uint32_t fracQ16(uint32_t a, uint32_t b) {
  uint32_t q = 0;
  for (uint8_t i = 0; i < 17; ++i) {
    q <<= 1;
    if (a >= b) {
      a -= b;
      q |= 1u;
    }
    a <<= 1;
  }
  return q;
}

// atan(a / b) in degrees x 1024 for 0 <= a <= b, b > 0.
inline int32_t atanRatioQ10(uint32_t a, uint32_t b) {
  while (b >= 0x10000ul) {  // both below 2^16 (a <= b)
    a >>= 1;
    b >>= 1;
  }
  const uint32_t z = fracQ16(a, b);  // 0..65536
  const uint16_t i = (uint16_t)(z >> 9);
  const uint16_t frac = (uint16_t)(z & 0x1FFu);
  const int32_t t0 = (int32_t)CC_PGM_WORD(&kAtanQ10[i]);
  if (i >= 128) return t0;
  const int32_t t1 = (int32_t)CC_PGM_WORD(&kAtanQ10[i + 1]);
  return t0 + (((t1 - t0) * (int32_t)frac + 256) >> 9);
}

// atan2(y, x) in degrees x 1024, (-180, 180] deg; 0 for (0, 0).
inline int32_t atan2DegQ10(int32_t y, int32_t x) {
  const uint32_t ay = (uint32_t)(y < 0 ? -y : y);
  const uint32_t ax = (uint32_t)(x < 0 ? -x : x);
  if (ax == 0 && ay == 0) return 0;
  int32_t a = ay <= ax ? atanRatioQ10(ay, ax) : kDeg90Q10 - atanRatioQ10(ax, ay);  // first quadrant
  if (x < 0) a = kDeg180Q10 - a;
  return y < 0 ? -a : a;
}

// Integer square root, rounded to the nearest integer.
inline uint32_t isqrt32(uint32_t v) {
  uint32_t r = 0;
  uint32_t bit = 1ul << 30;
  while (bit > v) bit >>= 2;
  while (bit) {
    if (v >= r + bit) {
      v -= r + bit;
      r = (r >> 1) + bit;
    } else {
      r >>= 1;
    }
    bit >>= 2;
  }
  return v > r ? r + 1u : r;  // v is now the remainder: v - r^2 > r means past r + 1/2
}

// Accelerometer pitch atan2(-ax, sqrt(ay^2 + az^2)) and roll atan2(ay, az), deg x 1024.
inline int32_t pitchDegQ10(int16_t ax, int16_t ay, int16_t az) {
  const uint32_t r2 = (uint32_t)((int32_t)ay * ay) + (uint32_t)((int32_t)az * az);
  return atan2DegQ10(-(int32_t)ax, (int32_t)isqrt32(r2));
}
inline int32_t rollDegQ10(int16_t ay, int16_t az) { return atan2DegQ10(ay, az); }

}  // namespace tilt_math
}  // namespace cc
