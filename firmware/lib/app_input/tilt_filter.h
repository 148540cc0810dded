// Tilt (pitch) estimators for the input slave.
//
// ComplementaryTilt: integrates the gyro rate and pulls slowly towards the accelerometer
//   pitch, tilt += dt * rate; tilt += k * (accel - tilt) with k = dt / (tau + dt).
//   Gyro noise/bias are low-passed away with time constant tau, accelerometer noise and
//   linear accelerations are high-passed away, and the estimate has (nearly) no lag.
//   k is evaluated without a division (soft-float on the AVR) as x (1 - x (1 - x)),
//   x = dt / tau, the series of x / (1 + x) (relative error x^3: 1e-8 at the slave's
//   ~1 ms); above x = 1/16 (long sample gaps) it divides.
//   Split form for the slave: predict() every gyro sample, correct() with the pitch of
//   the accelerometer vector averaged over kCorrectEvery samples and their summed dt
//   (the accelerometer path is low-passed with tau anyway: (1 - k(dt))^4 and
//   1 - k(4 dt) differ by O(x^2), 6e-5 at 4 ms).
// MovingAverageTilt: the seed's 32-sample moving average of the accelerometer pitch
//   (build option CC_TILT_FILTER_MA32); group delay 15.5 samples.
#pragma once
#include <stdint.h>

namespace cc {

class ComplementaryTilt {
 public:
  explicit ComplementaryTilt(float tauS = 0.5f) : tau_(tauS), invTau_(1.0f / tauS) {}
  static const uint8_t kCorrectShift = 2;
  static const uint8_t kCorrectEvery = 1u << kCorrectShift;
  void reset() { init_ = false; }
  // accelDeg: accelerometer pitch; rateDps: gyro rate about the pitch axis; dt in s.
  float update(float accelDeg, float rateDps, float dtS) {
    if (restarts(dtS)) {
      start(accelDeg);
      return est_;
    }
    predict(rateDps, dtS);
    correct(accelDeg, dtS);
    return est_;
  }
  // First sample or a long gap (sensor outage): restart from the accelerometer.
  bool restarts(float dtS) const { return !init_ || dtS <= 0.0f || dtS > 0.5f; }
  void start(float accelDeg) {
    est_ = accelDeg;
    init_ = true;
  }
  void predict(float rateDps, float dtS) { est_ += rateDps * dtS; }
  void correct(float accelDeg, float dtS) {
    const float x = dtS * invTau_;
    const float k = x < 0.0625f ? x * (1.0f - x * (1.0f - x)) : dtS / (tau_ + dtS);
    est_ += k * (accelDeg - est_);
  }
  float value() const { return est_; }

 private:
  float tau_;
  float invTau_;
  float est_ = 0.0f;
  bool init_ = false;
};

template <uint8_t N>
class MovingAverage {
 public:
  void reset() {
    count_ = 0;
    head_ = 0;
    sum_ = 0.0f;
  }
  float update(float v) {
    if (count_ == N) {
      sum_ -= buf_[head_];
    } else {
      ++count_;
    }
    buf_[head_] = v;
    sum_ += v;
    head_ = (uint8_t)((head_ + 1u) % N);
    // Re-sum once per wrap so float rounding in the running sum cannot drift.
    if (head_ == 0 && count_ == N) {
      float s = 0.0f;
      for (uint8_t i = 0; i < N; ++i) s += buf_[i];
      sum_ = s;
    }
    return sum_ / (float)count_;
  }

 private:
  float buf_[N];
  float sum_ = 0.0f;
  uint8_t count_ = 0;
  uint8_t head_ = 0;
};

class MovingAverageTilt {
 public:
  static const uint8_t kCorrectShift = 0;
  static const uint8_t kCorrectEvery = 1;  // every sample's pitch into the average
  void reset() {
    ma_.reset();
    init_ = false;
  }
  float update(float accelDeg, float rateDps, float dtS) {
    (void)rateDps;
    (void)dtS;
    return est_ = ma_.update(accelDeg);
  }
  bool restarts(float dtS) const {
    (void)dtS;
    return !init_;
  }
  void start(float accelDeg) {
    init_ = true;
    est_ = ma_.update(accelDeg);
  }
  void predict(float rateDps, float dtS) {
    (void)rateDps;
    (void)dtS;
  }
  void correct(float accelDeg, float dtS) {
    (void)dtS;
    est_ = ma_.update(accelDeg);
  }
  float value() const { return est_; }

 private:
  MovingAverage<32> ma_;
  float est_ = 0.0f;
  bool init_ = false;
};

// The published ToF range. The MA-32 build carries the seed sketch's sensor processing:
// each completed range goes through a 32-sample moving average, as the tilt does; the
// default build publishes the range itself.
class AveragedRange {
 public:
  float update(uint16_t mm) { return ma_.update((float)mm); }

 private:
  MovingAverage<32> ma_;
};

class PlainRange {
 public:
  float update(uint16_t mm) { return (float)mm; }
};

#if defined(CC_TILT_FILTER_MA32)
typedef MovingAverageTilt TiltFilter;
typedef AveragedRange RangeFilter;
#define CC_TILT_FILTER_NAME "ma32"
#else
typedef ComplementaryTilt TiltFilter;
typedef PlainRange RangeFilter;
#define CC_TILT_FILTER_NAME "complementary"
#endif

}  // namespace cc
