// Shared test rig: the input slave's I2C topology on an emulated bus with a virtual clock,
// plus helpers to time every driver call and to inject / clear each fault class.
#pragma once
#include <gtest/gtest.h>
#include <stdint.h>

#include "as5600.h"
#include "emu_bus.h"
#include "emu_devices.h"
#include "mpu9250.h"
#include "pca9685.h"
#include "recovering_i2c_bus.h"
#include "tca9548a.h"
#include "virtual_clock.h"
#include "vl53l0x.h"

namespace rig {

const uint64_t kMaxCallNs = 2000000;     // no single driver call may exceed 2 ms
const uint64_t kMaxLoopNs = 2000000;     // ... nor a whole sensor loop iteration
const uint32_t kRecoveryUs = 100000;     // back within 100 ms after a fault clears
const uint32_t kCycleUs = 1000;          // the test loop's period (1 kHz sensor cycle)
// Bus timeout on the input slave (AvrTwiBus: one bound per wait, START / byte / STOP):
// a hung transaction costs one such wait, so a hang plus a normal sensor cycle fits 2 ms.
const uint32_t kInputWireTimeoutUs = 450;

// Records the virtual duration of every call made through it.
class CallTimer {
 public:
  explicit CallTimer(const emu::VirtualClock& c) : clock_(c) {}
  template <class F>
  cc::I2cStatus operator()(F f) {
    uint64_t t0 = clock_.nanos();
    cc::I2cStatus s = f();
    uint64_t dt = clock_.nanos() - t0;
    if (dt > max_) max_ = dt;
    ++calls_;
    return s;
  }
  uint64_t maxNs() const { return max_; }
  uint32_t calls() const { return calls_; }
  void reset() { max_ = 0; calls_ = 0; }

 private:
  const emu::VirtualClock& clock_;
  uint64_t max_ = 0;
  uint32_t calls_ = 0;
};

enum class Fault {
  AddrNack,
  DataNack,
  AbsentAtBoot,
  VanishReturn,
  SdaStuckClearable,
  SdaStuckPermanent,
  Timeout,
  Corrupt,
};

inline const char* name(Fault f) {
  switch (f) {
    case Fault::AddrNack: return "AddrNack";
    case Fault::DataNack: return "DataNack";
    case Fault::AbsentAtBoot: return "AbsentAtBoot";
    case Fault::VanishReturn: return "VanishReturn";
    case Fault::SdaStuckClearable: return "SdaStuckClearable";
    case Fault::SdaStuckPermanent: return "SdaStuckPermanent";
    case Fault::Timeout: return "Timeout";
    case Fault::Corrupt: return "Corrupt";
  }
  return "?";
}

static const Fault kAllFaults[] = {
    Fault::AddrNack,          Fault::DataNack,          Fault::AbsentAtBoot,
    Fault::VanishReturn,      Fault::SdaStuckClearable, Fault::SdaStuckPermanent,
    Fault::Timeout,           Fault::Corrupt,
};

// Bus-level faults take every device on the bus down with them.
inline bool busWide(Fault f) { return f == Fault::SdaStuckPermanent; }

// Start a fault on dev (AbsentAtBoot is applied before boot by the caller via inject()).
inline void inject(Fault f, emu::Device& dev, emu::EmuBus&, uint8_t corruptMask = 0xF0,
                   bool corruptReplace = false) {
  const uint32_t forever = emu::Faults::kForever;
  switch (f) {
    case Fault::AddrNack: dev.faults.addrNack = forever; break;
    case Fault::DataNack: dev.faults.dataNack = forever; break;
    case Fault::AbsentAtBoot:
    case Fault::VanishReturn: dev.setPresent(false); break;
    case Fault::SdaStuckClearable:
      dev.faults.sdaStuckNext = true;
      dev.faults.sdaReleaseClocks = 5;
      break;
    case Fault::SdaStuckPermanent:
      dev.faults.sdaStuckNext = true;
      dev.faults.sdaReleaseClocks = 0;
      break;
    case Fault::Timeout: dev.faults.timeouts = forever; break;
    case Fault::Corrupt:
      dev.faults.corruptReads = forever;
      dev.faults.corruptMask = corruptMask;
      dev.faults.corruptReplace = corruptReplace;
      break;
  }
}

inline void clear(Fault f, emu::Device& dev, emu::EmuBus& bus) {
  dev.faults.clear();
  if (f == Fault::AbsentAtBoot || f == Fault::VanishReturn) dev.setPresent(true);
  if (f == Fault::SdaStuckPermanent) bus.unstickSda();  // the wiring was fixed
}

// The input slave's bus: TCA9548A 0x70 with AS5600 on channels 1..3 upstream-of-nothing,
// MPU9250 0x68 and VL53L0X 0x29 on the upstream bus (as the seed wired them).
struct InputBus {
  emu::VirtualClock clock;
  emu::EmuBus raw;
  cc::RecoveringI2cBus bus;
  emu::EmuTca9548a mux;
  emu::EmuAs5600 enc[3];
  emu::EmuMpu9250 imu;
  emu::EmuVl53l0x tof;
  cc::Tca9548a muxDrv;
  cc::As5600 e0, e1, e2;
  cc::Mpu9250 imuDrv;
  cc::Vl53l0x tofDrv;
  CallTimer timer;
  uint64_t maxCycleNs = 0;  // longest loop iteration seen (all five driver calls)

  static cc::As5600::Config encCfg(uint8_t phase) {
    cc::As5600::Config c = cc::As5600::defaultConfig();
    c.statusPhase = phase;
    return c;
  }

  InputBus()
      : clock(1000),
        raw(clock, 400000u, kInputWireTimeoutUs),
        bus(raw, clock),
        muxDrv(bus, &clock),
        e0(bus, clock, &muxDrv, 1, encCfg(0)),
        e1(bus, clock, &muxDrv, 2, encCfg(3)),
        e2(bus, clock, &muxDrv, 3, encCfg(6)),
        imuDrv(bus, clock),
        tofDrv(bus, clock),
        timer(clock) {
    raw.attach(mux);
    for (uint8_t i = 0; i < 3; ++i) raw.attach(enc[i], mux, (uint8_t)(i + 1));
    raw.attach(imu);
    raw.attach(tof);
    enc[0].setRaw(100);
    enc[1].setRaw(2000);
    enc[2].setRaw(4000);
  }
  cc::As5600& encDrv(int i) { return i == 0 ? e0 : (i == 1 ? e1 : e2); }

  void begin() {
    imuDrv.begin();
    tofDrv.begin();
  }
  // One 1 ms sensor cycle, every call timed; the rest of the period is idle.
  uint64_t cycle() {
    uint64_t t0 = clock.nanos();
    timer([&] { return e0.update(); });
    timer([&] { return e1.update(); });
    timer([&] { return e2.update(); });
    timer([&] { return imuDrv.update(); });
    timer([&] { return tofDrv.poll(); });
    uint64_t used = clock.nanos() - t0;
    if (used > maxCycleNs) maxCycleNs = used;
    if (used < (uint64_t)kCycleUs * 1000u) {
      clock.advanceNs((uint64_t)kCycleUs * 1000u - used);
      raw.tickDevices();
    }
    return used;
  }
  void run(uint32_t ms) {
    for (uint32_t i = 0; i < ms; ++i) cycle();
  }
};

}  // namespace rig
