#include "vl53l0x.h"

#include "cc_progmem.h"

namespace cc {

namespace {

// Register names as in ST's API.
const uint8_t SYSRANGE_START = 0x00;
const uint8_t SYSTEM_SEQUENCE_CONFIG = 0x01;
const uint8_t SYSTEM_INTERRUPT_CONFIG_GPIO = 0x0A;
const uint8_t SYSTEM_INTERRUPT_CLEAR = 0x0B;
const uint8_t RESULT_INTERRUPT_STATUS = 0x13;
const uint8_t RESULT_RANGE_STATUS = 0x14;
const uint8_t RESULT_RANGE_MM = 0x1E;  // RESULT_RANGE_STATUS + 10
const uint8_t FINAL_RANGE_CONFIG_MIN_COUNT_RATE_RTN_LIMIT = 0x44;
const uint8_t MSRC_CONFIG_TIMEOUT_MACROP = 0x46;
const uint8_t DYNAMIC_SPAD_NUM_REQUESTED_REF_SPAD = 0x4E;
const uint8_t DYNAMIC_SPAD_REF_EN_START_OFFSET = 0x4F;
const uint8_t PRE_RANGE_CONFIG_VCSEL_PERIOD = 0x50;
const uint8_t PRE_RANGE_CONFIG_TIMEOUT_MACROP_HI = 0x51;
const uint8_t MSRC_CONFIG_CONTROL = 0x60;
const uint8_t FINAL_RANGE_CONFIG_VCSEL_PERIOD = 0x70;
const uint8_t FINAL_RANGE_CONFIG_TIMEOUT_MACROP_HI = 0x71;
const uint8_t GPIO_HV_MUX_ACTIVE_HIGH = 0x84;
const uint8_t VHV_CONFIG_PAD_SCL_SDA_EXTSUP_HV = 0x89;
const uint8_t GLOBAL_CONFIG_SPAD_ENABLES_REF_0 = 0xB0;
const uint8_t GLOBAL_CONFIG_REF_EN_START_SELECT = 0xB6;
const uint8_t IDENTIFICATION_MODEL_ID = 0xC0;
const uint8_t kModelId = 0xEE;

// ST API overheads (us) for the timing budget.
const uint16_t kStartOverheadGet = 1910;
const uint16_t kStartOverheadSet = 1320;
const uint16_t kEndOverhead = 960;
const uint16_t kMsrcOverhead = 660;
const uint16_t kTccOverhead = 590;
const uint16_t kDssOverhead = 690;
const uint16_t kPreRangeOverhead = 660;
const uint16_t kFinalRangeOverhead = 550;
const uint32_t kMinTimingBudget = 20000;

// Time one poll() may spend running the init program (it always runs one operation; an
// operation is one transaction, or two for a read-modify-write).
const uint32_t kStepBudgetUs = 400;

// ---- the init program ---------------------------------------------------------------------
// One entry = one bus operation {op, reg, arg}. Sequences and values are ST's API
// (DataInit, StaticInit, PerformRefCalibration, StartMeasurement) as condensed by the
// well-known Arduino ports; 0xFF selects a register page.

enum Op : uint8_t {
  kW,        // write reg = arg
  kOr,       // reg |= arg (read-modify-write)
  kAnd,      // reg &= arg
  kOr2v8,    // reg |= arg when Config::io2v8
  kRd,       // slot[arg] = read reg
  kWs,       // write reg = slot[arg]
  kExpect,   // read reg, must equal arg (identity check)
  kArm,      // start the wait deadline
  kWaitNz,   // wait until reg != 0
  kWaitInt,  // wait until (reg & 0x07) != 0
  kCall,     // native step arg (see CallId)
};
enum CallId : uint8_t { kSpadCheck, kSpadRead, kSpadWrite, kBudget, kBudgetWrite, kDone };
enum Slot : uint8_t {
  kSlotStop, kSlotSpad, kSlotSeq, kSlotPreVcsel, kSlotMsrc, kSlotPreHi, kSlotPreLo,
  kSlotFinalVcsel, kSlotFinalHi, kSlotFinalLo,
};

const uint8_t kProgram[][3] CC_PROGMEM = {
    // Register page 0 and normal register access, whatever step an earlier attempt
    // stopped at (60 steps run with page 1, 6 or 7 selected, some with 0x80 = 0x01).
    {kW, 0xFF, 0x00}, {kW, 0x80, 0x00},
    // --- kStopStart: stop continuous ranging (only when ranging may still be running).
    {kW, SYSRANGE_START, 0x01}, {kW, 0xFF, 0x01}, {kW, 0x00, 0x00}, {kW, 0x91, 0x00},
    {kW, 0x00, 0x01}, {kW, 0xFF, 0x00},
    // --- kInitStart: DataInit
    {kExpect, IDENTIFICATION_MODEL_ID, kModelId},
    {kOr2v8, VHV_CONFIG_PAD_SCL_SDA_EXTSUP_HV, 0x01},  // sensor I/O at 2.8 V
    {kW, 0x88, 0x00},                                  // standard I2C mode
    {kW, 0x80, 0x01}, {kW, 0xFF, 0x01}, {kW, 0x00, 0x00},
    {kRd, 0x91, kSlotStop},  // stop variable, written back whenever ranging starts
    {kW, 0x00, 0x01}, {kW, 0xFF, 0x00}, {kW, 0x80, 0x00},
    {kOr, MSRC_CONFIG_CONTROL, 0x12},  // no MSRC / pre-range signal rate limit checks
    {kW, FINAL_RANGE_CONFIG_MIN_COUNT_RATE_RTN_LIMIT, 0x00},  // 0.25 MCPS (9.7 fixed
    {kW, FINAL_RANGE_CONFIG_MIN_COUNT_RATE_RTN_LIMIT + 1, 0x20},  // point)
    {kW, SYSTEM_SEQUENCE_CONFIG, 0xFF},
    // StaticInit: reference SPAD count and type from NVM
    {kW, 0x80, 0x01}, {kW, 0xFF, 0x01}, {kW, 0x00, 0x00}, {kW, 0xFF, 0x06},
    {kOr, 0x83, 0x04}, {kW, 0xFF, 0x07}, {kW, 0x81, 0x01}, {kW, 0x80, 0x01},
    {kW, 0x94, 0x6B}, {kW, 0x83, 0x00}, {kArm, 0, 0}, {kWaitNz, 0x83, 0},
    {kW, 0x83, 0x01}, {kRd, 0x92, kSlotSpad}, {kW, 0x81, 0x00}, {kW, 0xFF, 0x06},
    {kAnd, 0x83, (uint8_t)~0x04}, {kW, 0xFF, 0x01}, {kW, 0x00, 0x01}, {kW, 0xFF, 0x00},
    {kW, 0x80, 0x00}, {kCall, 0, kSpadCheck},
    // reference SPAD map
    {kW, 0xFF, 0x01}, {kW, DYNAMIC_SPAD_REF_EN_START_OFFSET, 0x00},
    {kW, DYNAMIC_SPAD_NUM_REQUESTED_REF_SPAD, 0x2C}, {kW, 0xFF, 0x00},
    {kW, GLOBAL_CONFIG_REF_EN_START_SELECT, 0xB4}, {kCall, 0, kSpadRead},
    {kCall, 0, kSpadWrite},
    // VL53L0X_DefaultTuningSettings
    {kW, 0xFF, 0x01}, {kW, 0x00, 0x00}, {kW, 0xFF, 0x00}, {kW, 0x09, 0x00},
    {kW, 0x10, 0x00}, {kW, 0x11, 0x00}, {kW, 0x24, 0x01}, {kW, 0x25, 0xFF},
    {kW, 0x75, 0x00}, {kW, 0xFF, 0x01}, {kW, 0x4E, 0x2C}, {kW, 0x48, 0x00},
    {kW, 0x30, 0x20}, {kW, 0xFF, 0x00}, {kW, 0x30, 0x09}, {kW, 0x54, 0x00},
    {kW, 0x31, 0x04}, {kW, 0x32, 0x03}, {kW, 0x40, 0x83}, {kW, 0x46, 0x25},
    {kW, 0x60, 0x00}, {kW, 0x27, 0x00}, {kW, 0x50, 0x06}, {kW, 0x51, 0x00},
    {kW, 0x52, 0x96}, {kW, 0x56, 0x08}, {kW, 0x57, 0x30}, {kW, 0x61, 0x00},
    {kW, 0x62, 0x00}, {kW, 0x64, 0x00}, {kW, 0x65, 0x00}, {kW, 0x66, 0xA0},
    {kW, 0xFF, 0x01}, {kW, 0x22, 0x32}, {kW, 0x47, 0x14}, {kW, 0x49, 0xFF},
    {kW, 0x4A, 0x00}, {kW, 0xFF, 0x00}, {kW, 0x7A, 0x0A}, {kW, 0x7B, 0x00},
    {kW, 0x78, 0x21}, {kW, 0xFF, 0x01}, {kW, 0x23, 0x34}, {kW, 0x42, 0x00},
    {kW, 0x44, 0xFF}, {kW, 0x45, 0x26}, {kW, 0x46, 0x05}, {kW, 0x40, 0x40},
    {kW, 0x0E, 0x06}, {kW, 0x20, 0x1A}, {kW, 0x43, 0x40}, {kW, 0xFF, 0x00},
    {kW, 0x34, 0x03}, {kW, 0x35, 0x44}, {kW, 0xFF, 0x01}, {kW, 0x31, 0x04},
    {kW, 0x4B, 0x09}, {kW, 0x4C, 0x05}, {kW, 0x4D, 0x04}, {kW, 0xFF, 0x00},
    {kW, 0x44, 0x00}, {kW, 0x45, 0x20}, {kW, 0x47, 0x08}, {kW, 0x48, 0x28},
    {kW, 0x67, 0x00}, {kW, 0x70, 0x04}, {kW, 0x71, 0x01}, {kW, 0x72, 0xFE},
    {kW, 0x76, 0x00}, {kW, 0x77, 0x00}, {kW, 0xFF, 0x01}, {kW, 0x0D, 0x01},
    {kW, 0xFF, 0x00}, {kW, 0x80, 0x01}, {kW, 0x01, 0xF8}, {kW, 0xFF, 0x01},
    {kW, 0x8E, 0x01}, {kW, 0x00, 0x01}, {kW, 0xFF, 0x00}, {kW, 0x80, 0x00},
    // GPIO: new-sample-ready interrupt, active low
    {kW, SYSTEM_INTERRUPT_CONFIG_GPIO, 0x04}, {kAnd, GPIO_HV_MUX_ACTIVE_HIGH, (uint8_t)~0x10},
    {kW, SYSTEM_INTERRUPT_CLEAR, 0x01},
    // Timing budget: read the sequence timeouts, disable MSRC + TCC, re-encode final range
    {kRd, SYSTEM_SEQUENCE_CONFIG, kSlotSeq}, {kRd, PRE_RANGE_CONFIG_VCSEL_PERIOD, kSlotPreVcsel},
    {kRd, MSRC_CONFIG_TIMEOUT_MACROP, kSlotMsrc},
    {kRd, PRE_RANGE_CONFIG_TIMEOUT_MACROP_HI, kSlotPreHi},
    {kRd, PRE_RANGE_CONFIG_TIMEOUT_MACROP_HI + 1, kSlotPreLo},
    {kRd, FINAL_RANGE_CONFIG_VCSEL_PERIOD, kSlotFinalVcsel},
    {kRd, FINAL_RANGE_CONFIG_TIMEOUT_MACROP_HI, kSlotFinalHi},
    {kRd, FINAL_RANGE_CONFIG_TIMEOUT_MACROP_HI + 1, kSlotFinalLo}, {kCall, 0, kBudget},
    {kW, SYSTEM_SEQUENCE_CONFIG, 0xE8}, {kCall, 0, kBudgetWrite},
    // PerformRefCalibration: VHV, then phase
    {kW, SYSTEM_SEQUENCE_CONFIG, 0x01}, {kW, SYSRANGE_START, 0x41}, {kArm, 0, 0},
    {kWaitInt, RESULT_INTERRUPT_STATUS, 0}, {kW, SYSTEM_INTERRUPT_CLEAR, 0x01},
    {kW, SYSRANGE_START, 0x00},
    {kW, SYSTEM_SEQUENCE_CONFIG, 0x02}, {kW, SYSRANGE_START, 0x01}, {kArm, 0, 0},
    {kWaitInt, RESULT_INTERRUPT_STATUS, 0}, {kW, SYSTEM_INTERRUPT_CLEAR, 0x01},
    {kW, SYSRANGE_START, 0x00},
    // StartMeasurement, back-to-back continuous mode
    {kW, SYSTEM_SEQUENCE_CONFIG, 0xE8}, {kW, 0x80, 0x01}, {kW, 0xFF, 0x01},
    {kW, 0x00, 0x00}, {kWs, 0x91, kSlotStop}, {kW, 0x00, 0x01}, {kW, 0xFF, 0x00},
    {kW, 0x80, 0x00}, {kW, SYSRANGE_START, 0x02}, {kCall, 0, kDone},
};
const uint8_t kStopStart = 2;
const uint8_t kInitStart = 8;
const uint8_t kProgramLength = (uint8_t)(sizeof(kProgram) / sizeof(kProgram[0]));

}  // namespace

// ---- ST timing arithmetic -------------------------------------------------------------

uint16_t Vl53l0x::decodeTimeout(uint16_t reg) {
  // (LSByte * 2^MSByte) + 1 macro periods
  return (uint16_t)(((uint16_t)(reg & 0x00FF) << (uint16_t)((reg & 0xFF00) >> 8)) + 1);
}

uint16_t Vl53l0x::encodeTimeout(uint32_t mclks) {
  if (mclks == 0) return 0;
  uint32_t ls = mclks - 1;
  uint16_t ms = 0;
  while ((ls & 0xFFFFFF00UL) > 0) {
    ls >>= 1;
    ++ms;
  }
  return (uint16_t)((ms << 8) | (ls & 0xFF));
}

uint32_t Vl53l0x::macroPeriodNs(uint8_t vcselPclks) {
  return (((uint32_t)2304 * vcselPclks * 1655) + 500) / 1000;
}

uint32_t Vl53l0x::mclksToUs(uint32_t mclks, uint8_t vcselPclks) {
  uint32_t p = macroPeriodNs(vcselPclks);
  return ((mclks * p) + (p / 2)) / 1000;
}

uint32_t Vl53l0x::usToMclks(uint32_t us, uint8_t vcselPclks) {
  uint32_t p = macroPeriodNs(vcselPclks);
  return ((us * 1000) + (p / 2)) / p;
}

// ---- plumbing ---------------------------------------------------------------------------

void Vl53l0x::begin() {
  // Every (re)start selects register page 0 first. Re-initialising a sensor that is
  // ranging stops it next (SYSRANGE_START = 0x01 in back-to-back mode stops it; on an idle
  // sensor it would start a single measurement, so that part is skipped otherwise).
  if (ranging()) stopFirst_ = true;
  pc_ = 0;
  state_ = State::Init;
  fresh_ = false;
  last_ = I2cStatus::NotReady;
}

bool Vl53l0x::takeRange(uint16_t* mm) {
  if (!fresh_) return false;
  *mm = range_;
  fresh_ = false;
  return true;
}

I2cStatus Vl53l0x::fail(I2cStatus s) {
  ++errors_;
  last_ = s;
  state_ = State::Backoff;
  retryAtUs_ = clock_.micros() + cfg_.retryUs;
  return s;
}

I2cStatus Vl53l0x::timedOut() {
  ++timeouts_;
  return fail(I2cStatus::Timeout);
}

I2cStatus Vl53l0x::poll() {
  I2cStatus s;
  switch (state_) {
    case State::Idle: return I2cStatus::NotReady;
    case State::Init: s = runInit(); break;
    case State::Ranging:
    case State::ReadStatus:
    case State::ReadRange:
    case State::ClearInt: s = stepRanging(); break;
    case State::Backoff:
      // Still faulted: lastStatus() keeps the cause; no bus traffic until the retry.
      if (!timeReached(clock_.micros(), retryAtUs_)) return I2cStatus::NotReady;
      begin();
      s = runInit();
      break;
    default: s = I2cStatus::Other; break;
  }
  return settle(s);
}

// A step's status: error counting, back-off and re-init as poll() documents.
I2cStatus Vl53l0x::settle(I2cStatus s) {
  if (softError_) {
    softError_ = false;
    ++errors_;
    last_ = s;
    return s;
  }
  if (s != I2cStatus::Ok && s != I2cStatus::NotReady && state_ != State::Backoff) {
    return fail(s);
  }
  if (state_ != State::Backoff) last_ = s;
  return s;
}

// ---- init program interpreter -------------------------------------------------------------

I2cStatus Vl53l0x::runInit() {
  const uint32_t t0 = clock_.micros();
  do {
    if (pc_ >= kProgramLength) return I2cStatus::Other;  // kDone always ends it first
    if (pc_ == kStopStart && !stopFirst_) pc_ = kInitStart;
    if (pc_ == kInitStart) stopFirst_ = false;  // stopped (or nothing to stop)
    const uint8_t op = CC_PGM_BYTE(&kProgram[pc_][0]);
    const uint8_t reg = CC_PGM_BYTE(&kProgram[pc_][1]);
    const uint8_t arg = CC_PGM_BYTE(&kProgram[pc_][2]);
    I2cStatus s = execOp(op, reg, arg);
    if (s != I2cStatus::Ok) return s;  // NotReady: waiting on the device, pc unchanged
    if (state_ != State::Init) return I2cStatus::Ok;
    ++pc_;
  } while ((uint32_t)(clock_.micros() - t0) < kStepBudgetUs);
  return I2cStatus::Ok;
}

I2cStatus Vl53l0x::execOp(uint8_t op, uint8_t reg, uint8_t arg) {
  I2cStatus s;
  uint8_t v = 0;
  switch (op) {
    case kW: return wr(reg, arg);
    case kOr2v8:
      if (!cfg_.io2v8) return I2cStatus::Ok;
      // fall through
    case kOr:
    case kAnd:
      s = rd(reg, &v);
      if (s != I2cStatus::Ok) return s;
      return wr(reg, (uint8_t)(op == kAnd ? (v & arg) : (v | arg)));
    case kRd:
      if (arg >= sizeof(slot_)) return I2cStatus::Other;
      return rd(reg, &slot_[arg]);
    case kWs:
      if (arg >= sizeof(slot_)) return I2cStatus::Other;
      return wr(reg, slot_[arg]);
    case kExpect:
      s = rd(reg, &v);
      if (s != I2cStatus::Ok) return s;
      return v == arg ? I2cStatus::Ok : I2cStatus::BadData;
    case kArm:
      deadlineUs_ = clock_.micros() + cfg_.waitTimeoutUs;
      return I2cStatus::Ok;
    case kWaitNz:
    case kWaitInt:
      s = rd(reg, &v);
      if (s != I2cStatus::Ok) return s;
      if (op == kWaitInt) v = (uint8_t)(v & 0x07);
      if (v != 0) return I2cStatus::Ok;
      if (timeReached(clock_.micros(), deadlineUs_)) return timedOut();
      return I2cStatus::NotReady;
    case kCall: return callStep(arg);
    default: return I2cStatus::Other;
  }
}

I2cStatus Vl53l0x::callStep(uint8_t id) {
  switch (id) {
    case kSpadCheck:
      stopVariable_ = slot_[kSlotStop];
      spadCount_ = (uint8_t)(slot_[kSlotSpad] & 0x7F);
      spadAperture_ = (slot_[kSlotSpad] & 0x80) != 0;
      // 0 or more than the 44 reference SPADs means the NVM read was garbage.
      return (spadCount_ == 0 || spadCount_ > 44) ? I2cStatus::BadData : I2cStatus::Ok;
    case kSpadRead:
      return bus_.readRegs(addr_, GLOBAL_CONFIG_SPAD_ENABLES_REF_0, spadMap_, 6);
    case kSpadWrite: {
      // Keep the first spadCount_ SPADs the NVM map enables, starting at 12 for aperture
      // SPADs (the first 12 are non-aperture), disable the rest.
      const uint8_t first = spadAperture_ ? 12 : 0;
      uint8_t enabled = 0;
      for (uint8_t i = 0; i < 48; ++i) {
        const uint8_t bit = (uint8_t)(1u << (i % 8));
        if (i < first || enabled == spadCount_) {
          spadMap_[i / 8] = (uint8_t)(spadMap_[i / 8] & ~bit);
        } else if (spadMap_[i / 8] & bit) {
          ++enabled;
        }
      }
      if (enabled != spadCount_) return I2cStatus::BadData;  // NVM map cannot supply them
      return bus_.writeRegs(addr_, GLOBAL_CONFIG_SPAD_ENABLES_REF_0, spadMap_, 6);
    }
    case kBudget: {
      // GetMeasurementTimingBudget with the steps as configured now, then
      // SetMeasurementTimingBudget for sequence 0xE8 (final, pre-range, DSS; no MSRC/TCC).
      const uint8_t seq = slot_[kSlotSeq];
      const uint8_t prePclks = decodeVcsel(slot_[kSlotPreVcsel]);
      const uint8_t finalPclks = decodeVcsel(slot_[kSlotFinalVcsel]);
      const uint32_t msrcUs = mclksToUs((uint32_t)slot_[kSlotMsrc] + 1, prePclks);
      const uint16_t preMclks =
          decodeTimeout((uint16_t)((uint16_t)slot_[kSlotPreHi] << 8 | slot_[kSlotPreLo]));
      const uint32_t preUs = mclksToUs(preMclks, prePclks);
      uint32_t finalMclks =
          decodeTimeout((uint16_t)((uint16_t)slot_[kSlotFinalHi] << 8 | slot_[kSlotFinalLo]));
      const bool tcc = (seq >> 4) & 1, dss = (seq >> 3) & 1, msrc = (seq >> 2) & 1;
      const bool pre = (seq >> 6) & 1, fin = (seq >> 7) & 1;
      if (pre) finalMclks -= preMclks;  // the register counts the pre-range in
      uint32_t b = kStartOverheadGet + kEndOverhead;
      if (tcc) b += msrcUs + kTccOverhead;
      if (dss) b += 2 * (msrcUs + kDssOverhead);
      else if (msrc) b += msrcUs + kMsrcOverhead;
      if (pre) b += preUs + kPreRangeOverhead;
      if (fin) b += mclksToUs(finalMclks, finalPclks) + kFinalRangeOverhead;
      budgetBeforeUs_ = b;

      uint32_t budget = cfg_.budgetUs ? cfg_.budgetUs : budgetBeforeUs_;
      if (budget < kMinTimingBudget) budget = kMinTimingBudget;
      const uint32_t used = kStartOverheadSet + kEndOverhead + 2 * (msrcUs + kDssOverhead) +
                            preUs + kPreRangeOverhead + kFinalRangeOverhead;
      if (used > budget) return I2cStatus::BadData;
      finalTimeoutReg_ = encodeTimeout(usToMclks(budget - used, finalPclks) + preMclks);
      return I2cStatus::Ok;
    }
    case kBudgetWrite: {
      uint8_t b[2] = {(uint8_t)(finalTimeoutReg_ >> 8), (uint8_t)(finalTimeoutReg_ & 0xFF)};
      return bus_.writeRegs(addr_, FINAL_RANGE_CONFIG_TIMEOUT_MACROP_HI, b, 2);
    }
    case kDone:
      ++inits_;
      lastRangeUs_ = clock_.micros();
      state_ = State::Ranging;
      return I2cStatus::Ok;
    default: return I2cStatus::Other;
  }
}

// ---- Continuous ranging -----------------------------------------------------------------

// The result is fetched over several polls (status byte, range, interrupt clear), one
// short transaction each, so that no single sensor cycle pays for all of it.
// Ranging steps, each one transaction: the bytes it moves (planStep) and what its
// result does (afterStep); poll() runs them on the bus, a transfer list via finishStep().
bool Vl53l0x::planStep(uint8_t* w, uint8_t* wlen, uint8_t* rlen) {
  switch (state_) {
    case State::Ranging: w[0] = RESULT_INTERRUPT_STATUS; *wlen = 1; *rlen = 1; break;
    case State::ReadStatus: w[0] = RESULT_RANGE_STATUS; *wlen = 1; *rlen = 1; break;
    case State::ReadRange: w[0] = RESULT_RANGE_MM; *wlen = 1; *rlen = 2; break;
    case State::ClearInt:
      w[0] = SYSTEM_INTERRUPT_CLEAR;
      w[1] = 0x01;
      *wlen = 2;
      *rlen = 0;
      break;
    default: return false;
  }
  planned_ = state_;
  return true;
}

I2cStatus Vl53l0x::stepRanging() {
  uint8_t w[2], wlen, rlen, r[2] = {0, 0};
  if (!planStep(w, &wlen, &rlen)) return I2cStatus::Other;
  planned_ = State::Idle;
  const I2cStatus s = rlen ? bus_.writeRead(addr_, w, wlen, r, rlen) : bus_.write(addr_, w, wlen);
  return afterStep(s, r);
}

I2cStatus Vl53l0x::finishStep(I2cStatus s, const uint8_t* r) {
  // failed or re-initialised meanwhile, or not run (the list ended at a hung transaction)
  if (planned_ != state_ || s == I2cStatus::NotReady) {
    planned_ = State::Idle;
    return I2cStatus::NotReady;
  }
  planned_ = State::Idle;
  return settle(afterStep(s, r));
}

I2cStatus Vl53l0x::afterStep(I2cStatus s, const uint8_t* r) {
  if (s != I2cStatus::Ok) return s;
  switch (state_) {
    case State::Ranging:
      if ((r[0] & 0x07) == 0) {
        if (timeReached(clock_.micros(), lastRangeUs_ + cfg_.rangeTimeoutUs)) return timedOut();
        return I2cStatus::NotReady;
      }
      state_ = State::ReadStatus;
      return I2cStatus::Ok;
    case State::ReadStatus:
      rangeStatus_ = (uint8_t)((r[0] & 0x78) >> 3);
      state_ = State::ReadRange;
      return I2cStatus::Ok;
    case State::ReadRange:
      pendingRange_ = (uint16_t)((uint16_t)r[0] << 8 | r[1]);
      state_ = State::ClearInt;
      return I2cStatus::Ok;
    case State::ClearInt:
      lastRangeUs_ = clock_.micros();
      state_ = State::Ranging;
      // 8190/8191 is the sensor's "no target"; anything above is a corrupted read.
      if (pendingRange_ > 8191) {
        softError_ = true;
        return I2cStatus::BadData;
      }
      range_ = pendingRange_;
      rangeValid_ = (rangeStatus_ == kRangeStatusValid);
      fresh_ = true;
      return I2cStatus::Ok;
    default:
      return I2cStatus::Other;
  }
}

}  // namespace cc
