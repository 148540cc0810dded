#pragma once
// The I2C lines as plain open-drain GPIO (TWI block off): what both AVR buses use for
// their pull-ups and for bus recovery.
#if defined(ARDUINO)
#include <Arduino.h>

namespace cc {
namespace i2c_lines {

// Drive `pin` low, or release it to its pull-up (input with the internal pull-up on).
void drive(uint8_t pin, bool low);
bool high(uint8_t pin);

// Bus recovery (UM10204 3.1.16): a slave stuck mid-byte holds SDA low; up to 9 SCL
// pulses let it finish its byte / ACK, then a STOP. Each released clock waits until SCL
// is really high (clock stretching, at most 100 us); SCL still low then = stuck, give
// up at once. The TWI block must be off. True when both lines are high afterwards.
// Bounded: ~0.15 ms on a free bus, ~1 ms with every clock stretched to the limit.
bool recover(uint8_t sdaPin, uint8_t sclPin);

}  // namespace i2c_lines
}  // namespace cc
#endif  // ARDUINO
