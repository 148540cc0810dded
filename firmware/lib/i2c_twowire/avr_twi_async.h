// cc::I2cAsync on the AVR TWI: transfer lists run from the TWI interrupt, so the bus
// moves a whole sample set (~0.85 ms at 400 kHz) while loop() does other work. A list
// queued while one runs starts from the interrupt the moment the first ends (STOP +
// START in one TWCR write), so the bus runs back to back while the CPU catches up.
// It shares the TWI with an AvrTwiBus (same pins, clock, begin()): the caller makes no
// synchronous call while busy() is true (InputApp does not). One instance (it owns
// TWI_vect). AVR-only: on the host this header declares nothing (ImmediateI2cAsync).
//
// - Per transaction: START (or STOP + START after the previous one), SLA+W and the
//   write bytes, repeated START, SLA+R and the read bytes (the last one NACKed), STOP.
// - Address NACK -> AddrNack, data NACK -> DataNack, arbitration lost / bus error ->
//   Other, each for its transaction; the list goes on with the next one.
// - busy() bounds every wait: no TWI interrupt for timeoutUs (SCL held low, a hung
//   slave) ends the lists: TWI reset, Timeout for the transaction in flight, NotReady
//   for the rest and for the queued list (the caller's bus recovery runs next).
// - The interrupt handler is one function with the state in plain globals (no virtual
//   call, no call at all): it is entered ~40 times per sample set, and until it writes
//   TWCR the bus waits (SCL held low), so its latency is bus time.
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
  uint8_t listsDone() override;
  uint8_t capacity() const override { return 1 + kMaxQueued; }

  uint16_t timeouts() const { return timeouts_; }

 private:
  struct Progress {
    I2cXfer* x;
    uint8_t rleft, wleft, sla;
  };
  uint32_t timeoutUs_;
  Progress seen_ = {0, 0, 0, 0};
  uint32_t seenUs_ = 0;  // when busy() last saw the transfer move
  uint16_t timeouts_ = 0;
};

}  // namespace cc

#endif  // ARDUINO
