// Host-only register models of the crane's I2C devices, for the native tests.
// Each models the behaviour the drivers depend on, not the sensor physics.
#pragma once
#include <stdint.h>

#include "emu_bus.h"

namespace emu {

// 8-bit register pointer device: first written byte sets the pointer, further bytes are
// written at the pointer with auto-increment, reads return from the pointer.
class RegisterDevice : public Device {
 public:
  explicit RegisterDevice(uint8_t address) : Device(address) {}
  uint8_t pointer() const { return ptr_; }

  bool onWrite(uint8_t byte, bool first) override;
  uint8_t onRead() override;

 protected:
  virtual bool writeReg(uint8_t reg, uint8_t value) = 0;  // return ACK
  virtual uint8_t readReg(uint8_t reg) = 0;
  virtual uint8_t nextAfterWrite(uint8_t reg) { return (uint8_t)(reg + 1); }
  virtual uint8_t nextAfterRead(uint8_t reg) { return (uint8_t)(reg + 1); }
  uint8_t ptr_ = 0;
};

// ---- TCA9548A --------------------------------------------------------------------------
class EmuTca9548a : public Device {
 public:
  explicit EmuTca9548a(uint8_t address = 0x70) : Device(address) {}
  uint8_t mask() const { return mask_; }           // effective channel mask
  uint32_t maskWrites() const { return maskWrites_; }

  void powerOnReset() override { mask_ = 0; pending_ = 0; havePending_ = false; }
  void onStart(bool read, uint64_t nowNs) override;
  bool onWrite(uint8_t byte, bool first) override;
  uint8_t onRead() override { return mask_; }
  void onStop() override;

 private:
  uint8_t mask_ = 0;
  uint8_t pending_ = 0;
  bool havePending_ = false;
  uint32_t maskWrites_ = 0;
};

// ---- AS5600 ------------------------------------------------------------------------------
class EmuAs5600 : public RegisterDevice {
 public:
  EmuAs5600() : RegisterDevice(0x36) { powerOnReset(); }
  void setRaw(uint16_t raw) { raw_ = (uint16_t)(raw & 0x0FFF); }
  uint16_t raw() const { return raw_; }
  void setStatus(uint8_t status) { status_ = status; }  // MD 0x20, ML 0x10, MH 0x08
  void setAgc(uint8_t agc) { agc_ = agc; }
  void setMagnitude(uint16_t m) { magnitude_ = (uint16_t)(m & 0x0FFF); }
  uint32_t pointerlessReads() const { return pointerless_; }

  void powerOnReset() override;
  void onStart(bool read, uint64_t nowNs) override;
  void onStop() override;

 protected:
  bool writeReg(uint8_t reg, uint8_t value) override;
  uint8_t readReg(uint8_t reg) override;
  uint8_t nextAfterRead(uint8_t reg) override;

 private:
  static bool special(uint8_t reg) { return reg == 0x0C || reg == 0x0E || reg == 0x1B; }
  uint8_t regs_[0x20];
  uint16_t raw_ = 0;
  uint16_t magnitude_ = 2000;
  uint8_t status_ = 0x20;  // magnet detected, in range
  uint8_t agc_ = 128;
  uint8_t readStart_ = 0;
  bool reading_ = false;
  bool wrotePointer_ = false;
  uint32_t pointerless_ = 0;
};

// ---- VL53L0X -----------------------------------------------------------------------------
// Register pages selected by 0xFF (0, 1, 6, 7 are used by ST's init). Models: model id,
// stop variable, the NVM SPAD info handshake, reference SPAD map, SYSRANGE_START (VHV /
// phase calibration, single and back-to-back ranging), interrupt status and clear,
// range results. Calibrations complete after calibrationUs; a range takes measurementUs
// (default 30 ms), or with setMeasurementUs(0) the timing budget the registers program
// (sequence steps, VCSEL periods, step timeouts, decoded with the overheads ST's API sets
// it with), as the chip does; before the registers set a final-range step, measurementUs.
class EmuVl53l0x : public Device {
 public:
  EmuVl53l0x() : Device(0x29) { powerOnReset(); }
  void setDistanceMm(uint16_t mm) { distance_ = mm; }
  void setSpadInfo(uint8_t info) { spadInfo_ = info; }
  void setMeasurementUs(uint32_t us) {
    budgetFromRegisters_ = us == 0;
    if (us) measureUs_ = us;
  }
  void setCalibrationUs(uint32_t us) { calUs_ = us; }
  void setSpadReadyDelayUs(uint32_t us) { spadDelayUs_ = us; }
  void setCalibrationHangs(bool h) { calHangs_ = h; }  // never completes (timeout path)

  uint8_t reg(uint8_t page, uint8_t r) const { return bank(page)[r]; }
  bool vhvDone() const { return vhvDone_; }
  bool phaseDone() const { return phaseDone_; }
  bool continuous() const { return continuous_; }
  uint32_t measurements() const { return measurements_; }
  uint32_t stopVarWrites() const { return stopVarWrites_; }
  uint8_t stopVariable() const { return stopVar_; }
  uint32_t starts() const { return starts_; }    // SYSRANGE_START that started something
  uint32_t clears() const { return clears_; }    // interrupt clears of a pending result
  // 0 idle, 1 single shot or calibration, 2 continuous
  uint8_t mode() const { return continuous_ ? 2 : op_ == Op::None ? 0 : 1; }
  uint32_t budgetUs() const;  // the duration of one range now

  void powerOnReset() override;
  void onStart(bool read, uint64_t nowNs) override;
  bool onWrite(uint8_t byte, bool first) override;
  uint8_t onRead() override;
  void tick(uint64_t nowNs) override;

 private:
  enum class Op : uint8_t { None, Vhv, Phase, Single, Continuous };
  uint8_t* bank(uint8_t page);
  const uint8_t* bank(uint8_t page) const;
  void writeReg(uint8_t r, uint8_t v);
  uint8_t readReg(uint8_t r);
  void complete();

  uint8_t pages_[4][256];
  uint8_t page_ = 0;
  uint8_t ptr_ = 0;
  uint64_t nowNs_ = 0;
  uint64_t doneAtNs_ = 0;
  uint64_t spadReadyAtNs_ = 0;
  Op op_ = Op::None;
  uint16_t distance_ = 150;
  uint8_t spadInfo_ = 0x85;  // 5 SPADs, aperture
  uint8_t stopVar_ = 0x3C;
  uint32_t measureUs_ = 30000;
  bool budgetFromRegisters_ = false;
  uint32_t starts_ = 0;
  uint32_t clears_ = 0;
  uint32_t calUs_ = 2000;
  uint32_t spadDelayUs_ = 300;
  bool calHangs_ = false;
  bool spadPending_ = false;
  bool vhvDone_ = false;
  bool phaseDone_ = false;
  bool continuous_ = false;
  uint32_t measurements_ = 0;
  uint32_t stopVarWrites_ = 0;
};

// ---- MPU9250 -----------------------------------------------------------------------------
class EmuMpu9250 : public RegisterDevice {
 public:
  explicit EmuMpu9250(uint8_t address = 0x68, uint8_t whoAmI = 0x71)
      : RegisterDevice(address), who_(whoAmI) {
    powerOnReset();
  }
  void setWhoAmI(uint8_t v) { who_ = v; }
  // Physical truth; converted with the currently configured full scale.
  void setAccelG(float x, float y, float z) { a_[0] = x; a_[1] = y; a_[2] = z; }
  void setGyroDps(float x, float y, float z) { g_[0] = x; g_[1] = y; g_[2] = z; }
  uint8_t reg(uint8_t r) const { return regs_[r & 0x7F]; }

  void powerOnReset() override;
  void onStart(bool read, uint64_t nowNs) override;

 protected:
  bool writeReg(uint8_t reg, uint8_t value) override;
  uint8_t readReg(uint8_t reg) override;

 private:
  void latch();
  uint8_t regs_[128];
  uint8_t who_;
  float a_[3] = {0.0f, 0.0f, 1.0f};
  float g_[3] = {0.0f, 0.0f, 0.0f};
};

// ---- PCA9685 -----------------------------------------------------------------------------
// Registers plus the output pins: the PWM runs from 500 us after wake with a period of
// (PRE_SCALE + 1) * 4096 oscillator clocks, and the pins take new LEDn_ON/OFF values only
// at the start of the next period (the datasheet updates the outputs at the end of the
// LOW cycle), so a write shows at the pin up to one period (~20 ms at 50 Hz) later.
// Register writes count from their transaction's START. Datasheet register rules: MODE1
// RESTART is set when the chip is put to SLEEP while the PWM runs and cleared by writing
// 1; PRE_SCALE is taken only in SLEEP; ALL_LED_ON/OFF write every channel and read as 0;
// auto-increment wraps from LED15_OFF_H (0x45) and from 0xFF to MODE1; reserved
// registers 0x46..0xF9 ignore writes.
class EmuPca9685 : public RegisterDevice {
 public:
  static const uint32_t kNominalOscHz = 25000000u;  // internal oscillator (datasheet)
  // Register history as the firmware wrote it: what changed at each STOP (and at a
  // reset), kinds 'L' channel (a = ON, b = OFF count incl. bit 12), 'M' MODE1, '2' MODE2,
  // 'P' PRE_SCALE (a = value), 'R' reset (registers back at power-on values).
  struct ChangeLog {
    virtual ~ChangeLog() {}
    virtual void pcaChanged(uint64_t nowNs, char kind, uint8_t ch, uint16_t a, uint16_t b) = 0;
  };

  explicit EmuPca9685(uint8_t address = 0x40) : RegisterDevice(address) {
    powerOnReset();
    for (uint8_t ch = 0; ch < 16; ++ch) {
      loggedOn_[ch] = onCount(ch);
      loggedOff_[ch] = offCount(ch);
    }
    loggedMode1_ = regs_[0x00];
    loggedMode2_ = regs_[0x01];
    loggedPrescale_ = regs_[0xFE];
  }
  // The chip lost power / saw a reset: registers back at power-on values.
  void simulateReset() {
    powerOnReset();
    ++resets_;
    if (log_) log_->pcaChanged(nowNs_, 'R', 0, 0, 0);
    commitLog();
  }
  void setChangeLog(ChangeLog* log) { log_ = log; }
  uint8_t mode1() const { return regs_[0x00]; }
  uint8_t mode2() const { return regs_[0x01]; }
  uint8_t prescale() const { return regs_[0xFE]; }
  uint16_t onCount(uint8_t ch) const;
  uint16_t offCount(uint8_t ch) const;  // incl. bit 12 = full off
  // Pulse length in ticks the registers ask of channel ch; 0 = no pulse (asleep, full
  // off / full on).
  uint16_t pulseTicks(uint8_t ch) const {
    const uint16_t on = onCount(ch), off = offCount(ch);
    if ((regs_[0x00] & 0x10) || (on & 0x1000) || (off & 0x1000)) return 0;
    return (uint16_t)((off - on) & 0x0FFF);
  }
  // Channel writes while the oscillator was still starting (< 500 us after wake).
  uint32_t earlyWrites() const { return earlyWrites_; }
  uint32_t prescaleWritesIgnored() const { return prescaleIgnored_; }
  // RESTART written while the oscillator was still starting (< 500 us after wake).
  uint32_t earlyRestarts() const { return earlyRestarts_; }
  uint32_t regWrites(uint8_t reg) const { return regWrites_[reg]; }
  uint32_t resets() const { return resets_; }

  // The output pins (call the bus's tickDevices() / idle() first to bring them up to date).
  void setOscillatorHz(uint32_t hz) { oscHz_ = hz; }
  uint64_t periodNs() const;
  bool outputRunning() const { return running_; }  // awake and the oscillator is up
  uint16_t outputOnCount(uint8_t ch) const { return shownOn_[ch]; }
  uint16_t outputOffCount(uint8_t ch) const { return shownOff_[ch]; }
  uint64_t outputChangedNs(uint8_t ch) const { return changedNs_[ch]; }  // virtual time

  void powerOnReset() override;
  void onStart(bool read, uint64_t nowNs) override;
  void onStop() override { commitLog(); }
  void tick(uint64_t nowNs) override {
    advance(nowNs);
    nowNs_ = nowNs;
  }

 protected:
  bool writeReg(uint8_t reg, uint8_t value) override;
  uint8_t readReg(uint8_t reg) override;
  uint8_t nextAfterWrite(uint8_t reg) override;
  uint8_t nextAfterRead(uint8_t reg) override;

 private:
  void advance(uint64_t nowNs);  // latch the registers at every period start up to nowNs
  void commitLog();              // report register changes since the last commit

  uint8_t regs_[256];
  uint64_t nowNs_ = 0;
  uint64_t oscReadyNs_ = 0;
  uint32_t earlyWrites_ = 0;
  uint32_t prescaleIgnored_ = 0;
  uint32_t earlyRestarts_ = 0;
  uint32_t resets_ = 0;
  uint32_t regWrites_[256] = {};
  uint32_t oscHz_ = kNominalOscHz;
  bool running_ = false;
  uint64_t nextPeriodNs_ = 0;
  uint16_t shownOn_[16];
  uint16_t shownOff_[16];
  uint64_t changedNs_[16];
  ChangeLog* log_ = 0;
  uint16_t loggedOn_[16];
  uint16_t loggedOff_[16];
  uint8_t loggedMode1_ = 0, loggedMode2_ = 0, loggedPrescale_ = 0;
};

}  // namespace emu
