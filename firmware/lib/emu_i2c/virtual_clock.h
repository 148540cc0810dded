// Host-only virtual time for native tests. Nothing advances it but the code under test
// (the emulated bus adds the modelled duration of every transaction) and the test itself.
#pragma once
#include <stdint.h>

#include "clock.h"

namespace emu {

class VirtualClock : public cc::Clock {
 public:
  explicit VirtualClock(uint32_t startUs = 0) : ns_((uint64_t)startUs * 1000u) {}
  uint32_t micros() const override { return (uint32_t)(ns_ / 1000u); }  // wraps like AVR
  uint64_t nanos() const { return ns_; }
  void advanceNs(uint64_t ns) { ns_ += ns; }
  void advanceUs(uint32_t us) { ns_ += (uint64_t)us * 1000u; }
  // Follow an outside time base (the simavr harness: the AVR's cycle counter).
  void setNs(uint64_t ns) { ns_ = ns; }

 private:
  uint64_t ns_;
};

}  // namespace emu
