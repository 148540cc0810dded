// VL53L0X time-of-flight ranging sensor: the init ST's API performs (DataInit,
// StaticInit with the default tuning settings and the NVM reference-SPAD selection,
// VHV + phase reference calibration), then continuous back-to-back ranging.
//
// The register sequences are data: a table of one-transaction operations (in flash on
// AVR) run by a small interpreter. Each poll() executes operations until kStepBudgetUs of
// time has been used (at least one), so a step is bounded at any bus clock (< 0.65 ms at
// 400 kHz, < 1.3 ms at 100 kHz) and never waits.
// Waits for the device (SPAD info ready, calibration done, range ready) are polled with
// deadlines; a missed deadline counts as a timeout and restarts the init after retryUs.
// Every (re)start, after a fault at any step or by the re-init command, first selects
// register page 0 (0xFF = 0x00, 0x80 = 0x00); re-initialising a ranging sensor then stops it.
// A missing sensor therefore costs one address-NACKed transaction per retry interval.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "i2c_bus.h"

namespace cc {

class Vl53l0x {
 public:
  static const uint8_t kDefaultAddress = 0x29;
  static const uint8_t kRangeStatusValid = 11;  // device range status of a good range

  enum class State : uint8_t {
    Idle,        // begin() not called
    Init,        // running the init program (initStep() tells where)
    Ranging,     // poll for a result
    ReadStatus,  // result ready: range status byte
    ReadRange,   // range mm
    ClearInt,    // clear interrupt
    Backoff,     // failed; restart init at retryAtUs
  };

  struct Config {
    uint32_t budgetUs;      // timing budget; 0 = keep the one StaticInit reads (~34 ms)
    uint32_t waitTimeoutUs; // SPAD info / calibration deadline
    uint32_t rangeTimeoutUs;// no range for this long while ranging = fault
    uint32_t retryUs;       // back-off before re-initialising after a fault
    bool io2v8;             // sensor I/O at 2.8 V (module boards with a regulator)
  };
  static Config defaultConfig() {
    Config c;
    c.budgetUs = 0;
    c.waitTimeoutUs = 50000;
    c.rangeTimeoutUs = 100000;
    c.retryUs = 5000;
    c.io2v8 = true;
    return c;
  }

  Vl53l0x(I2cBus& bus, const Clock& clock, uint8_t address = kDefaultAddress,
          const Config& config = defaultConfig())
      : bus_(bus), clock_(clock), addr_(address), cfg_(config) {}

  // (Re)starts the init sequence (stopping continuous ranging first if it was running);
  // poll() does the work. Also the "re-initialise sensors" command.
  void begin();
  // One bounded step. Ok = progress (or a new range when hasRange() turned true),
  // NotReady = waiting for the device or backing off after a fault (lastStatus() keeps
  // the cause), otherwise the failure status of this step (the sensor then backs off and
  // re-initialises). BadData for a single corrupt range does not re-initialise.
  I2cStatus poll();

  // Split phase for the ranging steps (a background transfer list moves the bytes):
  // planStep() gives the transaction the next poll() would make while ranging (write
  // *wlen bytes of w, a 2-byte buffer, then read *rlen bytes; false outside ranging),
  // finishStep() is that poll() with the transaction's status and the bytes read.
  bool planStep(uint8_t* w, uint8_t* wlen, uint8_t* rlen);
  I2cStatus finishStep(I2cStatus s, const uint8_t* r);
  uint8_t address() const { return addr_; }

  State state() const { return state_; }
  bool ranging() const { return state_ >= State::Ranging && state_ <= State::ClearInt; }
  // A new range arrived since the last takeRange(); returns it and clears the flag.
  bool takeRange(uint16_t* mm);
  bool hasRange() const { return fresh_; }
  uint16_t rangeMm() const { return range_; }
  bool rangeValid() const { return rangeValid_; }  // last range had device status 11
  uint8_t rangeStatus() const { return rangeStatus_; }

  uint8_t initStep() const { return pc_; }
  uint8_t stopVariable() const { return stopVariable_; }
  uint8_t spadCount() const { return spadCount_; }
  bool spadAperture() const { return spadAperture_; }
  uint32_t budgetBeforeUs() const { return budgetBeforeUs_; }  // budget read in StaticInit

  I2cStatus lastStatus() const { return last_; }
  uint16_t errors() const { return errors_; }
  uint16_t timeouts() const { return timeouts_; }
  uint16_t inits() const { return inits_; }  // completed inits

  // Timing-budget arithmetic from ST's API (exposed for tests).
  static uint16_t decodeTimeout(uint16_t reg);
  static uint16_t encodeTimeout(uint32_t mclks);
  static uint32_t macroPeriodNs(uint8_t vcselPclks);
  static uint32_t mclksToUs(uint32_t mclks, uint8_t vcselPclks);
  static uint32_t usToMclks(uint32_t us, uint8_t vcselPclks);
  static uint8_t decodeVcsel(uint8_t reg) { return (uint8_t)((reg + 1) << 1); }

 private:
  I2cStatus wr(uint8_t reg, uint8_t v) { return bus_.writeReg8(addr_, reg, v); }
  I2cStatus rd(uint8_t reg, uint8_t* v) { return bus_.readReg8(addr_, reg, v); }
  I2cStatus runInit();
  I2cStatus execOp(uint8_t op, uint8_t reg, uint8_t arg);
  I2cStatus callStep(uint8_t id);
  I2cStatus stepRanging();
  I2cStatus afterStep(I2cStatus s, const uint8_t* r);
  I2cStatus settle(I2cStatus s);
  I2cStatus fail(I2cStatus s);
  I2cStatus timedOut();

  I2cBus& bus_;
  const Clock& clock_;
  uint8_t addr_;
  Config cfg_;

  State state_ = State::Idle;
  State planned_ = State::Idle;  // the state planStep() listed a transaction for
  I2cStatus last_ = I2cStatus::NotReady;
  uint32_t deadlineUs_ = 0;
  uint32_t retryAtUs_ = 0;
  uint32_t lastRangeUs_ = 0;
  uint32_t budgetBeforeUs_ = 0;
  uint16_t range_ = 0;
  uint16_t errors_ = 0;
  uint16_t timeouts_ = 0;
  uint16_t inits_ = 0;
  uint8_t stopVariable_ = 0;
  uint8_t spadCount_ = 0;
  uint8_t rangeStatus_ = 0;
  uint8_t pc_ = 0;           // init program counter
  uint8_t slot_[10] = {};    // values read during init (stop variable, SPAD info, timeouts)
  uint8_t spadMap_[6] = {};
  uint16_t finalTimeoutReg_ = 0;
  uint16_t pendingRange_ = 0;
  bool stopFirst_ = false;   // the init starts by stopping back-to-back ranging
  bool softError_ = false;   // a bad sample: count it, keep ranging (no re-init)
  bool spadAperture_ = false;
  bool fresh_ = false;
  bool rangeValid_ = false;
};

}  // namespace cc
