// AS5600 12-bit magnetic angle sensor, optionally behind a TCA9548A channel.
//
// Multi-turn accumulation: every good read adds the wrap-aware step from the last good
// raw angle. A failed or implausible read never moves the accumulated value (the seed's
// library turned a failed read into 4095, i.e. a jump of up to a full turn); it is held
// and flagged, and the next good read continues from the last good raw angle.
//
// Bus cost: the chip does not auto-increment past the RAW ANGLE pair when a read starts
// at its high byte, so once the pointer is anchored at 0x0C a plain 2-byte read (no
// register write, no repeated start) returns the angle. The driver re-anchors after any
// error or any read of another register.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "i2c_bus.h"
#include "tca9548a.h"

namespace cc {

class As5600 {
 public:
  static const uint8_t kAddress = 0x36;
  static const uint8_t kRegStatus = 0x0B;
  static const uint8_t kRegRawAngle = 0x0C;
  static const uint8_t kRegAgc = 0x1A;
  static const uint8_t kStatusMd = 0x20;  // magnet detected
  static const uint8_t kStatusMl = 0x10;  // too weak (AGC at max gain)
  static const uint8_t kStatusMh = 0x08;  // too strong (AGC at min gain)
  static const uint16_t kCountsPerTurn = 4096;

  // Values match the PDO's encN_magnet BIT2 field.
  enum class Magnet : uint8_t { Ok = 0, TooWeak = 1, TooStrong = 2, NotDetected = 3 };

  struct Config {
    uint8_t statusInterval;  // read STATUS with the angle every N updates (0 = never)
    uint8_t statusPhase;     // offset so several encoders don't all pay on one cycle
    uint16_t maxStep;        // counts; a bigger step needs a second agreeing read (0 = off)
    uint32_t retryUs;        // after a failure, leave the bus alone this long
  };
  static Config defaultConfig() {
    Config c;
    c.statusInterval = 8;
    c.statusPhase = 0;
    c.maxStep = 512;
    c.retryUs = 5000;
    return c;
  }

  // mux may be null (sensor on the upstream bus).
  As5600(I2cBus& bus, const Clock& clock, Tca9548a* mux = 0, uint8_t channel = 0,
         const Config& config = defaultConfig())
      : bus_(bus),
        clock_(clock),
        mux_(mux),
        channel_(channel),
        cfg_(config),
        statusIn_(config.statusInterval
                      ? (uint8_t)((config.statusInterval - config.statusPhase % config.statusInterval) %
                                  config.statusInterval)
                      : 0) {}

  // One bounded read cycle: [mux select] + angle (+ status every statusInterval).
  // Returns Ok on a good read, NotReady while backing off after a failure (value held),
  // or the failure status.
  I2cStatus update();
  // Split phase (background transfer lists move the bytes; up to two reads may be
  // planned before the first is finished): planRead() gives the read the next update()
  // would make after its mux select (*reg = the register written first, or
  // kNoPointerWrite for the plain 2-byte read; *len bytes; *kind for the finish) and
  // counts it, false while backing off or while the mux is (update() then handles it).
  // The pointer state is tracked at plan time, so a read planned behind a STATUS read
  // anchors the pointer again. finishPlannedRead() is that update() with the select's
  // and the read's status and the bytes read; a read planned before a failure that is
  // finished after it is dropped (NotReady), as its data came from a faulted chip.
  static const uint8_t kNoPointerWrite = 0xFF;
  bool planRead(uint8_t* reg, uint8_t* len, uint8_t* kind);
  I2cStatus finishPlannedRead(uint8_t kind, I2cStatus selectStatus, I2cStatus readStatus,
                              const uint8_t* b);
  uint8_t channel() const { return channel_; }
  bool backingOff() const { return backingOff_; }  // waiting to retry: update() returns at once

  // AGC + MAGNITUDE (+ STATUS) in one burst; for diagnostics, not every cycle.
  I2cStatus readDiagnostics();

  bool valid() const { return haveReading_; }   // at least one good read since begin
  bool ok() const { return ok_; }               // the last update succeeded
  uint16_t rawAngle() const { return lastRaw_; }
  int32_t accumulated() const { return accum_; }  // counts, starts at the first raw angle
  float angleRad() const;                         // accumulated() in rad (not "radians": Arduino.h macro)
  Magnet magnet() const { return magnet_; }
  uint8_t status() const { return status_; }
  uint8_t agc() const { return agc_; }
  uint16_t magnitude() const { return magnitude_; }
  I2cStatus lastStatus() const { return last_; }
  uint16_t errors() const { return errors_; }
  // Forget history (e.g. after re-initialising sensors): the next read starts afresh.
  void reset();

  static Magnet magnetFromStatus(uint8_t status);

 private:
  I2cStatus fail(I2cStatus s);
  I2cStatus accept(uint16_t raw);
  I2cStatus afterRead(uint8_t kind, const uint8_t* b);
  enum : uint8_t { kReadStatus, kReadPlain, kReadAnchor, kReadNone };
  static int16_t wrapStep(uint16_t from, uint16_t to);
  bool statusDue();

  I2cBus& bus_;
  const Clock& clock_;
  Tca9548a* mux_;
  uint8_t channel_;
  Config cfg_;

  int32_t accum_ = 0;
  uint16_t lastRaw_ = 0;
  uint16_t pendingRaw_ = 0;
  uint16_t magnitude_ = 0;
  uint16_t errors_ = 0;
  uint8_t status_ = 0;
  uint8_t agc_ = 0;
  uint8_t statusIn_;  // updates until the next STATUS read
  uint32_t retryAtUs_ = 0;
  uint8_t gen_ = 0;  // counts fail()s; a planned read carries it, one from before is dropped
  Magnet magnet_ = Magnet::NotDetected;
  I2cStatus last_ = I2cStatus::NotReady;
  bool haveReading_ = false;
  bool havePending_ = false;
  bool pointerAnchored_ = false;
  bool haveStatus_ = false;
  bool backingOff_ = false;
  bool ok_ = false;
};

}  // namespace cc
