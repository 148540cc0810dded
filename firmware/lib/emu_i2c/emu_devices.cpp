// Host-only (never built into a firmware image).
#if !defined(ARDUINO)
#include "emu_devices.h"

#include <string.h>

namespace emu {

// ---- RegisterDevice ----------------------------------------------------------------------

bool RegisterDevice::onWrite(uint8_t byte, bool first) {
  if (first) {
    ptr_ = byte;
    return true;
  }
  bool ack = writeReg(ptr_, byte);
  ptr_ = nextAfterWrite(ptr_);
  return ack;
}

uint8_t RegisterDevice::onRead() {
  uint8_t v = readReg(ptr_);
  ptr_ = nextAfterRead(ptr_);
  return v;
}

// ---- TCA9548A ----------------------------------------------------------------------------

void EmuTca9548a::onStart(bool read, uint64_t nowNs) {
  (void)read;
  (void)nowNs;
  havePending_ = false;
}

bool EmuTca9548a::onWrite(uint8_t byte, bool first) {
  (void)first;
  pending_ = byte;  // every byte is a control byte; the last one wins
  havePending_ = true;
  return true;
}

void EmuTca9548a::onStop() {
  if (havePending_) {  // the new mask takes effect at STOP
    mask_ = pending_;
    ++maskWrites_;
    havePending_ = false;
  }
}

// ---- AS5600 ------------------------------------------------------------------------------

void EmuAs5600::powerOnReset() {
  memset(regs_, 0, sizeof(regs_));
  ptr_ = 0;  // a power-cycled chip's pointer is back at ZMCO
  reading_ = false;
  wrotePointer_ = false;
}

void EmuAs5600::onStart(bool read, uint64_t nowNs) {
  (void)nowNs;
  if (read) {
    if (!wrotePointer_) ++pointerless_;
    readStart_ = ptr_;
    reading_ = true;
  } else {
    wrotePointer_ = true;
  }
}

void EmuAs5600::onStop() {
  reading_ = false;
  wrotePointer_ = false;
}

uint8_t EmuAs5600::nextAfterRead(uint8_t reg) {
  // ANGLE, RAW ANGLE, MAGNITUDE: a read that starts at the high byte does not
  // auto-increment past the pair, so the next read needs no pointer write.
  if (reading_ && special(readStart_)) {
    return reg == readStart_ ? (uint8_t)(readStart_ + 1) : readStart_;
  }
  return (uint8_t)(reg + 1);
}

bool EmuAs5600::writeReg(uint8_t reg, uint8_t value) {
  if (reg >= 0x01 && reg <= 0x08) {  // ZPOS, MPOS, MANG, CONF
    regs_[reg] = value;
    return true;
  }
  return reg == 0xFF;  // BURN acknowledged (not modelled); invalid addresses NACK
}

uint8_t EmuAs5600::readReg(uint8_t reg) {
  switch (reg) {
    case 0x0B: return status_;
    case 0x0C:
    case 0x0E: return (uint8_t)(raw_ >> 8);
    case 0x0D:
    case 0x0F: return (uint8_t)(raw_ & 0xFF);
    case 0x1A: return agc_;
    case 0x1B: return (uint8_t)(magnitude_ >> 8);
    case 0x1C: return (uint8_t)(magnitude_ & 0xFF);
    default: return reg < sizeof(regs_) ? regs_[reg] : 0;  // invalid address reads 0
  }
}

// ---- VL53L0X -----------------------------------------------------------------------------

namespace {
uint8_t pageIndex(uint8_t page) {
  switch (page) {
    case 1: return 1;
    case 6: return 2;
    case 7: return 3;
    default: return 0;
  }
}
}  // namespace

uint8_t* EmuVl53l0x::bank(uint8_t page) { return pages_[pageIndex(page)]; }
const uint8_t* EmuVl53l0x::bank(uint8_t page) const { return pages_[pageIndex(page)]; }

void EmuVl53l0x::powerOnReset() {
  memset(pages_, 0, sizeof(pages_));
  page_ = 0;
  ptr_ = 0;
  uint8_t* p0 = pages_[0];
  p0[0xC0] = 0xEE;  // model id
  p0[0xC1] = 0xAA;  // model type
  p0[0xC2] = 0x10;  // revision
  p0[0x84] = 0x11;  // GPIO_HV_MUX_ACTIVE_HIGH (active high after reset)
  for (uint8_t i = 0; i < 6; ++i) p0[0xB0 + i] = 0xFF;  // NVM reference SPAD map
  op_ = Op::None;
  spadPending_ = false;
  vhvDone_ = false;
  phaseDone_ = false;
  continuous_ = false;
  stopVarWrites_ = 0;
}

void EmuVl53l0x::onStart(bool read, uint64_t nowNs) {
  (void)read;
  tick(nowNs);
}

bool EmuVl53l0x::onWrite(uint8_t byte, bool first) {
  if (first) {
    ptr_ = byte;
    return true;
  }
  writeReg(ptr_, byte);
  ++ptr_;
  return true;
}

uint8_t EmuVl53l0x::onRead() {
  uint8_t v = readReg(ptr_);
  ++ptr_;
  return v;
}

void EmuVl53l0x::writeReg(uint8_t r, uint8_t v) {
  if (r == 0xFF) {  // page select is global
    page_ = v;
    return;
  }
  uint8_t* b = bank(page_);
  uint8_t idx = pageIndex(page_);
  if (idx == 0 && r == 0x00) {  // SYSRANGE_START
    b[r] = v;
    if (v == 0x00 || (v == 0x01 && continuous_)) {  // stop (0x01 stops back-to-back)
      op_ = Op::None;
      continuous_ = false;
      b[r] = 0x00;
      return;
    }
    uint64_t dur = (uint64_t)budgetUs() * 1000u;
    ++starts_;
    if (v & 0x06) {  // back-to-back (0x02) or timed (0x04) continuous ranging
      op_ = Op::Continuous;
      continuous_ = true;
    } else if (v & 0x01) {
      b[r] = (uint8_t)(v & ~0x01);  // start bit self-clears
      if (v & 0x40) {
        op_ = Op::Vhv;
        dur = (uint64_t)calUs_ * 1000u;
      } else if (b[0x01] == 0x02) {
        op_ = Op::Phase;
        dur = (uint64_t)calUs_ * 1000u;
      } else {
        op_ = Op::Single;
      }
      if (calHangs_ && (op_ == Op::Vhv || op_ == Op::Phase)) dur = ~(uint64_t)0 / 2;
    }
    doneAtNs_ = nowNs_ + dur;
    return;
  }
  if (idx == 0 && r == 0x0B) {  // SYSTEM_INTERRUPT_CLEAR
    if (v & 0x01) {
      if (b[0x13]) ++clears_;
      b[0x13] = 0x00;
    }
    return;
  }
  if (idx == 1 && r == 0x91 && v == stopVar_) ++stopVarWrites_;
  if (idx == 3 && r == 0x83 && v == 0x00 && b[0x94] == 0x6B) {
    spadPending_ = true;  // NVM read of the SPAD info has been requested
    spadReadyAtNs_ = nowNs_ + (uint64_t)spadDelayUs_ * 1000u;
  }
  b[r] = v;
}

uint8_t EmuVl53l0x::readReg(uint8_t r) {
  if (r == 0xFF) return page_;
  uint8_t idx = pageIndex(page_);
  if (idx == 1 && r == 0x91) return stopVar_;
  if (idx == 3 && r == 0x83) {
    if (spadPending_ && nowNs_ >= spadReadyAtNs_) return 0x10;
    return bank(page_)[r];
  }
  if (idx == 3 && r == 0x92) return spadInfo_;
  return bank(page_)[r];
}

void EmuVl53l0x::complete() {
  uint8_t* p0 = pages_[0];
  p0[0x13] = 0x04;  // new sample ready
  switch (op_) {
    case Op::Vhv: vhvDone_ = true; op_ = Op::None; break;
    case Op::Phase: phaseDone_ = true; op_ = Op::None; break;
    case Op::Single:
    case Op::Continuous: {
      // A sensor that skipped reference calibration reports a phase failure (4).
      uint8_t status = (vhvDone_ && phaseDone_) ? 11 : 4;
      p0[0x14] = (uint8_t)(status << 3);
      p0[0x1E] = (uint8_t)(distance_ >> 8);
      p0[0x1F] = (uint8_t)(distance_ & 0xFF);
      ++measurements_;
      if (op_ == Op::Single) op_ = Op::None;
      break;
    }
    default: break;
  }
}

void EmuVl53l0x::tick(uint64_t nowNs) {
  nowNs_ = nowNs;
  if (op_ == Op::None || nowNs < doneAtNs_) return;
  Op was = op_;
  complete();
  if (was == Op::Continuous) {
    const uint64_t period = (uint64_t)budgetUs() * 1000u;
    doneAtNs_ += period;
    if (doneAtNs_ <= nowNs) doneAtNs_ = nowNs + period;
  }
}

namespace {
// One macro period in ns for a VCSEL period register value ((v + 1) * 2 PCLKs).
uint32_t macroPeriodNs(uint8_t vcselReg) {
  const uint32_t pclks = ((uint32_t)vcselReg + 1u) * 2u;
  return (2304u * pclks * 1655u + 500u) / 1000u;
}
// Step timeout registers hold (LSB << MSB) + 1 macro periods.
uint32_t timeoutMclks(const uint8_t* hiLo) {
  return ((uint32_t)hiLo[1] << (hiLo[0] & 0x1Fu)) + 1u;
}
uint32_t mclksUs(uint32_t mclks, uint8_t vcselReg) {
  return (uint32_t)(((uint64_t)mclks * macroPeriodNs(vcselReg) + 500u) / 1000u);
}
}  // namespace

uint32_t EmuVl53l0x::budgetUs() const {
  const uint8_t* p0 = pages_[0];
  const uint8_t seq = p0[0x01];
  if (!budgetFromRegisters_ || !(seq & 0x80) || (p0[0x71] == 0 && p0[0x72] == 0)) return measureUs_;
  // Overheads of ST's API (us): start, end, MSRC, TCC, DSS, pre-range, final range. The
  // start overhead is SetMeasurementTimingBudget's (1320; its getter uses 1910), so the
  // period is the budget the driver asked for.
  uint32_t us = 1320u + 960u;
  const uint32_t msrc = mclksUs((uint32_t)p0[0x46] + 1u, p0[0x50]);
  const uint32_t preMclks = timeoutMclks(&p0[0x51]);
  uint32_t finalMclks = timeoutMclks(&p0[0x71]);
  if (seq & 0x10) us += msrc + 590u;
  if (seq & 0x08) us += 2u * (msrc + 690u);
  else if (seq & 0x04) us += msrc + 660u;
  if (seq & 0x40) {
    us += mclksUs(preMclks, p0[0x50]) + 660u;
    finalMclks = finalMclks > preMclks ? finalMclks - preMclks : 0;
  }
  us += mclksUs(finalMclks, p0[0x70]) + 550u;
  return us;
}

// ---- MPU9250 -----------------------------------------------------------------------------

void EmuMpu9250::powerOnReset() {
  memset(regs_, 0, sizeof(regs_));
  regs_[0x6B] = 0x01;  // PWR_MGMT_1 reset value on the MPU-9250
  ptr_ = 0;
}

namespace {
int16_t clamp16(float v) {
  if (v > 32767.0f) return 32767;
  if (v < -32768.0f) return -32768;
  return (int16_t)(v < 0 ? v - 0.5f : v + 0.5f);
}
void put16(uint8_t* p, int16_t v) {
  p[0] = (uint8_t)((uint16_t)v >> 8);
  p[1] = (uint8_t)((uint16_t)v & 0xFF);
}
}  // namespace

void EmuMpu9250::latch() {
  // Data registers are shadowed for the whole burst.
  if (regs_[0x6B] & 0x40) {  // asleep: no new data
    return;
  }
  float alsb = (float)(16384 >> ((regs_[0x1C] >> 3) & 3));
  float glsb = 131.0f / (float)(1 << ((regs_[0x1B] >> 3) & 3));
  for (int i = 0; i < 3; ++i) put16(&regs_[0x3B + 2 * i], clamp16(a_[i] * alsb));
  put16(&regs_[0x41], clamp16((25.0f - 21.0f) * 333.87f));
  for (int i = 0; i < 3; ++i) put16(&regs_[0x43 + 2 * i], clamp16(g_[i] * glsb));
}

void EmuMpu9250::onStart(bool read, uint64_t nowNs) {
  (void)nowNs;
  if (read) latch();
}

bool EmuMpu9250::writeReg(uint8_t reg, uint8_t value) {
  if (reg >= 0x80) return false;
  if (reg == 0x6B && (value & 0x80)) {  // H_RESET
    powerOnReset();
    return true;
  }
  if (reg == 0x75 || (reg >= 0x3B && reg <= 0x60)) return true;  // read-only, ignored
  regs_[reg] = value;
  return true;
}

uint8_t EmuMpu9250::readReg(uint8_t reg) {
  if (reg == 0x75) return who_;
  return regs_[reg & 0x7F];
}

// ---- PCA9685 -----------------------------------------------------------------------------

void EmuPca9685::powerOnReset() {
  memset(regs_, 0, sizeof(regs_));
  regs_[0x00] = 0x11;  // MODE1: SLEEP | ALLCALL
  regs_[0x01] = 0x04;  // MODE2: OUTDRV
  regs_[0x02] = 0xE2;
  regs_[0x03] = 0xE4;
  regs_[0x04] = 0xE8;
  regs_[0x05] = 0xE0;
  for (uint8_t ch = 0; ch < 16; ++ch) regs_[0x09 + 4 * ch] = 0x10;  // full off
  regs_[0xFD] = 0x10;
  regs_[0xFE] = 0x1E;  // PRE_SCALE: 200 Hz at 25 MHz
  ptr_ = 0;
  oscReadyNs_ = 0;
  running_ = false;
  for (uint8_t ch = 0; ch < 16; ++ch) {  // no pulses
    shownOn_[ch] = 0;
    shownOff_[ch] = 0x1000;
    changedNs_[ch] = nowNs_;
  }
}

void EmuPca9685::onStart(bool read, uint64_t nowNs) {
  (void)read;
  advance(nowNs);  // the pins as they were up to this transaction
  nowNs_ = nowNs;
}

uint64_t EmuPca9685::periodNs() const {
  return (uint64_t)(regs_[0xFE] + 1u) * 4096u * 1000000000ull / oscHz_;
}

void EmuPca9685::advance(uint64_t nowNs) {
  if (regs_[0x00] & 0x10) {  // asleep: oscillator off, no PWM periods
    running_ = false;
    return;
  }
  if (!running_) {
    running_ = true;
    nextPeriodNs_ = oscReadyNs_;  // the first period starts once the oscillator is up
  }
  const uint64_t period = periodNs();
  while (nextPeriodNs_ <= nowNs) {
    for (uint8_t ch = 0; ch < 16; ++ch) {
      const uint16_t on = onCount(ch), off = offCount(ch);
      if (on != shownOn_[ch] || off != shownOff_[ch]) {
        shownOn_[ch] = on;
        shownOff_[ch] = off;
        changedNs_[ch] = nextPeriodNs_;
      }
    }
    nextPeriodNs_ += period;
  }
}

uint16_t EmuPca9685::onCount(uint8_t ch) const {
  return (uint16_t)(regs_[0x06 + 4 * ch] | (uint16_t)(regs_[0x07 + 4 * ch] & 0x1F) << 8);
}

uint16_t EmuPca9685::offCount(uint8_t ch) const {
  return (uint16_t)(regs_[0x08 + 4 * ch] | (uint16_t)(regs_[0x09 + 4 * ch] & 0x1F) << 8);
}

bool EmuPca9685::writeReg(uint8_t reg, uint8_t value) {
  ++regWrites_[reg];
  if (reg == 0x00) {
    const uint8_t old = regs_[0x00];
    const bool wasAsleep = (old & 0x10) != 0;
    uint8_t restart = (uint8_t)(old & 0x80);
    if (value & 0x80) {  // writing 1 clears RESTART (and restarts the PWM)
      if (restart && nowNs_ < oscReadyNs_) ++earlyRestarts_;
      restart = 0;
    }
    if (!wasAsleep && (value & 0x10)) restart = 0x80;  // the PWM was running
    if (wasAsleep && !(value & 0x10)) oscReadyNs_ = nowNs_ + 500000u;  // 500 us start-up
    regs_[0x00] = (uint8_t)((value & 0x7F) | restart);
    return true;
  }
  if (reg == 0xFE) {
    if (regs_[0x00] & 0x10) regs_[0xFE] = value;  // only while asleep
    else ++prescaleIgnored_;
    return true;
  }
  if ((reg >= 0x06 && reg <= 0x45) || (reg >= 0xFA && reg <= 0xFD)) {
    if (!(regs_[0x00] & 0x10) && nowNs_ < oscReadyNs_) ++earlyWrites_;
  }
  if (reg >= 0xFA && reg <= 0xFD) {  // ALL_LED_ON/OFF: every channel's register
    for (uint8_t ch = 0; ch < 16; ++ch) regs_[0x06 + 4 * ch + (reg - 0xFA)] = value;
    return true;
  }
  if (reg < 0x46 || reg == 0xFF) regs_[reg] = value;  // 0x46..0xF9 reserved
  return true;
}

uint8_t EmuPca9685::readReg(uint8_t reg) {
  if (reg >= 0xFA && reg <= 0xFD) return 0;  // ALL_LED registers read as 0
  return regs_[reg];
}

namespace {
uint8_t pcaNext(uint8_t mode1, uint8_t reg) {
  if (!(mode1 & 0x20)) return reg;                 // AI off: the pointer stays
  if (reg == 0x45 || reg == 0xFF) return 0x00;     // wraps to MODE1
  return (uint8_t)(reg + 1);
}
}  // namespace

uint8_t EmuPca9685::nextAfterWrite(uint8_t reg) { return pcaNext(regs_[0x00], reg); }

uint8_t EmuPca9685::nextAfterRead(uint8_t reg) { return pcaNext(regs_[0x00], reg); }

void EmuPca9685::commitLog() {
  if (!log_) return;
  for (uint8_t ch = 0; ch < 16; ++ch) {
    const uint16_t on = onCount(ch), off = offCount(ch);
    if (on != loggedOn_[ch] || off != loggedOff_[ch]) {
      log_->pcaChanged(nowNs_, 'L', ch, on, off);
      loggedOn_[ch] = on;
      loggedOff_[ch] = off;
    }
  }
  if (regs_[0x00] != loggedMode1_) log_->pcaChanged(nowNs_, 'M', 0, regs_[0x00], 0);
  if (regs_[0x01] != loggedMode2_) log_->pcaChanged(nowNs_, '2', 0, regs_[0x01], 0);
  if (regs_[0xFE] != loggedPrescale_) log_->pcaChanged(nowNs_, 'P', 0, regs_[0xFE], 0);
  loggedMode1_ = regs_[0x00];
  loggedMode2_ = regs_[0x01];
  loggedPrescale_ = regs_[0xFE];
}

}  // namespace emu
#endif  // !ARDUINO
