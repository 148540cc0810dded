// TCA9548A 1-to-8 I2C switch. The control register is one byte: bit n connects
// downstream channel n. A new value takes effect at the STOP that ends the write.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "i2c_bus.h"

namespace cc {

class Tca9548a {
 public:
  static const uint8_t kDefaultAddress = 0x70;
  static const uint8_t kChannels = 8;

  // After a failed select the switch is left alone for retryUs: it is shared by every
  // sensor behind it, so without this a hung switch would cost one Wire timeout per
  // downstream sensor in the same loop iteration. clock may be null (no back-off).
  explicit Tca9548a(I2cBus& bus, const Clock* clock = 0, uint8_t address = kDefaultAddress,
                    uint32_t retryUs = 3000)
      : bus_(bus), clock_(clock), address_(address), retryUs_(retryUs) {}

  // Connect exactly one channel (0..7). Always writes: a reset or power-cycled switch
  // silently returns to mask 0, so a cached "already selected" would lie. While backing
  // off after a failure, returns that failure's status without bus traffic.
  I2cStatus select(uint8_t channel);
  I2cStatus selectMask(uint8_t mask);
  I2cStatus deselect() { return selectMask(0); }
  // A select moved by a background transfer list: its outcome, as selectMask() notes it.
  void noteSelect(uint8_t mask, I2cStatus s);
  // Not backing off after a failed select (a select now would reach the bus).
  bool canSelect() const {
    return !backingOff_ || !clock_ || timeReached(clock_->micros(), retryAtUs_);
  }
  // Reads the control register; BadData if it differs from what we last wrote.
  I2cStatus verify();
  I2cStatus readMask(uint8_t* mask);

  uint8_t address() const { return address_; }
  // Last mask the switch acknowledged; valid only when maskKnown().
  uint8_t mask() const { return mask_; }
  bool maskKnown() const { return maskKnown_; }
  I2cStatus lastStatus() const { return last_; }
  uint16_t errors() const { return errors_; }

 private:
  I2cStatus note(I2cStatus s);

  I2cBus& bus_;
  const Clock* clock_;
  uint8_t address_;
  uint32_t retryUs_;
  uint32_t retryAtUs_ = 0;
  bool backingOff_ = false;
  uint8_t mask_ = 0;
  bool maskKnown_ = false;
  I2cStatus last_ = I2cStatus::Ok;
  uint16_t errors_ = 0;
};

}  // namespace cc
