// OutputApp on the emulated bus: LAN9252 register model (emu_esc) + PCA9685 (emu_i2c),
// virtual clock. The test plays the EtherCAT master (10 ms cycle, heartbeat counter).
#include <gtest/gtest.h>
#include <cstdio>
#include <string.h>

#include <algorithm>
#include <stdlib.h>
#include <string>
#include <vector>

#include "cranecat_pdo.h"
#include "diag_channel.h"
#include "emu_bus.h"
#include "emu_devices.h"
#include "emu_esc.h"
#include "lan9252.h"
#include "output_app.h"
#include "pca9685.h"
#include "recovering_i2c_bus.h"

namespace {

using cc::OutputApp;

const uint32_t kMasterCycleUs = 10000;  // the seed PLC task: 10 ms
const uint32_t kRestOfLoopUs = 50;      // non-bus work per iteration (not modelled)
const uint32_t kMaxIterationUs = 2000;
const uint16_t kLimits[6][3] = CC_OUTPUT_SLAVE_RX_SERVO_LIMITS;

struct Rig {
  emu::VirtualClock clock{1000};
  emu::EmuBus bus{clock, 400000u, 1000u};
  emu::EmuPca9685 pcaDev;
  emu::EmuEsc escDev{clock};
  cc::Lan9252 esc{escDev, clock};
  cc::RecoveringI2cBus rbus{bus, clock};
  cc::Pca9685 pca{rbus, clock};
  OutputApp app{esc, pca, clock};

  cc_output_slave_rx_t out = {};  // master outputs
  bool heartbeatRunning = true;
  bool masterSilent = false;  // no frames reach the slave at all
  uint32_t nextMasterUs = 0;
  uint32_t worstUs = 0;

  Rig() {
    bus.attach(pcaDev);
    app.begin();
  }

  void setAll(uint16_t v) {
    out.servo_slew = out.servo_jib = out.servo_rotator = v;
    out.servo_boom = out.servo_claw = out.servo_telescope = v;
  }

  uint64_t lastHbChangeNs = 0;  // when the master last moved the heartbeat

  void master() {
    if (masterSilent || !cc::timeReached(clock.micros(), nextMasterUs)) return;
    nextMasterUs = clock.micros() + kMasterCycleUs;
    if (heartbeatRunning) {
      ++out.heartbeat;
      lastHbChangeNs = clock.nanos();
    }
    escDev.masterWriteOutputs(&out, sizeof out);
  }

  void iterate() {
    master();
    const uint32_t t0 = clock.micros();
    app.poll();
    worstUs = std::max(worstUs, clock.micros() - t0);
    bus.idle(kRestOfLoopUs);
  }

  void runUs(uint32_t us) {
    const uint32_t end = clock.micros() + us;
    while (!cc::timeReached(clock.micros(), end)) iterate();
  }

  // Iterate until pred() holds; returns the virtual time it took, or ~0u on timeout.
  template <class P>
  uint32_t until(P pred, uint32_t limitUs) {
    const uint32_t t0 = clock.micros();
    while (!pred()) {
      if (clock.micros() - t0 > limitUs) return ~0u;
      iterate();
    }
    return clock.micros() - t0;
  }

  cc_output_slave_tx_t seen() const {  // what the master reads
    cc_output_slave_tx_t t;
    escDev.masterReadInputs(&t, sizeof t);
    return t;
  }

  bool pcaShows(const uint16_t* counts) const {
    for (uint8_t i = 0; i < 6; ++i)
      if (pcaDev.onCount((uint8_t)(i + 1)) != 0 || pcaDev.offCount((uint8_t)(i + 1)) != counts[i])
        return false;
    return true;
  }
  bool pcaNeutral() const {
    uint16_t n[6];
    for (uint8_t i = 0; i < 6; ++i) n[i] = kLimits[i][2];
    return pcaShows(n);
  }
  // What the servo pins show (the PCA9685 applies new values at its next PWM period).
  bool pinsShow(const uint16_t* counts) const {
    if (!pcaDev.outputRunning()) return false;
    for (uint8_t i = 0; i < 6; ++i)
      if (pcaDev.outputOnCount((uint8_t)(i + 1)) != 0 ||
          pcaDev.outputOffCount((uint8_t)(i + 1)) != counts[i])
        return false;
    return true;
  }
  bool pinsNeutral() const {
    uint16_t n[6];
    for (uint8_t i = 0; i < 6; ++i) n[i] = kLimits[i][2];
    return pinsShow(n);
  }
  uint64_t lastPinChangeNs() const {
    uint64_t t = 0;
    for (uint8_t i = 0; i < 6; ++i) t = std::max(t, pcaDev.outputChangedNs((uint8_t)(i + 1)));
    return t;
  }
  bool pcaAll(uint16_t v) const {
    uint16_t c[6] = {v, v, v, v, v, v};
    return pcaShows(c);
  }

  void bringUp() {
    escDev.setAlState(8);
    escDev.setWatchdogOk(true);
    setAll(300);
    ASSERT_NE(~0u, until([this] { return !app.forcedNeutral() && pcaAll(300); }, 500000));
  }
};

uint16_t status(const cc_output_slave_tx_t& t) { return t.status; }

TEST(OutputApp, BootsNeutralAndNeverBlocks) {
  Rig r;
  r.runUs(200000);
  EXPECT_TRUE(r.pcaNeutral());
  const cc_output_slave_tx_t t = r.seen();
  EXPECT_TRUE(status(t) & CC_OUTPUT_SLAVE_TX_STATUS_FORCED_NEUTRAL_MASK);
  EXPECT_TRUE(status(t) & CC_OUTPUT_SLAVE_TX_STATUS_NOT_OP_MASK);
  EXPECT_FALSE(status(t) & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK);
  EXPECT_EQ(350, t.applied_slew);
  EXPECT_EQ(335, t.applied_claw);
  EXPECT_EQ(340, t.applied_telescope);
  EXPECT_EQ(r.pca.prescale(), r.pcaDev.prescale());
  EXPECT_LE(r.worstUs, kMaxIterationUs);
}

TEST(OutputApp, AppliesCommandsInOpAndReports) {
  Rig r;
  r.bringUp();
  r.out.servo_slew = 260;
  r.out.servo_jib = 300;
  r.out.servo_rotator = 350;
  r.out.servo_boom = 400;
  r.out.servo_claw = 440;
  r.out.servo_telescope = 0;  // no command -> neutral 340
  const uint16_t want[6] = {260, 300, 350, 400, 440, 340};
  ASSERT_NE(~0u, r.until([&] { return r.pcaShows(want); }, 50000));
  r.runUs(20000);
  const cc_output_slave_tx_t t = r.seen();
  EXPECT_EQ(0, status(t));
  EXPECT_EQ(260, t.applied_slew);
  EXPECT_EQ(300, t.applied_jib);
  EXPECT_EQ(350, t.applied_rotator);
  EXPECT_EQ(400, t.applied_boom);
  EXPECT_EQ(440, t.applied_claw);
  EXPECT_EQ(340, t.applied_telescope);
  EXPECT_EQ(r.out.heartbeat, t.heartbeat_echo);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
}

TEST(OutputApp, NeedsAMovingHeartbeatBeforeDriving) {
  Rig r;
  r.heartbeatRunning = false;
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  r.setAll(300);
  r.runUs(300000);
  EXPECT_TRUE(r.pcaNeutral());
  EXPECT_TRUE(status(r.seen()) & CC_OUTPUT_SLAVE_TX_STATUS_HEARTBEAT_LOST_MASK);
  r.heartbeatRunning = true;
  EXPECT_NE(~0u, r.until([&] { return r.pcaAll(300); }, 50000));
}

// ---- comm loss: every trigger -> all neutral within 100 ms, then recovery ----------------
enum class Loss { NotOp, WatchdogExpired, HeartbeatFrozen, EscLost, EscMisoStuckLow, MasterSilent };

class CommLoss : public ::testing::TestWithParam<Loss> {};

TEST_P(CommLoss, NeutralWithin100msAndRecovers) {
  Rig r;
  r.bringUp();
  r.worstUs = 0;
  uint16_t expectBit = 0;
  switch (GetParam()) {
    case Loss::NotOp:
      r.escDev.setAlState(4);  // master drops to SAFEOP
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_NOT_OP_MASK;
      break;
    case Loss::WatchdogExpired:
      r.escDev.setWatchdogOk(false);
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_WATCHDOG_EXPIRED_MASK;
      break;
    case Loss::HeartbeatFrozen:
      r.heartbeatRunning = false;
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_HEARTBEAT_LOST_MASK;
      break;
    case Loss::EscLost:
      r.escDev.setMiso(emu::EmuEsc::Miso::Absent);
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_NOT_OP_MASK;
      break;
    case Loss::EscMisoStuckLow:
      r.escDev.setMiso(emu::EmuEsc::Miso::AllZeros);
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_NOT_OP_MASK;
      break;
    case Loss::MasterSilent:
      // Cable pulled: no more frames at all. The ESC's own 100 ms SM watchdog runs; the
      // frozen heartbeat (70 ms) trips first.
      r.escDev.setWatchdogTimeUs(100000);
      r.masterSilent = true;
      expectBit = CC_OUTPUT_SLAVE_TX_STATUS_HEARTBEAT_LOST_MASK;
      break;
  }
  const uint64_t lossNs = r.clock.nanos();
  ASSERT_NE(~0u, r.until([&] { return r.pinsNeutral(); }, 200000));
  EXPECT_TRUE(r.pcaNeutral());
  EXPECT_LE(r.lastPinChangeNs() - lossNs, 100000000u);  // the pulse itself, not a register
  EXPECT_TRUE(r.app.forcedNeutral());
  if (GetParam() != Loss::EscLost && GetParam() != Loss::EscMisoStuckLow) {
    r.runUs(2000);
    const uint16_t s = status(r.seen());
    EXPECT_TRUE(s & CC_OUTPUT_SLAVE_TX_STATUS_FORCED_NEUTRAL_MASK);
    EXPECT_TRUE(s & expectBit) << "status 0x" << std::hex << s;
  }
  // stays neutral while the loss lasts
  r.runUs(300000);
  EXPECT_TRUE(r.pcaNeutral());
  EXPECT_LE(r.worstUs, kMaxIterationUs);

  if (GetParam() == Loss::MasterSilent) {
    EXPECT_TRUE(status(r.app.tx()) & CC_OUTPUT_SLAVE_TX_STATUS_WATCHDOG_EXPIRED_MASK);
  }
  // restore
  r.masterSilent = false;
  r.escDev.setMiso(emu::EmuEsc::Miso::Normal);
  r.heartbeatRunning = true;
  r.runUs(1000);
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  EXPECT_NE(~0u, r.until([&] { return r.pcaAll(300) && !r.app.forcedNeutral(); }, 500000));
  EXPECT_LE(r.worstUs, kMaxIterationUs);
}

INSTANTIATE_TEST_SUITE_P(OutputApp, CommLoss,
                         ::testing::Values(Loss::NotOp, Loss::WatchdogExpired,
                                           Loss::HeartbeatFrozen, Loss::EscLost,
                                           Loss::EscMisoStuckLow, Loss::MasterSilent));

TEST(OutputApp, HeartbeatTimeoutIsNotPremature) {
  Rig r;
  r.bringUp();
  r.heartbeatRunning = false;
  const uint32_t t = r.until([&] { return r.app.forcedNeutral(); }, 200000);
  // the last change can be up to one master cycle before the freeze
  EXPECT_GE(t, OutputApp::defaultConfig().heartbeatTimeoutUs - kMasterCycleUs);
  EXPECT_LE(t, 100000u);
}

// The servo pulses are neutral within 100 ms of the master's last heartbeat change, at
// the pin: detection after heartbeatTimeoutUs, the PCA9685 write, then up to one PWM
// period until the chip applies it. Freezes spread over one PWM period cover every phase.
TEST(OutputApp, HeartbeatFreezeNeutralAtThePinWithin100ms) {
  uint64_t worstNs = 0, periodNs = 0;
  for (uint32_t k = 0; k < 12; ++k) {
    Rig r;
    r.bringUp();
    r.runUs(k * (uint32_t)(r.pcaDev.periodNs() / 12000u) + 500u * k);
    r.heartbeatRunning = false;
    ASSERT_NE(~0u, r.until([&] { return r.pinsNeutral(); }, 300000)) << k;
    const uint64_t latency = r.lastPinChangeNs() - r.lastHbChangeNs;
    worstNs = std::max(worstNs, latency);
    periodNs = r.pcaDev.periodNs();
    EXPECT_LE(latency, 100000000u) << "phase " << k;
  }
  std::printf("[ figure ] heartbeat freeze -> neutral pulse at the pin: worst %.1f ms "
              "(timeout %u ms, PWM period %.1f ms)\n", worstNs / 1e6,
              (unsigned)(OutputApp::defaultConfig().heartbeatTimeoutUs / 1000u),
              periodNs / 1e6);
}

// ---- clamps ---------------------------------------------------------------------------------
TEST(OutputApp, ClampHoldsForEveryInput) {
  for (uint8_t ch = 0; ch < 6; ++ch) {
    for (uint32_t v = 0; v <= 0xFFFF; ++v) {
      bool clamped = false;
      const uint16_t c = OutputApp::clampCount(ch, (uint16_t)v, &clamped);
      ASSERT_GE(c, kLimits[ch][0]) << "ch " << int(ch) << " v " << v;
      ASSERT_LE(c, kLimits[ch][1]) << "ch " << int(ch) << " v " << v;
      if (v == 0) {
        ASSERT_EQ(kLimits[ch][2], c);
        ASSERT_FALSE(clamped);
      } else if (v < kLimits[ch][0] || v > kLimits[ch][1]) {
        ASSERT_TRUE(clamped);
      } else {
        ASSERT_EQ(v, c);
        ASSERT_FALSE(clamped);
      }
    }
  }
}

TEST(OutputApp, ClampHoldsEndToEndForEveryInput) {
  Rig r;
  r.bringUp();
  // One master frame per value: every channel sees every value 0..65535 (channels are
  // offset so they don't all move together), and the PCA9685 must show the clamp.
  for (uint32_t v = 0; v <= 0xFFFF; ++v) {
    uint16_t cmd[6], want[6];
    bool anyClamp = false;
    for (uint8_t ch = 0; ch < 6; ++ch) {
      cmd[ch] = (uint16_t)(v + ch * 9973u);
      bool c = false;
      want[ch] = OutputApp::clampCount(ch, cmd[ch], &c);
      anyClamp = anyClamp || c;
    }
    r.out.servo_slew = cmd[0];
    r.out.servo_jib = cmd[1];
    r.out.servo_rotator = cmd[2];
    r.out.servo_boom = cmd[3];
    r.out.servo_claw = cmd[4];
    r.out.servo_telescope = cmd[5];
    ++r.out.heartbeat;
    r.escDev.masterWriteOutputs(&r.out, sizeof r.out);
    r.app.poll();
    r.bus.idle(kRestOfLoopUs);
    for (uint8_t ch = 0; ch < 6; ++ch) {
      const uint16_t off = r.pcaDev.offCount((uint8_t)(ch + 1));
      ASSERT_GE(off, kLimits[ch][0]) << "v " << v;
      ASSERT_LE(off, kLimits[ch][1]) << "v " << v;
      ASSERT_EQ(want[ch], off) << "v " << v << " ch " << int(ch);
    }
    ASSERT_EQ(anyClamp, (r.app.tx().status & CC_OUTPUT_SLAVE_TX_STATUS_CLAMPED_MASK) != 0);
  }
}

// ---- PCA9685 faults ---------------------------------------------------------------------------
enum class PcaFault { Reset, Absent, AddrNack, DataNack, Timeout, SdaStuckClearable, SdaStuckPermanent };

class PcaFaults : public ::testing::TestWithParam<PcaFault> {};

TEST_P(PcaFaults, FlaggedRetriedAndReapplied) {
  Rig r;
  r.bringUp();
  r.worstUs = 0;
  const uint16_t reinits0 = r.app.tx().pca_reinits;
  const uint16_t errors0 = r.app.tx().pca_errors;
  const bool durable = GetParam() == PcaFault::Absent || GetParam() == PcaFault::SdaStuckPermanent;
  switch (GetParam()) {
    case PcaFault::Reset:
      r.pcaDev.simulateReset();
      break;
    case PcaFault::Absent:
      r.pcaDev.setPresent(false);
      break;
    case PcaFault::AddrNack:
      r.pcaDev.faults.addrNack = 3;
      break;
    case PcaFault::DataNack:
      r.pcaDev.faults.dataNack = 3;
      break;
    case PcaFault::Timeout:
      r.pcaDev.faults.timeouts = 2;
      break;
    case PcaFault::SdaStuckClearable:
      r.pcaDev.faults.sdaStuckNext = true;
      r.pcaDev.faults.sdaReleaseClocks = 3;
      break;
    case PcaFault::SdaStuckPermanent:
      r.pcaDev.faults.sdaStuckNext = true;
      r.pcaDev.faults.sdaReleaseClocks = 0;
      break;
  }
  // Faults only show on traffic: move the commands so the app has to write.
  r.setAll(420);
  // The fault is visible to the master in the PDO after the failing iteration.
  bool sawFault = false;
  for (int i = 0; i < 200 && !sawFault; ++i) {
    const bool failedBefore = (r.app.tx().status & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK) != 0;
    r.iterate();
    if (failedBefore) {
      sawFault = (status(r.seen()) & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK) != 0;
      ASSERT_TRUE(sawFault) << "fault set in iteration " << i << " but not published next";
    }
  }
  EXPECT_TRUE(sawFault);
  if (durable) {
    r.runUs(200000);
    EXPECT_TRUE(status(r.seen()) & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK);
    if (GetParam() == PcaFault::Absent) r.pcaDev.setPresent(true);
    if (GetParam() == PcaFault::SdaStuckPermanent) r.bus.unstickSda();
  }
  const uint32_t t = r.until([&] { return r.pcaAll(420) && !(r.app.tx().status & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK); }, 300000);
  ASSERT_NE(~0u, t);
  EXPECT_LE(t, 100000u);
  r.runUs(5000);
  const cc_output_slave_tx_t s = r.seen();
  EXPECT_FALSE(s.status & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK);
  EXPECT_EQ(420, s.applied_boom);
  if (GetParam() == PcaFault::Reset) EXPECT_GT((uint16_t)(s.pca_reinits - reinits0), 0);
  else EXPECT_GT((uint16_t)(s.pca_errors - errors0), 0);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
}

INSTANTIATE_TEST_SUITE_P(OutputApp, PcaFaults,
                         ::testing::Values(PcaFault::Reset, PcaFault::Absent, PcaFault::AddrNack,
                                           PcaFault::DataNack, PcaFault::Timeout,
                                           PcaFault::SdaStuckClearable,
                                           PcaFault::SdaStuckPermanent));

TEST(OutputApp, PcaAbsentAtBootNeverBlocks) {
  Rig r;
  r.pcaDev.setPresent(false);
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  r.setAll(300);
  r.runUs(300000);
  EXPECT_TRUE(status(r.seen()) & CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK);
  EXPECT_GT(r.app.iterations(), 200u);
  EXPECT_LE(r.worstUs, kMaxIterationUs);
  r.pcaDev.setPresent(true);
  EXPECT_NE(~0u, r.until([&] { return r.pcaAll(300); }, 100000));
}

// ---- diag: boot without drops, I2C time in STA, PCA events -------------------------------
// USART model: 64-byte TX buffer drained at 115200 baud (11.52 bytes per ms of virtual time).
class UartModel : public cc::SerialPort {
 public:
  explicit UartModel(const emu::VirtualClock& clock) : clock_(clock), lastUs_(clock.micros()) {}
  size_t availableForWrite() const override {
    drain();
    return 64 - pending_;
  }
  size_t write(const uint8_t* data, size_t len) override {
    const size_t n = std::min(len, availableForWrite());
    wire.append(reinterpret_cast<const char*>(data), n);
    pending_ += n;
    return n;
  }
  int available() const override { return 0; }
  int read() override { return -1; }
  // every line of a tag, without "$TAG," and "*HH"
  std::vector<std::string> lines(const std::string& tag) const {
    std::vector<std::string> out;
    const std::string start = "$" + tag + ",";
    for (size_t at = wire.find(start); at != std::string::npos; at = wire.find(start, at + 1))
      out.push_back(wire.substr(at + start.size(), wire.find('*', at) - at - start.size()));
    return out;
  }
  std::string wire;

 private:
  void drain() const {
    const uint32_t now = clock_.micros();
    const size_t gone = (size_t)((uint64_t)(now - lastUs_) * 1152u / 100000u);
    if (gone == 0) return;
    pending_ = gone >= pending_ ? 0 : pending_ - gone;
    lastUs_ = now;
  }
  const emu::VirtualClock& clock_;
  mutable uint32_t lastUs_;
  mutable size_t pending_ = 0;
};

long field(const std::string& line, const std::string& key) {
  const size_t at = line.find("," + key + "=");
  return at == std::string::npos ? -1 : strtol(line.c_str() + at + key.size() + 2, nullptr, 10);
}

// The output slave as built for the Uno (320-byte diag queue), on the emulated buses.
struct DiagRig {
  emu::VirtualClock clock{1000};
  emu::EmuBus bus{clock, 400000u, 1000u};
  emu::EmuPca9685 pcaDev;
  emu::EmuEsc escDev{clock};
  cc::Lan9252 esc{escDev, clock};
  cc::RecoveringI2cBus rbus{bus, clock};
  cc::Pca9685 pca{rbus, clock};
  UartModel port{clock};
  cc::diag::Identity id;
  cc::diag::StaticChannel<320> ch{port, id};
  OutputApp app{esc, pca, clock, &ch};
  cc_output_slave_rx_t out = {};
  uint32_t nextMasterUs = 0;

  DiagRig() {
    id.device = CC_DIAG_F("output_slave");
    id.board = CC_DIAG_F("uno");
    id.fw_version = CC_DIAG_F("0.1.0");
    id.git_describe = CC_DIAG_F("v0.1.0-12-gabcdef0-dirty");  // a realistic length
    id.build_flags = CC_DIAG_F("servos:6");
    id.vendor_id = CC_VENDOR_ID;
    id.product_code = CC_OUTPUT_SLAVE_PRODUCT_CODE;
    id.revision = CC_OUTPUT_SLAVE_REVISION;
    bus.attach(pcaDev);
    ch.begin(clock.micros() / 1000u);  // as setup(): ID line, then the app
    app.begin();
  }
  // master: OP, heartbeat and a command that moves every frame (the PCA is written each time)
  void runUs(uint32_t us, bool master) {
    const uint32_t end = clock.micros() + us;
    while (!cc::timeReached(clock.micros(), end)) {
      if (master && cc::timeReached(clock.micros(), nextMasterUs)) {
        nextMasterUs = clock.micros() + kMasterCycleUs;
        ++out.heartbeat;
        const uint16_t v = (out.heartbeat & 1u) ? 300 : 310;
        out.servo_slew = out.servo_jib = out.servo_rotator = v;
        out.servo_boom = out.servo_claw = out.servo_telescope = v;
        escDev.masterWriteOutputs(&out, sizeof out);
      }
      app.poll();
      bus.idle(kRestOfLoopUs);
    }
  }
  std::vector<std::string> events() const {  // "src:state"
    std::vector<std::string> v;
    for (const std::string& l : port.lines("EVT")) {
      const size_t s = l.find("src=") + 4, st = l.find("state=") + 6;
      v.push_back(l.substr(s, l.find(',', s) - s) + ":" + l.substr(st, l.find(',', st) - st));
    }
    return v;
  }
};

TEST(OutputAppDiag, BootBurstDropsNothingAndSeqHasNoGap) {
  DiagRig r;
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  r.runUs(2500000, true);
  const std::vector<std::string> sta = r.port.lines("STA");
  ASSERT_GE(sta.size(), 2u) << r.port.wire.substr(0, 600);
  for (const std::string& l : sta) EXPECT_EQ(0, field(l, "dropped")) << l;
  EXPECT_EQ(0u, r.ch.droppedLines()) << r.port.wire.substr(0, 900);
  // every line that left carries the next sequence number
  long expect = 0;
  for (size_t at = r.port.wire.find('$'); at != std::string::npos; at = r.port.wire.find('$', at + 1)) {
    const size_t comma = r.port.wire.find(',', at);
    EXPECT_EQ(expect, strtol(r.port.wire.c_str() + comma + 1, nullptr, 10)) << r.port.wire.substr(at, 60);
    ++expect;
  }
  // VAL lines still start right after boot and come at the default 10 Hz
  const std::vector<std::string> val = r.port.lines("VAL");
  ASSERT_FALSE(val.empty());
  const long firstMs = strtol(val[0].c_str() + val[0].find(',') + 1, nullptr, 10);
  EXPECT_LE(firstMs, 120);  // one VAL period after boot
  EXPECT_GE(val.size(), 24u);
  // a PCA9685 that works from boot is not reported as failing while it initialises
  for (const std::string& e : r.events()) EXPECT_NE(0u, e.rfind("pca:", 0)) << e;
}

TEST(OutputAppDiag, StaReportsTheI2cBusTime) {
  DiagRig r;
  r.escDev.setAlState(8);
  r.escDev.setWatchdogOk(true);
  r.runUs(2500000, true);  // the PCA9685 is written every master frame (10 ms)
  const std::vector<std::string> sta = r.port.lines("STA");
  ASSERT_GE(sta.size(), 2u);
  const std::string& l = sta.back();
  // one 6-channel burst (~27 bytes at 400 kHz, ~0.7 ms) every 10 ms plus the MODE1 check
  // every 20 ms: about 7 % of the time, a few us per ~0.1 ms iteration
  EXPECT_GT(field(l, "i2c_us"), 0) << l;
  EXPECT_LE(field(l, "i2c_us"), field(l, "avg_us")) << l;
  EXPECT_GE(field(l, "i2c_pct"), 3) << l;
  EXPECT_LE(field(l, "i2c_pct"), 15) << l;
}

TEST(OutputAppDiag, PcaMissingFromBootReportsFailOnceThenOk) {
  DiagRig r;
  r.pcaDev.setPresent(false);
  r.runUs(500000, false);
  std::vector<std::string> ev = r.events();
  EXPECT_EQ(1, std::count(ev.begin(), ev.end(), "pca:fail")) << r.port.wire;
  EXPECT_EQ(0, std::count(ev.begin(), ev.end(), "pca:ok"));
  const std::vector<std::string> evt = r.port.lines("EVT");
  ASSERT_FALSE(evt.empty());
  EXPECT_NE(std::string::npos, evt[0].find("err=addr_nack")) << evt[0];
  r.pcaDev.setPresent(true);
  r.runUs(300000, false);
  ev = r.events();
  EXPECT_EQ(1, std::count(ev.begin(), ev.end(), "pca:fail"));
  EXPECT_EQ(1, std::count(ev.begin(), ev.end(), "pca:ok")) << r.port.wire;
}

}  // namespace

// Own main(): PlatformIO's googletest package (online) does not provide one; with the
// offline stand-in and CMake, gtest_main's is then simply not linked.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
