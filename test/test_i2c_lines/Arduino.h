// Host stand-in for the few Arduino core definitions i2c_lines::recover uses, with an
// open-drain two-wire line model: a slave can hold SDA low until it has seen N SCL clocks,
// stretch every clock (hold SCL low for a while after the master releases it), or hold
// SCL low for good.
#pragma once
#include <stdint.h>

static const uint8_t SDA = 20;
static const uint8_t SCL = 21;

namespace fake {
struct Lines {
  // Pin state as driven by the MCU.
  bool sdaDrivenLow = false, sclDrivenLow = false;
  // The stuck slave: holds SDA low until it has seen releaseAfter rising SCL edges
  // (0 = never), and may hold SCL low (permanently, or stretchUs after every release).
  bool slaveHoldsSda = false;
  uint8_t releaseAfter = 0;
  bool slaveHoldsScl = false;
  uint32_t stretchUs = 0;
  uint32_t stretchLeftUs = 0;
  uint32_t sclRisingEdges = 0;
  uint32_t stops = 0;  // SDA rising while SCL high
  uint32_t delayUs = 0;
  bool sclWasHigh = true;
  bool sda() const { return !(sdaDrivenLow || slaveHoldsSda); }
  bool scl() const { return !(sclDrivenLow || slaveHoldsScl || stretchLeftUs > 0); }
};
extern Lines lines;
}  // namespace fake

void delayMicroseconds(unsigned int us);
