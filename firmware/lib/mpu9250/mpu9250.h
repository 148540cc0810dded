// MPU-9250 accelerometer + gyro (the magnetometer is not used). Also accepts the
// MPU-6500-die clones that answer WHO_AM_I 0x70 / 0x73.
//
// Init is a short state machine (probe, configure, verify by read-back); update() is one
// 14-byte burst (accel, temperature, gyro). A brown-out/reset chip keeps streaming data,
// but at power-on full scales and without our DLPF, so every healthInterval updates
// CONFIG..ACCEL_CONFIG are read back instead of the burst (142.5 us instead of 390 us at
// 400 kHz; that update delivers no sample) and a mismatch re-initialises the chip at once.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "i2c_bus.h"

namespace cc {

struct ImuSample {
  int16_t ax, ay, az;  // raw counts, accelLsbPerG() per g
  int16_t temp;        // raw
  int16_t gx, gy, gz;  // raw counts, gyroLsbPerDps() per deg/s
};

class Mpu9250 {
 public:
  static const uint8_t kDefaultAddress = 0x68;
  static const uint8_t kRegSmplrtDiv = 0x19;
  static const uint8_t kRegConfig = 0x1A;
  static const uint8_t kRegAccelXoutH = 0x3B;
  static const uint8_t kRegPwrMgmt1 = 0x6B;
  static const uint8_t kRegWhoAmI = 0x75;

  enum class State : uint8_t { Idle, Probe, Configure, Verify, Ready, Backoff };

  struct Config {
    uint8_t dlpf;        // CONFIG DLPF_CFG 0..6 (3 = 41 Hz gyro)
    uint8_t accelDlpf;   // ACCEL_CONFIG2 A_DLPFCFG 0..7 (3 = 41 Hz)
    uint8_t gyroFs;      // 0..3: +-250/500/1000/2000 dps
    uint8_t accelFs;     // 0..3: +-2/4/8/16 g
    uint8_t sampleDiv;   // SMPLRT_DIV: 1 kHz / (1 + div) with the DLPF on
    uint16_t healthInterval;  // updates between configuration checks (0 = never)
    uint32_t retryUs;
  };
  static Config defaultConfig() {
    Config c;
    c.dlpf = 3;
    c.accelDlpf = 3;
    c.gyroFs = 1;
    c.accelFs = 1;
    c.sampleDiv = 0;
    c.healthInterval = 50;
    c.retryUs = 10000;
    return c;
  }

  Mpu9250(I2cBus& bus, const Clock& clock, uint8_t address = kDefaultAddress,
          const Config& config = defaultConfig())
      : bus_(bus), clock_(clock), addr_(address), cfg_(config) {}

  void begin();
  // Bounded: one init step, one burst read, or (every healthInterval) a 3-byte
  // configuration check. Ok = a new sample (when ready) or init progress; NotReady = no
  // sample this call (health check, backing off after a fault). Check fresh().
  I2cStatus update();
  // Split phase (the burst moved by a background transfer list): burstDue() = the next
  // update() would be exactly the 14-byte burst from kRegAccelXoutH; finishBurst() is
  // that update() with the burst's status and bytes.
  bool burstDue() const {
    return state_ == State::Ready &&
           (cfg_.healthInterval == 0 || sinceCheck_ + 1u < cfg_.healthInterval);
  }
  I2cStatus finishBurst(I2cStatus s, const uint8_t* b14);

  State state() const { return state_; }
  bool ready() const { return state_ == State::Ready; }
  bool fresh() const { return fresh_; }       // the last update produced a sample
  const ImuSample& sample() const { return sample_; }
  uint8_t whoAmI() const { return whoAmI_; }
  float accelLsbPerG() const { return (float)(16384 >> cfg_.accelFs); }
  float gyroLsbPerDps() const { return 131.0f / (float)(1 << cfg_.gyroFs); }

  I2cStatus lastStatus() const { return last_; }
  uint16_t errors() const { return errors_; }
  uint16_t reinits() const { return reinits_; }  // resets detected by the health check
  static bool acceptedWhoAmI(uint8_t v) { return v == 0x71 || v == 0x73 || v == 0x70; }

 private:
  I2cStatus fail(I2cStatus s);
  I2cStatus probe();
  I2cStatus configure();
  I2cStatus verify();
  I2cStatus readSample();
  I2cStatus takeSample(const uint8_t* b14);
  I2cStatus checkHealth();
  void expected(uint8_t* regs5) const;  // SMPLRT_DIV..ACCEL_CONFIG2 as configured

  I2cBus& bus_;
  const Clock& clock_;
  uint8_t addr_;
  Config cfg_;
  State state_ = State::Idle;
  ImuSample sample_ = {0, 0, 0, 0, 0, 0, 0};
  I2cStatus last_ = I2cStatus::NotReady;
  uint32_t retryAtUs_ = 0;
  uint16_t sinceCheck_ = 0;
  uint16_t errors_ = 0;
  uint16_t reinits_ = 0;
  uint8_t whoAmI_ = 0;
  bool fresh_ = false;
  bool resetDetected_ = false;
};

}  // namespace cc
