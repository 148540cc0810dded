// VL53L0X: ST-style init as a stepped state machine, continuous ranging, faults.
#include <cstdio>

#include "rig.h"

using cc::I2cStatus;
using cc::Vl53l0x;
using rig::Fault;

namespace {

struct T {
  emu::VirtualClock clock;
  emu::EmuBus raw;
  cc::RecoveringI2cBus bus;
  emu::EmuVl53l0x dev;
  Vl53l0x drv;
  rig::CallTimer timer;
  explicit T(Vl53l0x::Config c = Vl53l0x::defaultConfig())
      : clock(0), raw(clock), bus(raw, clock), drv(bus, clock, 0x29, c), timer(clock) {
    raw.attach(dev);
  }
  // Poll once per 1 ms "loop"; returns the number of polls until pred() or limit.
  template <class P>
  int pollUntil(P pred, int limit) {
    for (int i = 0; i < limit; ++i) {
      if (pred()) return i;
      uint64_t t0 = clock.nanos();
      timer([&] { return drv.poll(); });
      uint64_t used = clock.nanos() - t0;
      if (used < 1000000u) clock.advanceNs(1000000u - used);
      raw.tickDevices();
    }
    return pred() ? limit : -1;
  }
};

int popcount6(const emu::EmuVl53l0x& d, int* lowest) {
  int n = 0;
  *lowest = -1;
  for (int i = 0; i < 48; ++i) {
    if ((d.reg(0, (uint8_t)(0xB0 + i / 8)) >> (i % 8)) & 1) {
      if (*lowest < 0) *lowest = i;
      ++n;
    }
  }
  return n;
}

TEST(Vl53l0x, TimingBudgetArithmetic) {
  EXPECT_EQ(151, Vl53l0x::decodeTimeout(0x0096));
  EXPECT_EQ(509, Vl53l0x::decodeTimeout(0x01FE));
  EXPECT_EQ(0x01FE, Vl53l0x::encodeTimeout(509));
  EXPECT_EQ(0, Vl53l0x::encodeTimeout(0));
  for (uint32_t m = 1; m < 60000; m += 37) {
    // Encoding rounds down to the representable value below; decode(encode(m)) <= m.
    EXPECT_LE(Vl53l0x::decodeTimeout(Vl53l0x::encodeTimeout(m)), m);
  }
  EXPECT_EQ(14, Vl53l0x::decodeVcsel(0x06));
  EXPECT_EQ(10, Vl53l0x::decodeVcsel(0x04));
  EXPECT_EQ(53384u, Vl53l0x::macroPeriodNs(14));
  EXPECT_EQ(38131u, Vl53l0x::macroPeriodNs(10));
  EXPECT_EQ(8087u, Vl53l0x::mclksToUs(151, 14));
  EXPECT_EQ(151u, Vl53l0x::usToMclks(8087, 14));
}

TEST(Vl53l0x, FullInitAsStApiThenContinuousRanging) {
  T t;
  t.drv.begin();
  int polls = t.pollUntil([&] { return t.drv.ranging(); }, 200);
  ASSERT_GT(polls, 0);
  EXPECT_LT(polls, 60);
  EXPECT_EQ(0u, t.drv.errors());
  EXPECT_EQ(1u, t.drv.inits());
  // DataInit: 2V8 pad config, stop variable captured and restored on start.
  EXPECT_EQ(0x01, t.dev.reg(0, 0x89) & 0x01);
  EXPECT_EQ(0x3C, t.drv.stopVariable());
  EXPECT_GE(t.dev.stopVarWrites(), 1u);
  // Reference SPADs from NVM info 0x85: 5 aperture SPADs starting at SPAD 12.
  EXPECT_EQ(5, t.drv.spadCount());
  EXPECT_TRUE(t.drv.spadAperture());
  int lowest = 0;
  EXPECT_EQ(5, popcount6(t.dev, &lowest));
  EXPECT_EQ(12, lowest);
  EXPECT_EQ(0xB4, t.dev.reg(0, 0xB6));
  EXPECT_EQ(0x2C, t.dev.reg(1, 0x4E));
  // A sample of the default tuning settings, on their pages.
  EXPECT_EQ(0xFF, t.dev.reg(0, 0x25));
  EXPECT_EQ(0x20, t.dev.reg(1, 0x30));
  EXPECT_EQ(0x09, t.dev.reg(0, 0x30));
  EXPECT_EQ(0x26, t.dev.reg(1, 0x45));
  EXPECT_EQ(0x06, t.dev.reg(0, 0x50));
  EXPECT_EQ(0x04, t.dev.reg(0, 0x70));
  EXPECT_EQ(0x01, t.dev.reg(1, 0x8E));
  // GPIO: new-sample interrupt, active low.
  EXPECT_EQ(0x04, t.dev.reg(0, 0x0A));
  EXPECT_EQ(0x00, t.dev.reg(0, 0x84) & 0x10);
  // Timing budget recomputed with MSRC/TCC off, reference calibrations done.
  EXPECT_NEAR(33971u, t.drv.budgetBeforeUs(), 2u);
  uint16_t finalReg = (uint16_t)(t.dev.reg(0, 0x71) << 8 | t.dev.reg(0, 0x72));
  EXPECT_NE(0x01FE, finalReg);  // re-encoded for the freed budget
  EXPECT_TRUE(t.dev.vhvDone());
  EXPECT_TRUE(t.dev.phaseDone());
  EXPECT_EQ(0xE8, t.dev.reg(0, 0x01));
  EXPECT_TRUE(t.dev.continuous());
  EXPECT_LE(t.timer.maxNs(), 1000000u);  // each init step under 1 ms at 400 kHz

  // Continuous ranging: a range every measurement period.
  t.dev.setDistanceMm(123);
  uint16_t mm = 0;
  int got = 0;
  for (int i = 0; i < 200; ++i) {
    t.pollUntil([] { return false; }, 1);
    if (t.drv.takeRange(&mm)) {
      ++got;
      EXPECT_EQ(123, mm);
      EXPECT_TRUE(t.drv.rangeValid());
    }
  }
  EXPECT_GE(got, 6);
  EXPECT_LE(got, 7);
  EXPECT_EQ(0u, t.drv.errors());
}

TEST(Vl53l0x, RangingPollIsOneShortRead) {
  T t;
  t.drv.begin();
  ASSERT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 200), 0);
  t.pollUntil([&] { return t.drv.state() == Vl53l0x::State::Ranging; }, 5);
  uint64_t t0 = t.clock.nanos();
  EXPECT_EQ(I2cStatus::NotReady, t.drv.poll());
  EXPECT_EQ(emu::EmuBus::writeReadBits(1, 1) * 2500u, t.clock.nanos() - t0);  // 97.5 us
}

TEST(Vl53l0x, SkippedCalibrationWouldGiveInvalidRanges) {
  // The emulator reports range status 4 unless VHV + phase calibration ran: this is what
  // makes the init test above meaningful.
  emu::VirtualClock clock(0);
  emu::EmuBus raw(clock);
  emu::EmuVl53l0x dev;
  raw.attach(dev);
  ASSERT_EQ(I2cStatus::Ok, raw.writeReg8(0x29, 0x00, 0x02));
  clock.advanceUs(40000);
  uint8_t st = 0;
  ASSERT_EQ(I2cStatus::Ok, raw.readReg8(0x29, 0x14, &st));
  EXPECT_EQ(4, (st & 0x78) >> 3);
}

TEST(Vl53l0x, MissingSensorNeverBlocks) {
  T t;
  t.dev.setPresent(false);
  t.drv.begin();
  t.pollUntil([] { return false; }, 500);
  EXPECT_FALSE(t.drv.ranging());
  EXPECT_GT(t.drv.errors(), 10u);
  EXPECT_LE(t.drv.errors(), 500u / 5u + 1u);  // one attempt per 5 ms retry interval
  EXPECT_LE(t.timer.maxNs(), 100000u);
}

TEST(Vl53l0x, CalibrationThatNeverFinishesTimesOut) {
  T t;
  t.dev.setCalibrationHangs(true);
  t.drv.begin();
  t.pollUntil([&] { return t.drv.timeouts() > 0; }, 300);
  EXPECT_GT(t.drv.timeouts(), 0u);
  t.dev.setCalibrationHangs(false);
  ASSERT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 300), 0);
}

TEST(Vl53l0x, SensorStopsRangingIsDetected) {
  T t;
  t.drv.begin();
  ASSERT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 200), 0);
  // Sensor silently reset (e.g. XSHUT glitch): no more results, no NACK.
  t.dev.powerOnReset();
  t.pollUntil([&] { return t.drv.timeouts() > 0; }, 300);
  EXPECT_GT(t.drv.timeouts(), 0u);
  uint16_t mm;
  ASSERT_GT(t.pollUntil([&] { return t.drv.takeRange(&mm); }, 300), 0);
  EXPECT_EQ(2u, t.drv.inits());
}

TEST(Vl53l0x, ReinitCommandStopsRangingAndRestarts) {
  T t;
  t.drv.begin();
  ASSERT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 200), 0);
  t.drv.begin();  // the master's "re-initialise sensors" command
  EXPECT_FALSE(t.drv.ranging());
  t.pollUntil([] { return false; }, 1);
  EXPECT_FALSE(t.dev.continuous());  // stopped before the calibration restarts
  uint16_t mm;
  ASSERT_GT(t.pollUntil([&] { return t.drv.takeRange(&mm); }, 200), 0);
  EXPECT_EQ(2u, t.drv.inits());
  EXPECT_EQ(0u, t.drv.errors());
}

class Vl53Faults : public ::testing::TestWithParam<Fault> {};

TEST_P(Vl53Faults, FlaggedRecoveredOthersUnaffected) {
  const Fault f = GetParam();
  rig::InputBus r;
  if (f == Fault::AbsentAtBoot) rig::inject(f, r.tof, r.raw);
  r.begin();
  r.run(150);
  uint16_t mm = 0;
  if (f != Fault::AbsentAtBoot) {
    ASSERT_TRUE(r.tofDrv.ranging()) << rig::name(f);
    r.run(40);
    ASSERT_TRUE(r.tofDrv.takeRange(&mm));
    rig::inject(f, r.tof, r.raw);
  } else {
    EXPECT_FALSE(r.tofDrv.ranging());
  }
  uint16_t err0 = r.tofDrv.errors();
  uint32_t fresh = 0, othersBad = 0;
  for (int ms = 0; ms < 150; ++ms) {
    r.cycle();
    if (r.tofDrv.takeRange(&mm)) ++fresh;
    if (!r.e0.ok() || !r.e1.ok() || !r.e2.ok() || !r.imuDrv.ready()) ++othersBad;
  }
  EXPECT_GT(r.tofDrv.errors() + r.tofDrv.timeouts(), err0) << rig::name(f);
  if (f != Fault::Corrupt && f != Fault::SdaStuckClearable) {  // those two heal in-call
    EXPECT_EQ(0u, fresh) << rig::name(f);
  }
  if (!rig::busWide(f)) {
    EXPECT_LE(othersBad, f == Fault::SdaStuckClearable ? 2u : 0u) << rig::name(f);
  }
  rig::clear(f, r.tof, r.raw);
  r.tof.setDistanceMm(321);
  uint32_t t0 = r.clock.micros(), back = 0;
  for (int ms = 0; ms < 200 && !back; ++ms) {
    r.cycle();
    if (r.tofDrv.takeRange(&mm) && mm == 321 && r.tofDrv.rangeValid()) {
      back = r.clock.micros() - t0;
    }
  }
  EXPECT_GT(back, 0u) << rig::name(f);
  EXPECT_LE(back, rig::kRecoveryUs) << rig::name(f);
  EXPECT_LE(r.timer.maxNs(), rig::kMaxCallNs) << rig::name(f);
  EXPECT_LE(r.maxCycleNs, rig::kMaxLoopNs) << rig::name(f);
  std::printf("[ figure ] %s %-18s longest call %7.1f us, longest loop %7.1f us\n", "vl53l0x",
              rig::name(f), r.timer.maxNs() / 1000.0, r.maxCycleNs / 1000.0);
  std::printf("[ figure ] VL53L0X %-18s recovered %6u us after the fault cleared\n",
              rig::name(f), (unsigned)back);
}

INSTANTIATE_TEST_SUITE_P(AllFaults, Vl53Faults, ::testing::ValuesIn(rig::kAllFaults),
                         [](const ::testing::TestParamInfo<Fault>& i) {
                           return std::string(rig::name(i.param));
                         });

}  // namespace

namespace {

TEST(Vl53l0x, InitStepsStayBoundedAt100kHz) {
  // Fallback clock for long cables: every poll must still stay under 2 ms.
  T t;
  t.raw.setClockHz(100000);
  t.drv.begin();
  ASSERT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 300), 0);
  std::printf("[ figure ] VL53L0X longest init/ranging poll at 100 kHz: %.1f us\n",
              t.timer.maxNs() / 1000.0);
  EXPECT_LE(t.timer.maxNs(), rig::kMaxCallNs);
}

}  // namespace

namespace {

// Transactions a clean init takes from begin() until ranging starts.
uint32_t cleanInitTransactions() {
  T t;
  t.drv.begin();
  EXPECT_GT(t.pollUntil([&] { return t.drv.ranging(); }, 300), 0);
  return t.dev.transactions();
}

// One NACK (address or data) at init transaction k: the driver backs off, re-initialises
// from register page 0 and ranges again, whatever page the failed step had selected.
void nackAtEveryInitStep(bool addressNack) {
  const uint32_t n = cleanInitTransactions();
  ASSERT_GT(n, 100u);
  uint32_t dead = 0;
  for (uint32_t k = 0; k < n; ++k) {
    T t;
    t.dev.setDistanceMm(234);
    t.dev.faults.after = k;
    if (addressNack) t.dev.faults.addrNack = 1;
    else t.dev.faults.dataNack = 1;
    t.drv.begin();
    uint16_t mm = 0;
    const bool back = t.pollUntil([&] { return t.drv.takeRange(&mm); }, 400) > 0;
    EXPECT_TRUE(back) << "NACK at init transaction " << k;
    if (!back) {
      ++dead;
      continue;
    }
    EXPECT_EQ(234, mm) << k;
    EXPECT_TRUE(t.drv.rangeValid()) << k;
    EXPECT_EQ(1u, t.drv.inits()) << k;
    EXPECT_LE(t.drv.errors(), 1u) << k;  // the injected NACK, nothing after it
  }
  std::printf("[ figure ] VL53L0X %s NACK at each of %u init transactions: %u never ranged\n",
              addressNack ? "address" : "data", (unsigned)n, (unsigned)dead);
}

TEST(Vl53l0x, DataNackAtEveryInitStepRecovers) { nackAtEveryInitStep(false); }
TEST(Vl53l0x, AddressNackAtEveryInitStepRecovers) { nackAtEveryInitStep(true); }

// The master's re-init command in the middle of the init (any page selected) ranges too.
TEST(Vl53l0x, ReinitCommandAtEveryInitStepRecovers) {
  const uint32_t n = cleanInitTransactions();
  uint32_t dead = 0;
  for (uint32_t k = 1; k < n; k += 1) {
    T t;
    t.drv.begin();
    // run the init one operation at a time until k transactions reached the sensor
    for (int i = 0; i < 2000 && t.dev.transactions() < k && !t.drv.ranging(); ++i) {
      t.drv.poll();
      t.clock.advanceUs(50);
      t.raw.tickDevices();
    }
    t.drv.begin();
    uint16_t mm = 0;
    const bool back = t.pollUntil([&] { return t.drv.takeRange(&mm); }, 400) > 0;
    EXPECT_TRUE(back) << "re-init after init transaction " << k;
    if (!back) ++dead;
    EXPECT_EQ(0u, t.drv.errors()) << k;
  }
  std::printf("[ figure ] VL53L0X re-init command at each of %u init transactions: %u never "
              "ranged\n", (unsigned)n, (unsigned)dead);
}

}  // namespace
