#include "tca9548a.h"

namespace cc {

I2cStatus Tca9548a::note(I2cStatus s) {
  last_ = s;
  if (s != I2cStatus::Ok) ++errors_;
  return s;
}

I2cStatus Tca9548a::select(uint8_t channel) {
  if (channel >= kChannels) return I2cStatus::BadData;  // caller bug, not a bus error
  return selectMask((uint8_t)(1u << channel));
}

I2cStatus Tca9548a::selectMask(uint8_t mask) {
  if (backingOff_) {
    if (!timeReached(clock_->micros(), retryAtUs_)) return last_;
    backingOff_ = false;
  }
  I2cStatus s = bus_.write(address_, &mask, 1);
  noteSelect(mask, s);
  return s;
}

void Tca9548a::noteSelect(uint8_t mask, I2cStatus s) {
  backingOff_ = false;
  if (s == I2cStatus::Ok) {
    mask_ = mask;
    maskKnown_ = true;
  } else {
    maskKnown_ = false;  // the switch may or may not have latched it
    if (clock_ && retryUs_) {
      backingOff_ = true;
      retryAtUs_ = clock_->micros() + retryUs_;
    }
  }
  note(s);
}

I2cStatus Tca9548a::readMask(uint8_t* mask) {
  uint8_t v = 0;
  I2cStatus s = bus_.read(address_, &v, 1);
  if (s == I2cStatus::Ok) *mask = v;
  return note(s);
}

I2cStatus Tca9548a::verify() {
  uint8_t v = 0;
  I2cStatus s = bus_.read(address_, &v, 1);
  if (s == I2cStatus::Ok && (!maskKnown_ || v != mask_)) {
    maskKnown_ = false;
    s = I2cStatus::BadData;
  }
  return note(s);
}

}  // namespace cc
