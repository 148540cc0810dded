// The input slave's EEPROM for the host-side back ends (host build, simavr): an erased
// 4 KB NvStore in RAM, and the encoder zero record written into it with the firmware's
// own ZeroStore, as a calibrated crane carries it.
#pragma once
#include <stdint.h>
#include <string.h>

#include "nv_store.h"
#include "zero_store.h"

namespace hostsim {

class RamNv : public cc::NvStore {
 public:
  RamNv() { memset(mem, 0xFF, sizeof mem); }  // erased EEPROM
  void read(uint16_t addr, uint8_t* data, uint16_t len) const override {
    if ((uint32_t)addr + len <= sizeof mem) memcpy(data, mem + addr, len);
  }
  void write(uint16_t addr, const uint8_t* data, uint16_t len) override {
    if ((uint32_t)addr + len <= sizeof mem) memcpy(mem + addr, data, len);
  }
  uint8_t mem[4096];
};

// Runs ZeroStore's non-blocking save to completion on its own time base; false if the
// record did not verify.
inline bool writeZeroRecord(cc::NvStore& nv, const int32_t* offsets) {
  cc::ZeroStore store(nv);
  uint32_t t = 0;
  store.beginSave(offsets, t);
  for (int i = 0; i < 1000; ++i) {
    t += cc::ZeroStore::kByteSpacingUs;
    const cc::ZeroStore::Save s = store.step(t);
    if (s == cc::ZeroStore::Save::Ok) return true;
    if (s == cc::ZeroStore::Save::Failed) return false;
  }
  return false;
}

}  // namespace hostsim
