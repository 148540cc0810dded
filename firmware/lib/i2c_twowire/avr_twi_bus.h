// cc::I2cBus straight on the AVR TWI registers: polled master, no interrupt, no Wire
// library (both boards). Wire's timeout in arduino-core-avr 1.8.7 applies per phase (a
// write-then-read can wait twice) and its twi_stop() busy-waits inside the ISR; here
// every wait is one bounded poll in the caller's loop iteration.
// AVR-only: on the host this header declares nothing.
//
// - Every wait for TWINT (one START, address or data byte) and for the end of the STOP
//   is bounded by timeoutUs; a timeout resets the TWI block and ends the transaction.
// - Status: address NACK -> AddrNack, data NACK -> DataNack, arbitration lost / bus
//   error -> Other, timeout -> Timeout; > 32 bytes -> TooLong (as Wire's buffer).
// - clearBus(): TWI off, release SDA, clock SCL up to 9 times until SDA is high (each
//   clock waits for a stretching slave, bounded), STOP, re-begin (i2c_lines::recover).
#pragma once

#if defined(ARDUINO)
#include <Arduino.h>
#include <stdint.h>

#include "i2c_bus.h"

namespace cc {

class AvrTwiBus : public I2cBus {
 public:
  AvrTwiBus(uint8_t sdaPin = SDA, uint8_t sclPin = SCL, uint32_t clockHz = 400000UL,
            uint32_t timeoutUs = 1000UL)
      : sda_(sdaPin), scl_(sclPin), clockHz_(clockHz), timeoutUs_(timeoutUs) {}

  void begin();
  I2cStatus write(uint8_t addr, const uint8_t* data, uint8_t len) override;
  I2cStatus read(uint8_t addr, uint8_t* data, uint8_t len) override;
  I2cStatus writeRead(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r,
                      uint8_t rlen) override;
  I2cStatus clearBus() override;

  uint16_t timeouts() const { return timeouts_; }

 private:
  // One transaction: optional write phase (w/wlen, or an empty write when rlen == 0),
  // optional read phase after a (repeated) START, then STOP.
  I2cStatus transfer(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r, uint8_t rlen);
  // Sets TWCR, waits for TWINT; false after a timeout (TWI then reset).
  bool step(uint8_t twcr);

  uint8_t sda_;
  uint8_t scl_;
  uint32_t clockHz_;
  uint32_t timeoutUs_;
  uint16_t timeouts_ = 0;
  bool timedOut_ = false;
};

}  // namespace cc

#endif  // ARDUINO
