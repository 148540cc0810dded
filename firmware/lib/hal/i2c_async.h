// Background I2C transfer lists: the bus moves the bytes of several transactions while
// the CPU does other work. AVR: AvrTwiBus runs the list from the TWI interrupt; host:
// ImmediateI2cAsync runs it on any I2cBus inside startList() (the emulated bus advances
// the virtual clock by its bus time, so nothing overlaps there; results are the same).
#pragma once
#include <stdint.h>

#include "i2c_bus.h"

namespace cc {

// One transaction: write wlen bytes (none: read only), then (repeated START) read rlen
// bytes (none: write only), then STOP. status is set when the list has run: NotReady =
// not run, because an earlier transaction of the list left the bus hung (Timeout,
// Other, BusStuck); the list ends there, as the caller's bus recovery must run first.
struct I2cXfer {
  uint8_t addr;
  const uint8_t* w;
  uint8_t wlen;
  uint8_t* r;
  uint8_t rlen;
  I2cStatus status;
};

class I2cAsync {
 public:
  // Starts the list; the list and its buffers must stay untouched until busy() is false.
  // False (nothing started) while a list is still running.
  virtual bool startList(I2cXfer* list, uint8_t n) = 0;
  // True while the list runs. Never waits; a list that overruns its deadline is ended
  // here (the transfer in flight and the rest get Timeout).
  virtual bool busy() = 0;

 protected:
  // Never deleted through the interface (no virtual destructor, see I2cBus).
  ~I2cAsync() = default;
};

// Runs the list at once on a synchronous bus (host tests, the emulated segment).
class ImmediateI2cAsync : public I2cAsync {
 public:
  explicit ImmediateI2cAsync(I2cBus& bus) : bus_(bus) {}
  bool startList(I2cXfer* list, uint8_t n) override {
    bool hung = false;
    for (uint8_t i = 0; i < n; ++i) {
      I2cXfer& x = list[i];
      if (hung) x.status = I2cStatus::NotReady;
      else if (x.rlen == 0) x.status = bus_.write(x.addr, x.w, x.wlen);
      else if (x.wlen == 0) x.status = bus_.read(x.addr, x.r, x.rlen);
      else x.status = bus_.writeRead(x.addr, x.w, x.wlen, x.r, x.rlen);
      hung = x.status == I2cStatus::Timeout || x.status == I2cStatus::Other ||
             x.status == I2cStatus::BusStuck;
    }
    return true;
  }
  bool busy() override { return false; }

 private:
  I2cBus& bus_;
};

}  // namespace cc
