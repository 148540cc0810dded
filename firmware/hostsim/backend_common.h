// What both back ends of the emulator's ccs_* C ABI share (the host build,
// firmware/hostsim/hostsim.cpp, and simavr, tools/simavr/cc_simavr_lib.cpp): the PDO sizes
// of a slave kind, and the input slave's EEPROM: an erased 4 KB NvStore in RAM with the
// encoder zero record written into it by the firmware's own ZeroStore, as a calibrated
// crane carries it.
#pragma once
#include <stdint.h>
#include <string.h>

#include "cranecat_pdo.h"
#include "nv_store.h"
#include "zero_store.h"

namespace hostsim {

// rx (master -> slave) size in the low half, tx in the high half; kind 0 = input slave.
inline uint32_t pdoSizes(int kind) {
  if (kind == 0)
    return (uint32_t)sizeof(cc_input_slave_rx_t) | (uint32_t)sizeof(cc_input_slave_tx_t) << 16;
  return (uint32_t)sizeof(cc_output_slave_rx_t) | (uint32_t)sizeof(cc_output_slave_tx_t) << 16;
}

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
