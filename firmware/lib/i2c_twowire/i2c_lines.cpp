// The recovery sequence, on drive() / high() only: the host test runs it on a line model.
#if defined(ARDUINO)
#include "i2c_lines.h"

namespace cc {
namespace i2c_lines {

namespace {
const uint8_t kHalfBitUs = 5;       // bit-banged at ~100 kHz
const uint8_t kStretchMaxUs = 100;  // a slave may stretch one clock this long

// Release SCL and wait until it is really high: a slave may hold it low (clock
// stretching). False when it is still low after kStretchMaxUs (SCL stuck).
bool releaseScl(uint8_t sclPin) {
  drive(sclPin, false);
  for (uint8_t t = 0; t < kStretchMaxUs && !high(sclPin); t = (uint8_t)(t + 2)) delayMicroseconds(2);
  return high(sclPin);
}
}  // namespace

bool recover(uint8_t sdaPin, uint8_t sclPin) {
  drive(sdaPin, false);
  if (!releaseScl(sclPin)) return false;  // SCL held low: no clock can be generated
  delayMicroseconds(kHalfBitUs);
  for (uint8_t i = 0; i < 9 && !high(sdaPin); ++i) {
    drive(sclPin, true);
    delayMicroseconds(kHalfBitUs);
    if (!releaseScl(sclPin)) return false;
    delayMicroseconds(kHalfBitUs);
  }
  // STOP: SDA low -> high while SCL is high.
  drive(sdaPin, true);
  delayMicroseconds(kHalfBitUs);
  drive(sdaPin, false);
  delayMicroseconds(kHalfBitUs);
  return high(sdaPin) && high(sclPin);
}

}  // namespace i2c_lines
}  // namespace cc
#endif  // ARDUINO
