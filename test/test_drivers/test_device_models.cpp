// Datasheet behaviour of the device models that the simavr harness relies on as much as
// the native tests: PCA9685 register rules and change log, VL53L0X ranging every programmed
// timing budget, the byte-level bus access (mux visibility, faults), the LAN9252 PDI's
// record of the last process RAM write.
#include <vector>

#include "emu_esc.h"
#include "rig.h"

namespace {

struct Change {
  char kind;
  uint8_t ch;
  uint16_t a, b;
};

struct Log : emu::EmuPca9685::ChangeLog {
  void pcaChanged(uint64_t, char kind, uint8_t ch, uint16_t a, uint16_t b) override {
    changes.push_back(Change{kind, ch, a, b});
  }
  std::vector<Change> changes;
};

struct PcaBench {
  emu::VirtualClock clock{0};
  emu::EmuBus bus{clock};
  emu::EmuPca9685 pca;
  PcaBench() { bus.attach(pca); }
  void write(std::vector<uint8_t> bytes) {
    ASSERT_EQ(cc::I2cStatus::Ok, bus.write(0x40, bytes.data(), (uint8_t)bytes.size()));
  }
  uint8_t read(uint8_t reg) {
    uint8_t v = 0;
    EXPECT_EQ(cc::I2cStatus::Ok, bus.writeRead(0x40, &reg, 1, &v, 1));
    return v;
  }
};

TEST(DeviceModels, Pca9685RestartIsSetBySleepWhileRunningAndClearedByWritingOne) {
  PcaBench t;
  t.write({0x00, 0x21});                 // wake, AI
  t.bus.idle(600);                       // oscillator up (500 us)
  EXPECT_EQ(0x00, t.read(0x00) & 0x80);
  t.write({0x00, 0x31});                 // back to SLEEP while the PWM ran: RESTART set
  EXPECT_EQ(0x80, t.read(0x00) & 0x80);
  t.write({0x00, 0x21});                 // wake ...
  t.write({0x00, 0xA1});                 // ... and restart at once: before the 500 us
  EXPECT_EQ(0x00, t.read(0x00) & 0x80);
  EXPECT_EQ(1u, t.pca.earlyRestarts());
}

TEST(DeviceModels, Pca9685AllLedWritesEveryChannelAndReadsZero) {
  PcaBench t;
  t.write({0x00, 0x21});
  t.write({0xFA, 0x00, 0x00, 0x34, 0x01});   // ALL_LED ON = 0, OFF = 0x134
  for (uint8_t ch = 0; ch < 16; ++ch) EXPECT_EQ(0x134, t.pca.offCount(ch)) << (int)ch;
  EXPECT_EQ(0x00, t.read(0xFC));
  EXPECT_EQ(1u, t.pca.regWrites(0xFC));
}

TEST(DeviceModels, Pca9685AutoIncrementWrapsFromLed15ToMode1) {
  PcaBench t;
  t.write({0x00, 0x21});
  t.write({0x45, 0x00, 0x21});               // LED15_OFF_H, then the pointer wraps to MODE1
  EXPECT_EQ(0x21, t.pca.mode1());
  EXPECT_EQ(2u, t.pca.regWrites(0x00));       // the wake write and the wrapped one
  t.write({0x50, 0x77});                      // reserved: ignored
  EXPECT_EQ(0x00, t.read(0x50));
}

TEST(DeviceModels, Pca9685ChangeLogAtStopAndReset) {
  PcaBench t;
  Log log;
  t.pca.setChangeLog(&log);
  t.write({0xFE, 131});                      // PRE_SCALE in SLEEP
  t.write({0x00, 0x21});
  t.write({0x0A, 0x00, 0x00, 0x5E, 0x01});   // LED1 ON 0, OFF 350
  ASSERT_EQ(3u, log.changes.size());
  EXPECT_EQ('P', log.changes[0].kind);
  EXPECT_EQ(131, log.changes[0].a);
  EXPECT_EQ('M', log.changes[1].kind);
  EXPECT_EQ(0x21, log.changes[1].a);
  EXPECT_EQ('L', log.changes[2].kind);
  EXPECT_EQ(1, log.changes[2].ch);
  EXPECT_EQ(350, log.changes[2].b);
  log.changes.clear();
  t.pca.simulateReset();                     // 'R', then what the power-on values changed
  ASSERT_GE(log.changes.size(), 4u);
  EXPECT_EQ('R', log.changes[0].kind);
  EXPECT_EQ(1u, t.pca.resets());
  bool ch1Off = false, mode1 = false;
  for (const Change& c : log.changes) {
    ch1Off = ch1Off || (c.kind == 'L' && c.ch == 1 && c.b == 0x1000);
    mode1 = mode1 || (c.kind == 'M' && c.a == 0x11);
  }
  EXPECT_TRUE(ch1Off);
  EXPECT_TRUE(mode1);
}

TEST(DeviceModels, Vl53l0xRangesEveryProgrammedTimingBudget) {
  emu::VirtualClock clock{0};
  emu::EmuBus bus{clock};
  emu::EmuVl53l0x tof;
  bus.attach(tof);
  tof.setMeasurementUs(0);                   // follow the registers
  EXPECT_EQ(30000u, tof.budgetUs());         // nothing programmed yet
  // ST's defaults after init: sequence 0xE8 (final, pre-range, DSS), pre-range VCSEL 14
  // PCLKs (0x50 = 6), final 10 PCLKs (0x70 = 4), MSRC 0x46 = 0x2C, pre-range timeout 0x0096
  // (150 << 0 + 1 = 151 MCLKs), final timeout 0x01FE (0xFE << 1 + 1 = 509 MCLKs).
  const std::vector<std::vector<uint8_t>> regs = {
      {0x01, 0xE8}, {0x50, 0x06}, {0x70, 0x04}, {0x46, 0x2C}, {0x51, 0x00, 0x96},
      {0x71, 0x01, 0xFE}};
  for (const auto& r : regs) ASSERT_EQ(cc::I2cStatus::Ok, bus.write(0x29, r.data(), (uint8_t)r.size()));
  // Macro periods 53.384 us (14 PCLKs) and 38.131 us (10 PCLKs): MSRC 45 MCLKs = 2402 us,
  // pre-range 151 = 8061 us, final 509 - 151 = 358 MCLKs = 13651 us; with the overheads
  // of SetMeasurementTimingBudget 1320 + 960 + 2 * (2402 + 690) + 8061 + 660 + 13651 + 550
  // = 31386 us.
  const uint32_t budget = tof.budgetUs();
  EXPECT_EQ(31386u, budget);
  const uint8_t start[] = {0x00, 0x02};      // back-to-back ranging
  ASSERT_EQ(cc::I2cStatus::Ok, bus.write(0x29, start, 2));
  const uint32_t before = tof.measurements();
  for (uint32_t us = 0; us < 10 * budget + budget / 2; us += 1000) bus.idle(1000);
  EXPECT_EQ(10u, tof.measurements() - before);
  EXPECT_EQ(2u, tof.mode());
  EXPECT_EQ(1u, tof.starts());
}

TEST(DeviceModels, ByteLevelAccessSeesTheMuxTopologyAndFaults) {
  emu::VirtualClock clock{0};
  emu::EmuBus bus{clock};
  emu::EmuTca9548a mux;
  emu::EmuAs5600 enc;
  bus.attach(mux);
  bus.attach(enc, mux, 2);
  enc.setRaw(0x123);
  EXPECT_FALSE(bus.byteStart(0x36, false));  // channel 2 not enabled
  bus.byteStop();
  ASSERT_TRUE(bus.byteStart(0x70, false));
  EXPECT_TRUE(bus.byteWrite(0x04));
  bus.byteStop();                            // the mask takes effect at STOP
  ASSERT_TRUE(bus.byteStart(0x36, false));
  EXPECT_TRUE(bus.byteWrite(0x0C));
  ASSERT_TRUE(bus.byteStart(0x36, true));    // repeated START
  EXPECT_EQ(0x01, bus.byteRead());
  EXPECT_EQ(0x23, bus.byteRead());
  bus.byteStop();
  ASSERT_TRUE(bus.byteStart(0x36, true));    // sticky pointer at RAW ANGLE: no write needed
  EXPECT_EQ(0x01, bus.byteRead());
  EXPECT_EQ(0x23, bus.byteRead());
  bus.byteStop();
  EXPECT_EQ(2u, enc.transactions());
  EXPECT_EQ(1u, enc.bytesWritten());
  EXPECT_EQ(4u, enc.bytesRead());
  enc.faults.addrNack = emu::Faults::kForever;   // loose connector: registers kept
  EXPECT_FALSE(bus.byteStart(0x36, true));
  bus.byteStop();
  enc.faults.clear();
  ASSERT_TRUE(bus.byteStart(0x36, true));
  EXPECT_EQ(0x01, bus.byteRead());
  bus.byteStop();
}

TEST(DeviceModels, Lan9252RecordsTheLastCompletedPramWrite) {
  emu::VirtualClock clock{0};
  emu::EmuEsc esc(clock);
  esc.setResetDelayUs(0);
  esc.powerOn();
  auto reg = [&](uint16_t addr, uint32_t v) {
    esc.select();
    esc.transfer(0x02);
    esc.transfer((uint8_t)(addr >> 8));
    esc.transfer((uint8_t)addr);
    for (int i = 0; i < 4; ++i) esc.transfer((uint8_t)(v >> (8 * i)));
    esc.deselect();
  };
  reg(0x310, 0x00061200u);                   // 6 bytes at 0x1200
  reg(0x314, 0x80000000u);
  reg(0x020, 0x44332211u);
  EXPECT_EQ(0u, esc.lastPramWrite().len);    // not complete yet
  reg(0x020, 0x00006655u);
  EXPECT_EQ(0x1200, esc.lastPramWrite().addr);
  ASSERT_EQ(6, esc.lastPramWrite().len);
  EXPECT_EQ(0x11, esc.lastPramWrite().data[0]);
  EXPECT_EQ(0x66, esc.lastPramWrite().data[5]);
  EXPECT_EQ(0x66, esc.escMemory()[0x1205]);
}

}  // namespace
