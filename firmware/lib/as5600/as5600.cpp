#include "as5600.h"

namespace cc {

As5600::Magnet As5600::magnetFromStatus(uint8_t status) {
  if (!(status & kStatusMd)) return Magnet::NotDetected;
  if (status & kStatusMl) return Magnet::TooWeak;
  if (status & kStatusMh) return Magnet::TooStrong;
  return Magnet::Ok;
}

float As5600::angleRad() const {
  return (float)accum_ * (6.28318530718f / (float)kCountsPerTurn);
}

void As5600::reset() {
  haveReading_ = false;
  havePending_ = false;
  pointerAnchored_ = false;
  haveStatus_ = false;
  backingOff_ = false;
  accum_ = 0;
  ok_ = false;
  last_ = I2cStatus::NotReady;
}

// Counts one update: true every statusInterval-th, the first at statusPhase (a
// countdown: no division per read).
bool As5600::statusDue() {
  if (cfg_.statusInterval == 0) return false;
  if (statusIn_ != 0) {
    --statusIn_;
    return false;
  }
  statusIn_ = (uint8_t)(cfg_.statusInterval - 1u);
  return true;
}

int16_t As5600::wrapStep(uint16_t from, uint16_t to) {
  // Shortest way round a 4096-count circle: result in [-2048, 2047].
  int16_t d = (int16_t)((to - from) & 0x0FFF);
  if (d >= 2048) d = (int16_t)(d - 4096);
  return d;
}

I2cStatus As5600::fail(I2cStatus s) {
  ++errors_;
  ok_ = false;
  last_ = s;
  pointerAnchored_ = false;  // the chip may have been power-cycled (pointer back at 0)
  haveStatus_ = false;       // ... and its magnet state is unknown until re-read
  backingOff_ = true;
  retryAtUs_ = clock_.micros() + cfg_.retryUs;
  gen_ = (uint8_t)((gen_ + 1u) & 0x3Fu);
  return s;
}

I2cStatus As5600::accept(uint16_t raw) {
  if (raw > 0x0FFF) return fail(I2cStatus::BadData);  // 12-bit register: corrupt read
  if (!haveReading_) {
    accum_ = raw;
    lastRaw_ = raw;
    haveReading_ = true;
  } else {
    int16_t d = wrapStep(lastRaw_, raw);
    int16_t ad = d < 0 ? (int16_t)-d : d;
    if (cfg_.maxStep && ad > (int16_t)cfg_.maxStep) {
      // Implausible jump: accept only if a second read agrees with it (a real fast move
      // or a long outage), otherwise it was a corrupted sample.
      int16_t p = havePending_ ? wrapStep(pendingRaw_, raw) : 0;
      if (p < 0) p = (int16_t)-p;
      if (!havePending_ || p > (int16_t)cfg_.maxStep) {
        pendingRaw_ = raw;
        havePending_ = true;
        ++errors_;
        ok_ = false;
        last_ = I2cStatus::BadData;
        return last_;  // no back-off: re-read next cycle to confirm or reject
      }
    }
    accum_ += d;
    lastRaw_ = raw;
  }
  havePending_ = false;
  ok_ = true;
  last_ = I2cStatus::Ok;
  return last_;
}

I2cStatus As5600::update() {
  if (backingOff_) {
    if (!timeReached(clock_.micros(), retryAtUs_)) return I2cStatus::NotReady;
    backingOff_ = false;
  }
  if (mux_) {
    I2cStatus s = mux_->select(channel_);
    if (s != I2cStatus::Ok) return fail(s);
  }
  const bool withStatus = statusDue();

  uint8_t b[3];
  I2cStatus s;
  uint8_t kind;
  if (withStatus || !haveStatus_) {
    kind = kReadStatus;
    uint8_t reg = kRegStatus;
    s = bus_.writeRead(kAddress, &reg, 1, b, 3);
    pointerAnchored_ = false;  // read started at STATUS, pointer moved on
  } else if (pointerAnchored_) {
    kind = kReadPlain;
    s = bus_.read(kAddress, b, 2);
  } else {
    kind = kReadAnchor;
    uint8_t reg = kRegRawAngle;
    s = bus_.writeRead(kAddress, &reg, 1, b, 2);
  }
  if (s != I2cStatus::Ok) return fail(s);
  if (kind == kReadAnchor) pointerAnchored_ = true;
  return afterRead(kind, b);
}

bool As5600::planRead(uint8_t* reg, uint8_t* len, uint8_t* kind) {
  if (backingOff_) {
    if (!timeReached(clock_.micros(), retryAtUs_)) return false;
    backingOff_ = false;
  }
  if (mux_ && !mux_->canSelect()) return false;
  const bool withStatus = statusDue();
  uint8_t k;
  if (withStatus || !haveStatus_) {
    k = kReadStatus;
    *reg = kRegStatus;
    *len = 3;
    pointerAnchored_ = false;  // the read moves the pointer on: the next plan anchors
  } else if (pointerAnchored_) {
    k = kReadPlain;
    *reg = kNoPointerWrite;
    *len = 2;
  } else {
    k = kReadAnchor;
    *reg = kRegRawAngle;
    *len = 2;
    pointerAnchored_ = true;
  }
  *kind = (uint8_t)(k | (uint8_t)(gen_ << 2));
  return true;
}

I2cStatus As5600::finishPlannedRead(uint8_t planned, I2cStatus selectStatus,
                                    I2cStatus readStatus, const uint8_t* b) {
  const uint8_t kind = (uint8_t)(planned & 3u);
  if ((uint8_t)(planned >> 2) != gen_) return I2cStatus::NotReady;  // failed meanwhile
  // A transaction that did not run (the list ended at an earlier hung one): no update,
  // the pointer is unknown. One that ran and failed (a hung select included) is this
  // sensor's failure.
  if (selectStatus == I2cStatus::NotReady) {
    pointerAnchored_ = false;
    return I2cStatus::NotReady;
  }
  if (mux_) {
    mux_->noteSelect((uint8_t)(1u << channel_), selectStatus);
    if (selectStatus != I2cStatus::Ok) return fail(selectStatus);
  }
  if (readStatus == I2cStatus::NotReady) {
    pointerAnchored_ = false;
    return I2cStatus::NotReady;
  }
  if (readStatus != I2cStatus::Ok) return fail(readStatus);
  return afterRead(kind, b);
}

// What update() does with the bytes of its read (kind: STATUS + angle, plain, anchoring).
I2cStatus As5600::afterRead(uint8_t kind, const uint8_t* b) {
  uint16_t raw;
  if (kind == kReadStatus) {
    status_ = b[0];
    magnet_ = magnetFromStatus(b[0]);
    haveStatus_ = true;
    raw = (uint16_t)((uint16_t)b[1] << 8 | b[2]);
  } else {
    raw = (uint16_t)((uint16_t)b[0] << 8 | b[1]);
  }
  if (magnet_ == Magnet::NotDetected) {
    // Without a magnet the angle is noise: hold the accumulated value.
    ++errors_;
    ok_ = false;
    last_ = I2cStatus::BadData;
    return last_;
  }
  return accept(raw);
}

I2cStatus As5600::readDiagnostics() {
  if (mux_) {
    I2cStatus s = mux_->select(channel_);
    if (s != I2cStatus::Ok) return fail(s);
  }
  uint8_t b[3];
  uint8_t reg = kRegAgc;
  I2cStatus s = bus_.writeRead(kAddress, &reg, 1, b, 3);
  pointerAnchored_ = false;
  if (s != I2cStatus::Ok) return fail(s);
  uint16_t mag = (uint16_t)((uint16_t)b[1] << 8 | b[2]);
  if (mag > 0x0FFF) return fail(I2cStatus::BadData);
  agc_ = b[0];
  magnitude_ = mag;
  return I2cStatus::Ok;
}

}  // namespace cc
