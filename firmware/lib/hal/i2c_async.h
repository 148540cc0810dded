// Background I2C transfer lists: the bus moves the bytes of several transactions while
// the CPU does other work. Up to kMaxQueued more lists may be queued while one runs:
// each starts the moment the one before ends, so the bus does not wait for the CPU.
// AVR: AvrTwiAsync runs the lists from the TWI interrupt; host:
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
  static const uint8_t kMaxQueued = 3;
  // Starts the list, or queues it behind the one running; the list and its buffers stay
  // untouched until listsDone() has counted it. False (nothing started) while one list
  // runs and kMaxQueued are queued.
  virtual bool startList(I2cXfer* list, uint8_t n) = 0;
  // True while a list runs or is queued. Never waits; a list that overruns its deadline
  // is ended here (the transfer in flight gets Timeout, the rest and every queued list
  // NotReady: the caller's bus recovery runs before the next list).
  virtual bool busy() = 0;
  // Lists that have run since start-up (wraps), in the order they were started.
  virtual uint8_t listsDone() = 0;
  // Lists worth keeping in flight at once (running + queued): 1 where nothing overlaps.
  virtual uint8_t capacity() const = 0;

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
    ++done_;
    return true;
  }
  bool busy() override { return false; }
  uint8_t listsDone() override { return done_; }
  uint8_t capacity() const override { return 1; }

 private:
  I2cBus& bus_;
  uint8_t done_ = 0;
};

}  // namespace cc
