// cc::I2cAsync on the AVR TWI: a transfer list run from the TWI interrupt, so the bus
// moves a whole sample set (~0.8 ms at 400 kHz) while loop() does other work. It shares
// the TWI with an AvrTwiBus (same pins, clock, begin()): the caller makes no synchronous
// call while busy() is true (InputApp does not). One instance (it owns TWI_vect).
// AVR-only: on the host this header declares nothing (the host uses ImmediateI2cAsync).
//
// - Per transaction: START (or STOP + START after the previous one), SLA+W and the
//   write bytes, repeated START, SLA+R and the read bytes (the last one NACKed), STOP.
// - Address NACK -> AddrNack, data NACK -> DataNack, arbitration lost / bus error ->
//   Other, each for its transaction; the list goes on with the next one.
// - busy() bounds every wait: no TWI interrupt for timeoutUs (SCL held low, a hung
//   slave) ends the list: TWI reset, Timeout for the transaction in flight, NotReady
//   for the rest (the caller's bus recovery runs next).
#pragma once

#if defined(ARDUINO)
#include <Arduino.h>
#include <stdint.h>

#include "i2c_async.h"

namespace cc {

class AvrTwiAsync : public I2cAsync {
 public:
  explicit AvrTwiAsync(uint32_t timeoutUs = 450UL) : timeoutUs_(timeoutUs) {}

  bool startList(I2cXfer* list, uint8_t n) override;
  bool busy() override;

  uint16_t timeouts() const { return timeouts_; }
  void onInterrupt();  // TWI_vect

 private:
  void startXfer(uint8_t twcrExtra);
  void endXfer(I2cStatus s);

  I2cXfer* list_ = 0;
  uint32_t timeoutUs_;
  volatile uint8_t events_ = 0;  // TWI interrupts so far (the ISR does not read the time)
  uint8_t seenEvents_ = 0;
  uint32_t seenUs_ = 0;          // when busy() last saw events_ move
  volatile bool running_ = false;
  uint8_t n_ = 0;
  uint8_t i_ = 0;    // transaction in flight
  uint8_t pos_ = 0;  // byte within its phase
  uint8_t phase_ = 0;
  uint16_t timeouts_ = 0;
};

}  // namespace cc

#endif  // ARDUINO
