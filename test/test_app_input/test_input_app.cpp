// InputApp on the emulated bus: TCA9548A + 3x AS5600 (mux channels 1..3), VL53L0X and
// MPU9250 upstream, LAN9252 register model, RAM-backed NvStore, virtual clock.
// Every fault class on every sensor: iterations stay <= 2 ms of virtual time, the fault
// shows in the next PDO, the sensor is back within 100 ms after the fault clears, and
// the other sensors are unaffected (except for a permanently stuck bus, which takes
// every device down by nature).
#include <gtest/gtest.h>
#include <math.h>
#include <string.h>

#include <algorithm>
#include <string>
#include <vector>

#include "cranecat_pdo.h"
#include "diag_channel.h"
#include "emu_bus.h"
#include "emu_devices.h"
#include "emu_esc.h"
#include "i2c_async.h"
#include "input_app.h"
#include "lan9252.h"
#include "nv_store.h"

namespace {

using cc::InputApp;

const uint32_t kRestOfLoopUs = 50;  // non-bus work per iteration (not modelled)
const uint32_t kMaxIterationUs = 2000;
const uint32_t kRecoverUs = 100000;
const float kRadPerCount = 6.28318530718f / 4096.0f;

class RamNv : public cc::NvStore {
 public:
  RamNv() { memset(mem, 0xFF, sizeof mem); }  // erased EEPROM
  void read(uint16_t addr, uint8_t* data, uint16_t len) const override {
    memcpy(data, mem + addr, len);
  }
  void write(uint16_t addr, const uint8_t* data, uint16_t len) override {
    memcpy(mem + addr, data, len);
    writes += len;
  }
  uint8_t mem[4096];
  uint32_t writes = 0;
};

enum Sensor { kEnc1, kEnc2, kEnc3, kTof, kImu, kSensors };
const char* const kSensorName[kSensors] = {"enc1", "enc2", "enc3", "tof", "imu"};
const uint16_t kOkMask[kSensors] = {
    CC_INPUT_SLAVE_TX_HEALTH_ENC1_OK_MASK, CC_INPUT_SLAVE_TX_HEALTH_ENC2_OK_MASK,
    CC_INPUT_SLAVE_TX_HEALTH_ENC3_OK_MASK, CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK,
    CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK};

uint16_t errorsOf(const cc_input_slave_tx_t& t, int s) {
  switch (s) {
    case kEnc1: return t.enc1_errors;
    case kEnc2: return t.enc2_errors;
    case kEnc3: return t.enc3_errors;
    case kTof: return t.tof_errors;
    default: return t.imu_errors;
  }
}

struct Rig {
  emu::VirtualClock clock{1000};
  emu::EmuBus bus{clock, 400000u, 450u};  // the input slave's AvrTwiBus timeout
  cc::ImmediateI2cAsync async{bus};
  emu::EmuTca9548a mux;
  emu::EmuAs5600 enc[3];
  emu::EmuVl53l0x tof;
  emu::EmuMpu9250 imu;
  emu::EmuEsc escDev{clock};
  cc::Lan9252 esc{escDev, clock};
  RamNv nv;
  InputApp* app = nullptr;
  alignas(InputApp) unsigned char appStore[sizeof(InputApp)];

  cc_input_slave_rx_t out = {};
  cc::diag::Channel* diag = nullptr;  // attached by the diag tests before boot()
  uint32_t worstUs = 0;
  uint32_t iterations = 0;

  Rig() {
    bus.attach(mux);
    for (uint8_t i = 0; i < 3; ++i) bus.attach(enc[i], mux, (uint8_t)(i + 1));
    bus.attach(tof);
    bus.attach(imu);
    enc[0].setRaw(1000);
    enc[1].setRaw(2000);
    enc[2].setRaw(3000);
    tof.setDistanceMm(120);
    imu.setAccelG(0.0f, 0.0f, 1.0f);
    escDev.setAlState(8);
    escDev.setWatchdogOk(true);
  }
  ~Rig() {
    if (app) app->~InputApp();
  }
  void boot() {
    if (app) app->~InputApp();
    app = new (appStore) InputApp(bus, async, esc, nv, clock, diag);
    app->begin();
  }

  void iterate() {
    escDev.masterWriteOutputs(&out, sizeof out);
    const uint32_t t0 = clock.micros();
    app->poll();
    worstUs = std::max(worstUs, clock.micros() - t0);
    ++iterations;
    bus.idle(kRestOfLoopUs);
  }
  void runUs(uint32_t us) {
    const uint32_t end = clock.micros() + us;
    while (!cc::timeReached(clock.micros(), end)) iterate();
  }
  template <class P>
  uint32_t until(P pred, uint32_t limitUs) {
    const uint32_t t0 = clock.micros();
    while (!pred()) {
      if (clock.micros() - t0 > limitUs) return ~0u;
      iterate();
    }
    return clock.micros() - t0;
  }
  cc_input_slave_tx_t seen() const {
    cc_input_slave_tx_t t;
    escDev.masterReadInputs(&t, sizeof t);
    return t;
  }
  uint16_t health() const { return app->tx().health; }
  bool allOk() const {
    for (int s = 0; s < kSensors; ++s)
      if (!(health() & kOkMask[s])) return false;
    return true;
  }
  void settle() {
    boot();
    ASSERT_NE(~0u, until([this] { return allOk() && (health() & CC_INPUT_SLAVE_TX_HEALTH_TOF_FRESH_MASK); }, 500000))
        << "health 0x" << std::hex << health();
    runUs(20000);
  }
  emu::Device& device(int s) {
    switch (s) {
      case kEnc1: return enc[0];
      case kEnc2: return enc[1];
      case kEnc3: return enc[2];
      case kTof: return tof;
      default: return imu;
    }
  }
  void command(uint8_t cmd) {
    out.command = cmd;
    ++out.command_seq;
  }
};

// ---- basic behaviour --------------------------------------------------------------------
TEST(InputApp, BootsAndFillsThePdo) {
  Rig r;
  r.settle();
  EXPECT_LE(r.worstUs, kMaxIterationUs);
  const cc_input_slave_tx_t t = r.seen();
  EXPECT_GT(t.sample_counter, 20u);
  EXPECT_FLOAT_EQ(0.0f, t.encoder1_rad);  // no stored zero: the boot pose is zero
  EXPECT_FALSE(t.health & CC_INPUT_SLAVE_TX_HEALTH_ZERO_VALID_MASK);
  EXPECT_NEAR(120.0f, t.tof_mm, 0.5f);
  EXPECT_NEAR(0.0f, t.tilt_deg, 0.1f);
  EXPECT_EQ(0, (t.health >> CC_INPUT_SLAVE_TX_HEALTH_ENC1_MAGNET_SHIFT) & 3);
  EXPECT_EQ(0, t.enc1_errors + t.enc2_errors + t.enc3_errors + t.tof_errors + t.imu_errors);
  EXPECT_GT(t.cycle_us, 0);
  EXPECT_LT(t.cycle_us, 2000);
}

TEST(InputApp, EncodersTrackMotionAcrossTheWrap) {
  Rig r;
  r.settle();
  // Slew through the 4095 -> 0 wrap in small steps: multi-turn value keeps counting.
  uint16_t raw = 1000;
  for (int i = 0; i < 40; ++i) {
    raw = (uint16_t)((raw + 100) & 0x0FFF);
    r.enc[0].setRaw(raw);
    r.runUs(3000);
  }
  r.runUs(3000);  // the last step through the pipeline (list, filter, PDO)
  EXPECT_NEAR(4000 * kRadPerCount, r.seen().encoder1_rad, 1e-4);
  EXPECT_NEAR(0.0f, r.seen().encoder2_rad, 1e-6);
}

TEST(InputApp, EncodersAndImuEveryCycleAtAbout1kHz) {
  Rig r;
  r.settle();
  const uint32_t c0 = r.app->cycles(), s0 = r.seen().sample_counter;
  const uint64_t i2c0 = r.bus.busyNs(), spi0 = r.escDev.busyNs();
  r.runUs(1000000);
  const uint32_t cycles = r.app->cycles() - c0;
  const uint32_t samples = r.seen().sample_counter - s0;
  const double i2cUs = (double)(r.bus.busyNs() - i2c0) / 1000.0 / cycles;
  const double spiUs = (double)(r.escDev.busyNs() - spi0) / 1000.0 / cycles;
  std::printf("[figure] input slave: %u sensor cycles/s; modelled I2C bus time per cycle at "
              "400 kHz %.0f us (goal <= 1000), LAN9252 SPI %.0f us, cycle_us=%u\n",
              cycles, i2cUs, spiUs, r.seen().cycle_us);
  EXPECT_LE(i2cUs, 1000.0);
  EXPECT_GE(cycles, 700u);  // bus model at 400 kHz + LAN9252 SPI: ~1.2 ms per cycle
  EXPECT_NEAR((double)cycles, (double)samples, 2.0);
}

// The sample set is one list (cc::ImmediateI2cAsync runs it at once on the emulated
// bus): every encoder and the IMU in the same iteration, the ToF every few sets.
TEST(InputApp, OneSensorPerIteration) {
  Rig r;
  r.settle();
  emu::Device* devs[kSensors];
  uint32_t before[kSensors];
  for (int s = 0; s < kSensors; ++s) devs[s] = &r.device(s);
  uint32_t sensorIterations[kSensors] = {};
  for (int i = 0; i < 2000; ++i) {
    for (int s = 0; s < kSensors; ++s) before[s] = devs[s]->transactions();
    r.iterate();
    for (int s = 0; s < kSensors; ++s)
      if (devs[s]->transactions() != before[s]) ++sensorIterations[s];
  }
  // every encoder and the IMU once per set, the ToF polled every few sets
  const double tol = 0.05 * sensorIterations[kImu];
  EXPECT_NEAR(sensorIterations[kEnc1], sensorIterations[kImu], tol);
  EXPECT_NEAR(sensorIterations[kEnc3], sensorIterations[kImu], tol);
  EXPECT_GT(sensorIterations[kTof], 50u);
  EXPECT_LT(sensorIterations[kTof], sensorIterations[kImu]);
}

// The measured values change in the PDO only together with sample_counter (one coherent
// set; a PDO is published at most every 1 ms, so it may skip a set).
TEST(InputApp, PdoValuesChangeOnlyWithTheSampleCounter) {
  Rig r;
  r.settle();
  cc_input_slave_tx_t prev = r.seen();
  uint16_t raw = 1000;
  uint32_t sets = 0;
  for (int i = 0; i < 3000; ++i) {
    if (i % 3 == 0) {
      raw = (uint16_t)((raw + 7) & 0x0FFF);
      r.enc[0].setRaw(raw);
      r.enc[2].setRaw(raw);
    }
    r.iterate();
    const cc_input_slave_tx_t t = r.seen();
    if (t.sample_counter == prev.sample_counter) {
      ASSERT_EQ(prev.encoder1_rad, t.encoder1_rad) << "iteration " << i;
      ASSERT_EQ(prev.encoder3_rad, t.encoder3_rad) << "iteration " << i;
      ASSERT_EQ(prev.tilt_deg, t.tilt_deg) << "iteration " << i;
    } else {
      ASSERT_LT(prev.sample_counter, t.sample_counter) << "iteration " << i;
      ASSERT_LE(t.sample_counter, prev.sample_counter + 3u) << "a PDO at least every few sets";
      ++sets;
    }
    prev = t;
  }
  EXPECT_GT(sets, 500u);
}

// The complementary filter integrates the gyro over the real time between IMU samples:
// level accelerometer + constant rate settles at rate * tau (0.5 s), whatever the
// iteration/set timing.
TEST(InputApp, TiltFilterUsesTheRealImuInterval) {
  Rig r;
  r.settle();
  r.imu.setGyroDps(0.0f, 4.0f, 0.0f);
  r.runUs(4000000);
  EXPECT_NEAR(4.0f, r.seen().gyro_rate_dps, 0.05f);
  EXPECT_NEAR(4.0f * 0.5f, r.seen().tilt_deg, 0.1f);
}

TEST(InputApp, TiltFollowsTheAccelerometer) {
  Rig r;
  r.settle();
  const float deg = 8.0f;
  const float rad = deg / 57.2957795f;
  r.imu.setAccelG(-sinf(rad), 0.0f, cosf(rad));  // pitched up by 8 deg, at rest
  r.runUs(3000000);
  const cc_input_slave_tx_t t = r.seen();
  EXPECT_NEAR(deg, t.accel_pitch_deg, 0.2f);
  EXPECT_NEAR(deg, t.tilt_deg, 0.3f);
  EXPECT_NEAR(0.0f, t.accel_roll_deg, 0.2f);
}

TEST(InputApp, ZeroCommandPersistsWithChecksumAndSurvivesReboot) {
  Rig r;
  r.settle();
  r.enc[0].setRaw(1100);
  r.enc[1].setRaw(2200);
  r.runUs(10000);
  EXPECT_NEAR(100 * kRadPerCount, r.seen().encoder1_rad, 1e-4);
  r.command(InputApp::kCmdZeroEncoders);
  const uint32_t t = r.until([&] { return r.seen().command_ack == r.out.command_seq; }, 500000);
  ASSERT_NE(~0u, t);
  EXPECT_EQ(InputApp::kResultOk, r.seen().command_result);
  EXPECT_LE(r.worstUs, kMaxIterationUs);  // EEPROM bytes are written one per iteration
  r.runUs(5000);
  EXPECT_TRUE(r.seen().health & CC_INPUT_SLAVE_TX_HEALTH_ZERO_VALID_MASK);
  EXPECT_NEAR(0.0f, r.seen().encoder1_rad, 1e-6);
  EXPECT_NEAR(0.0f, r.seen().encoder2_rad, 1e-6);

  // Reboot (fresh application, same EEPROM): zero restored, position relative to it.
  r.enc[0].setRaw(1150);
  r.settle();
  EXPECT_TRUE(r.seen().health & CC_INPUT_SLAVE_TX_HEALTH_ZERO_VALID_MASK);
  EXPECT_NEAR(50 * kRadPerCount, r.seen().encoder1_rad, 1e-4);

  // A corrupted record is rejected: boot pose becomes zero again, zero_valid = 0.
  r.nv.mem[5] ^= 0x40;
  r.settle();
  EXPECT_FALSE(r.seen().health & CC_INPUT_SLAVE_TX_HEALTH_ZERO_VALID_MASK);
  EXPECT_NEAR(0.0f, r.seen().encoder1_rad, 1e-6);
}

TEST(InputApp, ZeroCommandFailsWhileAnEncoderIsDown) {
  Rig r;
  r.settle();
  r.enc[2].setPresent(false);
  r.runUs(10000);
  r.command(InputApp::kCmdZeroEncoders);
  ASSERT_NE(~0u, r.until([&] { return r.seen().command_ack == r.out.command_seq; }, 100000));
  EXPECT_EQ(InputApp::kResultFailed, r.seen().command_result);
  EXPECT_EQ(0u, r.nv.writes);
}

TEST(InputApp, ReinitAndUnknownCommands) {
  Rig r;
  r.settle();
  const uint16_t inits = r.app->tof().inits();
  r.command(InputApp::kCmdReinitSensors);
  ASSERT_NE(~0u, r.until([&] { return r.seen().command_ack == r.out.command_seq; }, 100000));
  EXPECT_EQ(InputApp::kResultOk, r.seen().command_result);
  EXPECT_NE(~0u, r.until([&] { return r.allOk() && r.app->tof().inits() > inits; }, kRecoverUs));
  r.command(77);
  ASSERT_NE(~0u, r.until([&] { return r.seen().command_ack == r.out.command_seq; }, 100000));
  EXPECT_EQ(InputApp::kResultUnknown, r.seen().command_result);
  // The same sequence number again does nothing (executes once per change).
  const uint8_t ack = r.seen().command_ack;
  r.out.command = InputApp::kCmdZeroEncoders;
  r.runUs(50000);
  EXPECT_EQ(ack, r.seen().command_ack);
  EXPECT_EQ(0u, r.nv.writes);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
}

TEST(InputApp, StaleCommandIsNotReplayedAfterReboot) {
  Rig r;
  r.out.command = InputApp::kCmdZeroEncoders;
  r.out.command_seq = 9;  // left in the master's outputs from before the reset
  r.settle();
  r.runUs(100000);
  EXPECT_EQ(0, r.seen().command_ack);
  EXPECT_EQ(0u, r.nv.writes);
}

TEST(InputApp, MagnetStatusReported) {
  Rig r;
  r.settle();
  r.enc[1].setStatus(0x20 | 0x10);  // detected, too weak
  r.runUs(30000);
  EXPECT_EQ(1, (r.seen().health >> CC_INPUT_SLAVE_TX_HEALTH_ENC2_MAGNET_SHIFT) & 3);
  r.enc[1].setStatus(0x00);  // not detected
  r.runUs(30000);
  EXPECT_EQ(3, (r.seen().health >> CC_INPUT_SLAVE_TX_HEALTH_ENC2_MAGNET_SHIFT) & 3);
  EXPECT_FALSE(r.seen().health & CC_INPUT_SLAVE_TX_HEALTH_ENC2_OK_MASK);
  r.enc[1].setStatus(0x20);
  EXPECT_NE(~0u, r.until([&] { return (r.seen().health & CC_INPUT_SLAVE_TX_HEALTH_ENC2_OK_MASK) != 0; }, kRecoverUs));
}

TEST(InputApp, EscLossNeverBlocksTheSensors) {
  Rig r;
  r.settle();
  r.escDev.setMiso(emu::EmuEsc::Miso::Absent);
  const uint32_t c0 = r.app->cycles();
  r.runUs(300000);
  EXPECT_GT(r.app->cycles() - c0, 200u);
  EXPECT_TRUE(r.allOk());
  EXPECT_LE(r.worstUs, kMaxIterationUs);
  r.escDev.setMiso(emu::EmuEsc::Miso::Normal);
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  r.runUs(400000);
  r.escDev.setAlState(8);
  r.runUs(20000);
  EXPECT_TRUE(r.esc.snapshot().op);
  EXPECT_GT(r.seen().sample_counter, 0u);
}

// ---- every fault class on every sensor -----------------------------------------------------
enum class Fault { AddrNack, DataNack, AbsentAtBoot, VanishReturn, SdaStuckClearable, SdaStuckPermanent, Timeout, Corrupt };
const char* const kFaultName[] = {"AddrNack", "DataNack", "AbsentAtBoot", "VanishReturn",
                                  "SdaStuckClearable", "SdaStuckPermanent", "Timeout", "Corrupt"};

struct Case {
  int sensor;
  Fault fault;
};

std::string caseName(const ::testing::TestParamInfo<Case>& i) {
  return std::string(kSensorName[i.param.sensor]) + "_" + kFaultName[(int)i.param.fault];
}

class SensorFault : public ::testing::TestWithParam<Case> {};

TEST_P(SensorFault, BoundedVisibleRecoveredIsolated) {
  const Case c = GetParam();
  Rig r;
  emu::Device& dev = r.device(c.sensor);
  const bool busWide = c.fault == Fault::SdaStuckPermanent;
  const uint32_t kFaultUs = 300000;

  if (c.fault == Fault::AbsentAtBoot) {
    dev.scheduleAbsence(0, r.clock.micros() + kFaultUs);
    r.boot();
  } else {
    r.settle();
  }
  r.worstUs = 0;
  const cc_input_slave_tx_t before = r.seen();

  switch (c.fault) {
    case Fault::AddrNack: dev.faults.addrNack = emu::Faults::kForever; break;
    case Fault::DataNack: dev.faults.dataNack = emu::Faults::kForever; break;
    case Fault::AbsentAtBoot: break;
    case Fault::VanishReturn: dev.scheduleAbsence(r.clock.micros(), r.clock.micros() + kFaultUs); break;
    case Fault::SdaStuckClearable:
      dev.faults.sdaStuckNext = true;
      dev.faults.sdaReleaseClocks = 4;
      break;
    case Fault::SdaStuckPermanent:
      dev.faults.sdaStuckNext = true;
      dev.faults.sdaReleaseClocks = 0;
      break;
    case Fault::Timeout: dev.faults.timeouts = emu::Faults::kForever; break;
    case Fault::Corrupt:
      dev.faults.corruptReads = emu::Faults::kForever;
      dev.faults.corruptMask = 0xFF;
      break;
  }

  // 1. Visible: ok bit down or error counter up in the app's TxPDO, and in the very next
  //    PDO the master reads.
  const uint16_t err0 = errorsOf(before, c.sensor);
  auto flagged = [&](const cc_input_slave_tx_t& t) {
    return !(t.health & kOkMask[c.sensor]) || errorsOf(t, c.sensor) != err0;
  };
  bool visible = false;
  bool othersOk = true;
  const uint32_t tStart = r.clock.micros();
  if (c.fault == Fault::AbsentAtBoot) {
    r.iterate();
    r.iterate();
    visible = !(r.seen().health & kOkMask[c.sensor]);
  } else {
    while (r.clock.micros() - tStart < 200000 && !visible) {
      const bool appFlagged = flagged(r.app->tx());
      r.iterate();
      if (appFlagged) {
        visible = flagged(r.seen());
        ASSERT_TRUE(visible) << "flagged by the app but not in the next PDO";
      }
    }
  }
  EXPECT_TRUE(visible) << "fault never became visible";

  // 2. While the fault lasts: bounded iterations, other sensors unaffected.
  const uint32_t faultEnd = tStart + kFaultUs;
  uint16_t otherErr[kSensors];
  for (int s = 0; s < kSensors; ++s) otherErr[s] = errorsOf(r.seen(), s);
  while (!cc::timeReached(r.clock.micros(), faultEnd)) {
    r.iterate();
    if (!busWide && (c.fault != Fault::AbsentAtBoot || r.clock.micros() - tStart > 150000)) {
      for (int s = 0; s < kSensors; ++s) {
        if (s != c.sensor && !(r.health() & kOkMask[s]) && othersOk) {
          othersOk = false;
          ADD_FAILURE() << kSensorName[s] << " dropped at +" << (r.clock.micros() - tStart)
                        << " us, health 0x" << std::hex << r.health();
        }
      }
    }
  }
  EXPECT_LE(r.worstUs, kMaxIterationUs) << "an iteration took " << r.worstUs << " us";
  if (!busWide) {
    EXPECT_TRUE(othersOk) << "another sensor dropped out";
    if (c.fault != Fault::AbsentAtBoot)
      for (int s = 0; s < kSensors; ++s) {
        if (s != c.sensor) {
          EXPECT_EQ(otherErr[s], errorsOf(r.seen(), s)) << kSensorName[s];
        }
      }
  }

  // 3. Clear the fault; back within 100 ms.
  dev.faults.clear();
  r.bus.unstickSda();
  const uint32_t tClear = r.clock.micros();
  const uint32_t back = r.until([&] { return r.allOk(); }, 400000);
  ASSERT_NE(~0u, back) << "not recovered; health 0x" << std::hex << r.health();
  EXPECT_LE(back, kRecoverUs) << "recovered after " << back << " us";
  (void)tClear;
  std::printf("[figure] %s/%s: worst iteration %u us, back %u us after clearing\n",
              kSensorName[c.sensor], kFaultName[(int)c.fault], r.worstUs, back);
  r.runUs(50000);
  EXPECT_TRUE(r.allOk());
  EXPECT_LE(r.worstUs, kMaxIterationUs) << "an iteration took " << r.worstUs << " us";
  // Values are right again (no jump left over from a failed/corrupt read).
  const cc_input_slave_tx_t t = r.seen();
  if (c.fault != Fault::AbsentAtBoot) {
    EXPECT_NEAR(before.encoder1_rad, t.encoder1_rad, 1e-4);
    EXPECT_NEAR(before.encoder2_rad, t.encoder2_rad, 1e-4);
    EXPECT_NEAR(before.encoder3_rad, t.encoder3_rad, 1e-4);
  }
  EXPECT_NEAR(120.0f, t.tof_mm, 0.5f);
  EXPECT_NEAR(0.0f, t.tilt_deg, 0.5f);
}

std::vector<Case> allCases() {
  std::vector<Case> v;
  for (int s = 0; s < kSensors; ++s)
    for (int f = 0; f <= (int)Fault::Corrupt; ++f) v.push_back(Case{s, (Fault)f});
  return v;
}

INSTANTIATE_TEST_SUITE_P(InputApp, SensorFault, ::testing::ValuesIn(allCases()), caseName);

TEST(InputApp, MuxAbsentTakesOnlyTheEncoders) {
  Rig r;
  r.settle();
  r.mux.setPresent(false);
  r.runUs(100000);
  const uint16_t h = r.seen().health;
  EXPECT_FALSE(h & CC_INPUT_SLAVE_TX_HEALTH_ENC1_OK_MASK);
  EXPECT_FALSE(h & CC_INPUT_SLAVE_TX_HEALTH_ENC3_OK_MASK);
  EXPECT_TRUE(h & CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK);
  EXPECT_TRUE(h & CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
  r.mux.setPresent(true);
  EXPECT_NE(~0u, r.until([&] { return r.allOk(); }, kRecoverUs));
}

TEST(InputApp, EverySensorMissingAtBootStillRunsTheLoop) {
  Rig r;
  for (int s = 0; s < kSensors; ++s) r.device(s).setPresent(false);
  r.boot();
  r.runUs(500000);
  EXPECT_GT(r.iterations, 300u);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
  EXPECT_EQ(0, r.seen().health & 0x1F);
  for (int s = 0; s < kSensors; ++s) r.device(s).setPresent(true);
  EXPECT_NE(~0u, r.until([&] { return r.allOk(); }, kRecoverUs));
}

// ---- diag events ------------------------------------------------------------------------
// Serial port that keeps everything the channel writes (the host reads instantly).
class CaptureSerial : public cc::SerialPort {
 public:
  size_t availableForWrite() const override { return 4096; }
  size_t write(const uint8_t* data, size_t len) override {
    wire.append(reinterpret_cast<const char*>(data), len);
    return len;
  }
  int available() const override { return 0; }
  int read() override { return -1; }
  // "src:state" of every EVT line, in order
  std::vector<std::string> events() const {
    std::vector<std::string> out;
    for (size_t at = wire.find("$EVT,"); at != std::string::npos; at = wire.find("$EVT,", at + 1)) {
      const size_t end = wire.find('*', at);
      const std::string line = wire.substr(at, end - at);
      const size_t s = line.find("src=") + 4, st = line.find("state=") + 6;
      out.push_back(line.substr(s, line.find(',', s) - s) + ":" +
                    line.substr(st, line.find(',', st) - st));
    }
    return out;
  }
  std::string wire;
};

cc::diag::Identity inputIdentity() {
  cc::diag::Identity id;
  id.device = CC_DIAG_F("input_slave");
  id.board = CC_DIAG_F("native");
  id.fw_version = CC_DIAG_F("0.1.0");
  id.git_describe = CC_DIAG_F("test");
  id.build_flags = CC_DIAG_F("tilt:complementary");
  id.vendor_id = CC_VENDOR_ID;
  id.product_code = CC_INPUT_SLAVE_PRODUCT_CODE;
  id.revision = CC_INPUT_SLAVE_REVISION;
  return id;
}

size_t count(const std::vector<std::string>& v, const std::string& what) {
  return (size_t)std::count(v.begin(), v.end(), what);
}

// A sensor missing from boot reports Fail once (not only a 0 in the health word), and
// Ok when it comes back; sensors that work from boot report nothing.
TEST(InputApp, SensorMissingFromBootReportsFailOnceThenOk) {
  Rig r;
  CaptureSerial port;
  const cc::diag::Identity id = inputIdentity();
  cc::diag::StaticChannel<1024> ch(port, id);
  r.diag = &ch;
  r.imu.setPresent(false);
  r.enc[1].setPresent(false);
  r.boot();
  r.runUs(500000);
  std::vector<std::string> ev = port.events();
  EXPECT_EQ(1u, count(ev, "imu:fail")) << port.wire;
  EXPECT_EQ(1u, count(ev, "enc2:fail")) << port.wire;
  for (const char* ok : {"enc1", "enc3", "tof"}) {
    EXPECT_EQ(0u, count(ev, std::string(ok) + ":fail")) << ok;
    EXPECT_EQ(0u, count(ev, std::string(ok) + ":ok")) << ok;  // fine from boot: silent
  }
  EXPECT_EQ(0u, count(ev, "imu:ok"));
  const size_t failLine = port.wire.find("src=imu,state=fail");
  ASSERT_NE(std::string::npos, failLine);
  EXPECT_NE(std::string::npos, port.wire.find("err=addr_nack", failLine)) << port.wire.substr(failLine, 80);
  r.imu.setPresent(true);
  r.enc[1].setPresent(true);
  ASSERT_NE(~0u, r.until([&] { return r.allOk(); }, kRecoverUs));
  r.runUs(20000);
  ev = port.events();
  EXPECT_EQ(1u, count(ev, "imu:fail"));
  EXPECT_EQ(1u, count(ev, "imu:ok"));
  EXPECT_EQ(1u, count(ev, "enc2:fail"));
  EXPECT_EQ(1u, count(ev, "enc2:ok"));
  // a later loss is an event again
  r.imu.setPresent(false);
  r.runUs(100000);
  EXPECT_EQ(2u, count(port.events(), "imu:fail"));
}

TEST(InputApp, EverySensorMissingFromBootReportsEachOnce) {
  Rig r;
  CaptureSerial port;
  const cc::diag::Identity id = inputIdentity();
  cc::diag::StaticChannel<1024> ch(port, id);
  r.diag = &ch;
  for (int s = 0; s < kSensors; ++s) r.device(s).setPresent(false);
  r.boot();
  r.runUs(1000000);
  const std::vector<std::string> ev = port.events();
  for (int s = 0; s < kSensors; ++s) {
    EXPECT_EQ(1u, count(ev, std::string(kSensorName[s]) + ":fail")) << kSensorName[s] << "\n" << port.wire;
    EXPECT_EQ(0u, count(ev, std::string(kSensorName[s]) + ":ok")) << kSensorName[s];
  }
  EXPECT_EQ((size_t)kSensors, ev.size()) << port.wire;
}

}  // namespace

// Own main(): PlatformIO's googletest package (online) does not provide one; with the
// offline stand-in and CMake, gtest_main's is then simply not linked.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
