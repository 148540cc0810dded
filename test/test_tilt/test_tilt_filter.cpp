// Tilt estimators on one recorded-style signal: complementary filter vs the seed's
// 32-sample moving average. Prints the estimate delay (lag that best aligns estimate and
// truth) and the RMS error for both, at the input slave's cycle rate and at the seed's.
//
// The "recording" is synthetic but fixed (deterministic LCG noise): a frame that tilts
// 0 -> 6 deg over 1 s, holds, then heaves +-3 deg at 0.5 Hz; accelerometer pitch with
// 0.5 deg noise and short linear-acceleration bursts; gyro with 0.2 deg/s noise and a
// 0.3 deg/s bias.
#include <gtest/gtest.h>
#include <math.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "tilt_filter.h"
#include "tilt_math.h"

namespace {

struct Recording {
  double dt;
  std::vector<float> truth, accel, gyro;
};

struct Lcg {
  uint32_t s = 12345u;
  double uniform() {
    s = s * 1664525u + 1013904223u;
    return (s >> 8) / 16777216.0;
  }
  double gauss() {  // Box-Muller
    double u1 = uniform() + 1e-12, u2 = uniform();
    return sqrt(-2.0 * log(u1)) * cos(6.283185307 * u2);
  }
};

double truthAt(double t) {
  if (t < 1.0) return 0.0;
  if (t < 2.0) return 6.0 * (t - 1.0);
  if (t < 3.0) return 6.0;
  return 6.0 + 3.0 * sin(3.14159265 * (t - 3.0));  // 0.5 Hz heave
}
double rateAt(double t) {
  if (t < 1.0) return 0.0;
  if (t < 2.0) return 6.0;
  if (t < 3.0) return 0.0;
  return 3.0 * 3.14159265 * cos(3.14159265 * (t - 3.0));
}

Recording record(double rateHz, double seconds) {
  Recording r;
  r.dt = 1.0 / rateHz;
  Lcg rng;
  const int n = (int)(seconds * rateHz);
  for (int i = 0; i < n; ++i) {
    const double t = i * r.dt;
    double a = truthAt(t) + 0.5 * rng.gauss();
    if (fmod(t, 2.7) < 0.05) a += 4.0;  // boom start/stop: linear acceleration on the accel
    r.truth.push_back((float)truthAt(t));
    r.accel.push_back((float)a);
    r.gyro.push_back((float)(rateAt(t) + 0.3 + 0.2 * rng.gauss()));
  }
  return r;
}

struct Score {
  double lagMs;
  double rmsDeg;
};

template <class F>
Score score(F& f, const Recording& r) {
  std::vector<float> est;
  for (size_t i = 0; i < r.truth.size(); ++i) est.push_back(f.update(r.accel[i], r.gyro[i], (float)r.dt));
  // Evaluate on the moving part only (after the filters settled, t >= 1 s).
  const size_t from = (size_t)(1.0 / r.dt);
  const int maxLag = (int)(1.5 / r.dt);
  Score best = {0.0, 1e9};
  for (int lag = 0; lag <= maxLag; ++lag) {
    double se = 0.0;
    size_t cnt = 0;
    for (size_t i = from + (size_t)lag; i < est.size(); ++i, ++cnt) {
      const double e = est[i] - r.truth[i - (size_t)lag];
      se += e * e;
    }
    const double rms = sqrt(se / (double)cnt);
    if (rms < best.rmsDeg) best = Score{lag * r.dt * 1000.0, rms};
  }
  // RMS against the unshifted truth is what the heave compensation actually sees.
  double se = 0.0;
  for (size_t i = from; i < est.size(); ++i) se += (est[i] - r.truth[i]) * (est[i] - r.truth[i]);
  best.rmsDeg = sqrt(se / (double)(est.size() - from));
  return best;
}

void compare(double rateHz, Score* comp, Score* ma) {
  const Recording r = record(rateHz, 8.0);
  cc::ComplementaryTilt c(0.5f);
  cc::MovingAverageTilt m;
  *comp = score(c, r);
  *ma = score(m, r);
  std::printf("[figure] tilt delay at %.0f Hz: complementary %.1f ms (rms %.2f deg), "
              "MA-32 %.1f ms (rms %.2f deg)\n",
              rateHz, comp->lagMs, comp->rmsDeg, ma->lagMs, ma->rmsDeg);
}

TEST(TiltFilter, ComplementaryHasLessDelayThanMa32AtTheSlaveRate) {
  Score c, m;
  compare(760.0, &c, &m);  // input slave sensor-cycle rate on the modelled bus
  EXPECT_LT(c.lagMs, 5.0);
  EXPECT_GT(m.lagMs, 15.0);  // 15.5 samples of group delay
  EXPECT_LT(c.lagMs, m.lagMs);
  EXPECT_LT(c.rmsDeg, m.rmsDeg);
}

TEST(TiltFilter, SeedRateMovingAverageLagsHundredsOfMs) {
  Score c, m;
  compare(20.0, &c, &m);  // the seed's loop rate (9600-baud debug print)
  EXPECT_GT(m.lagMs, 600.0);
  EXPECT_LT(c.lagMs, 100.0);
}

TEST(TiltFilter, ComplementaryStartsFromAccelAndRestartsAfterGap) {
  cc::ComplementaryTilt f(0.5f);
  EXPECT_FLOAT_EQ(5.0f, f.update(5.0f, 0.0f, 0.0f));
  EXPECT_FLOAT_EQ(9.0f, f.update(9.0f, 0.0f, 2.0f));  // 2 s without samples: restart
}

TEST(TiltFilter, MovingAverageIsExactOverItsWindow) {
  cc::MovingAverageTilt m;
  float v = 0.0f;
  for (int i = 0; i < 1000; ++i) v = m.update((float)(i % 32), 0.0f, 0.001f);
  EXPECT_NEAR(15.5f, v, 1e-4);
}

// The integer accelerometer angles against atan2 over the whole circle: within 0.005 deg
// (one accelerometer LSB at +-2 g is ~0.0035 deg).
TEST(TiltMath, Atan2MatchesLibmOverTheCircle) {
  double worst = 0.0;
  for (int k = 0; k < 3600; ++k) {
    const double a = k * M_PI / 1800.0;
    for (double r : {40.0, 1000.0, 16384.0, 32767.0}) {
      const int32_t y = (int32_t)lround(r * sin(a)), x = (int32_t)lround(r * cos(a));
      const double want = atan2((double)y, (double)x) * 180.0 / M_PI;
      double got = cc::tilt_math::atan2DegQ10(y, x) / 1024.0;
      double d = fabs(got - want);
      if (d > 180.0) d = 360.0 - d;  // +-180 is the same angle
      // small vectors: the rounding of the integer inputs, not the method
      if (r >= 1000.0) worst = std::max(worst, d);
    }
  }
  EXPECT_LT(worst, 0.005);
  EXPECT_EQ(0, cc::tilt_math::atan2DegQ10(0, 0));
  std::printf("[figure] integer atan2: worst error %.5f deg\n", worst);
}

TEST(TiltMath, PitchAndRollMatchTheFloatFormulas) {
  double worst = 0.0;
  uint32_t seed = 12345;
  for (int i = 0; i < 20000; ++i) {
    int16_t v[3];
    for (int j = 0; j < 3; ++j) {
      seed = seed * 1103515245u + 12345u;
      v[j] = (int16_t)((int32_t)(seed >> 8) % 32768 - 16384);
    }
    const double ax = v[0], ay = v[1], az = v[2];
    if (sqrt(ax * ax + ay * ay + az * az) < 8192.0) continue;  // below 0.5 g at +-2 g
    const double pitch = atan2(-ax, sqrt(ay * ay + az * az)) * 180.0 / M_PI;
    const double roll = atan2(ay, az) * 180.0 / M_PI;
    worst = std::max(worst, fabs(cc::tilt_math::pitchDegQ10(v[0], v[1], v[2]) / 1024.0 - pitch));
    double dr = fabs(cc::tilt_math::rollDegQ10(v[1], v[2]) / 1024.0 - roll);
    if (dr > 180.0) dr = 360.0 - dr;
    worst = std::max(worst, dr);
  }
  EXPECT_LT(worst, 0.005);
  EXPECT_EQ(32768u, cc::tilt_math::isqrt32(32768u * 32768u));
  EXPECT_EQ(46341u, cc::tilt_math::isqrt32(2147483647u));  // 46340.95
  EXPECT_EQ(3u, cc::tilt_math::isqrt32(11u));               // 3.32
  EXPECT_EQ(4u, cc::tilt_math::isqrt32(13u));               // 3.61
  std::printf("[figure] integer pitch / roll: worst error %.5f deg (|a| >= 0.5 g)\n", worst);
}

// The split form (predict every sample, correct every 4th with the averaged pitch) stays
// on the per-sample filter: same signal, 1 kHz, within 0.02 deg after settling.
TEST(TiltFilter, CorrectingEveryFourthSampleTracksThePerSampleFilter) {
  cc::ComplementaryTilt a(0.5f), b(0.5f);
  float worst = 0.0f, accSum = 0.0f, dtSum = 0.0f;
  int n = 0;
  for (int i = 0; i < 5000; ++i) {
    const float t = i * 0.001f;
    const float truth = 6.0f * sinf(2.0f * (float)M_PI * 0.5f * t);
    const float rate = 6.0f * 2.0f * (float)M_PI * 0.5f * cosf(2.0f * (float)M_PI * 0.5f * t);
    const float accel = truth + 0.5f * sinf(97.0f * t);
    const float dt = i == 0 ? 0.0f : 0.001f;
    a.update(accel, rate + 0.3f, dt);
    if (b.restarts(dt)) {
      b.start(accel);
      continue;
    }
    b.predict(rate + 0.3f, dt);
    accSum += accel;
    dtSum += dt;
    if (++n == cc::ComplementaryTilt::kCorrectEvery) {
      b.correct(accSum / n, dtSum);
      accSum = dtSum = 0.0f;
      n = 0;
    }
    if (i > 1000) worst = std::max(worst, fabsf(a.value() - b.value()));
  }
  EXPECT_LT(worst, 0.02f);
  std::printf("[figure] tilt: correcting every 4th sample vs every sample, worst %.4f deg\n", worst);
}

}  // namespace

// Own main(): PlatformIO's googletest package (online) does not provide one; with the
// offline stand-in and CMake, gtest_main's is then simply not linked.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
