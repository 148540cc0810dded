#include "mpu9250.h"

namespace cc {

namespace {
const uint8_t kRegPwrMgmt2 = 0x6C;
const uint8_t kPwrClkPll = 0x01;  // wake (SLEEP=0), auto-select the gyro PLL clock
}  // namespace

void Mpu9250::begin() {
  state_ = State::Probe;
  fresh_ = false;
  last_ = I2cStatus::NotReady;
}

void Mpu9250::expected(uint8_t* r) const {
  r[0] = cfg_.sampleDiv;                        // 0x19 SMPLRT_DIV
  r[1] = (uint8_t)(cfg_.dlpf & 0x07);           // 0x1A CONFIG (FIFO off, no FSYNC)
  r[2] = (uint8_t)((cfg_.gyroFs & 0x03) << 3);  // 0x1B GYRO_CONFIG, FCHOICE_B = 00
  r[3] = (uint8_t)((cfg_.accelFs & 0x03) << 3); // 0x1C ACCEL_CONFIG
  r[4] = (uint8_t)(cfg_.accelDlpf & 0x07);      // 0x1D ACCEL_CONFIG2, ACCEL_FCHOICE_B = 0
}

I2cStatus Mpu9250::fail(I2cStatus s) {
  ++errors_;
  last_ = s;
  fresh_ = false;
  state_ = State::Backoff;
  retryAtUs_ = clock_.micros() + cfg_.retryUs;
  return s;
}

I2cStatus Mpu9250::update() {
  fresh_ = false;
  I2cStatus s;
  switch (state_) {
    case State::Idle: return I2cStatus::NotReady;
    case State::Backoff:
      if (!timeReached(clock_.micros(), retryAtUs_)) return I2cStatus::NotReady;
      state_ = State::Probe;
      s = probe();
      break;
    case State::Probe: s = probe(); break;
    case State::Configure: s = configure(); break;
    case State::Verify: s = verify(); break;
    case State::Ready:
      if (cfg_.healthInterval != 0 && ++sinceCheck_ >= cfg_.healthInterval) {
        sinceCheck_ = 0;
        // Replaces this cycle's burst (no sample this once) so the cycle stays short.
        s = checkHealth();
        if (s == I2cStatus::Ok) s = I2cStatus::NotReady;
        break;
      }
      s = readSample();
      break;
    default: s = I2cStatus::Other; break;
  }
  if (resetDetected_) {
    // The chip answers but lost its configuration: re-initialise now, no back-off.
    resetDetected_ = false;
    ++errors_;
    last_ = s;
    return s;
  }
  if (s != I2cStatus::Ok && s != I2cStatus::NotReady) return fail(s);
  last_ = s;
  return s;
}

I2cStatus Mpu9250::probe() {
  I2cStatus s = bus_.readReg8(addr_, kRegWhoAmI, &whoAmI_);
  if (s != I2cStatus::Ok) return s;
  if (!acceptedWhoAmI(whoAmI_)) return I2cStatus::BadData;
  state_ = State::Configure;
  return I2cStatus::Ok;
}

I2cStatus Mpu9250::configure() {
  // Writing every configuration register explicitly gives a known state without the
  // 100 ms H_RESET wait.
  I2cStatus s = bus_.writeReg8(addr_, kRegPwrMgmt1, kPwrClkPll);
  if (s != I2cStatus::Ok) return s;
  s = bus_.writeReg8(addr_, kRegPwrMgmt2, 0x00);  // all accel + gyro axes on
  if (s != I2cStatus::Ok) return s;
  uint8_t r[5];
  expected(r);
  s = bus_.writeRegs(addr_, kRegSmplrtDiv, r, 5);  // auto-increment 0x19..0x1D
  if (s != I2cStatus::Ok) return s;
  state_ = State::Verify;
  return I2cStatus::Ok;
}

I2cStatus Mpu9250::verify() {
  uint8_t got[5], want[5];
  expected(want);
  I2cStatus s = bus_.readRegs(addr_, kRegSmplrtDiv, got, 5);
  if (s != I2cStatus::Ok) return s;
  for (uint8_t i = 0; i < 5; ++i) {
    if (got[i] != want[i]) return I2cStatus::BadData;
  }
  uint8_t pwr = 0;
  s = bus_.readReg8(addr_, kRegPwrMgmt1, &pwr);
  if (s != I2cStatus::Ok) return s;
  if (pwr & 0x40) return I2cStatus::BadData;  // still asleep
  sinceCheck_ = 0;
  state_ = State::Ready;
  return I2cStatus::Ok;
}

I2cStatus Mpu9250::checkHealth() {
  // CONFIG, GYRO_CONFIG, ACCEL_CONFIG are 0x00 after a reset; ours are not (DLPF on).
  uint8_t got[3], want[5];
  expected(want);
  I2cStatus s = bus_.readRegs(addr_, kRegConfig, got, 3);
  if (s != I2cStatus::Ok) return s;
  for (uint8_t i = 0; i < 3; ++i) {
    if (got[i] != want[i + 1]) {
      ++reinits_;
      resetDetected_ = true;
      state_ = State::Probe;
      return I2cStatus::BadData;
    }
  }
  return I2cStatus::Ok;
}

I2cStatus Mpu9250::readSample() {
  uint8_t b[14];
  I2cStatus s = bus_.readRegs(addr_, kRegAccelXoutH, b, 14);
  if (s != I2cStatus::Ok) return s;
  return takeSample(b);
}

I2cStatus Mpu9250::takeSample(const uint8_t* b) {
  // A bus line stuck at 0 or 1 for the whole burst is not a measurement.
  bool all00 = true, allFF = true;
  for (uint8_t i = 0; i < 14; ++i) {
    if (b[i] != 0x00) all00 = false;
    if (b[i] != 0xFF) allFF = false;
  }
  if (all00 || allFF) return I2cStatus::BadData;
  sample_.ax = (int16_t)((uint16_t)b[0] << 8 | b[1]);
  sample_.ay = (int16_t)((uint16_t)b[2] << 8 | b[3]);
  sample_.az = (int16_t)((uint16_t)b[4] << 8 | b[5]);
  sample_.temp = (int16_t)((uint16_t)b[6] << 8 | b[7]);
  sample_.gx = (int16_t)((uint16_t)b[8] << 8 | b[9]);
  sample_.gy = (int16_t)((uint16_t)b[10] << 8 | b[11]);
  sample_.gz = (int16_t)((uint16_t)b[12] << 8 | b[13]);
  fresh_ = true;
  return I2cStatus::Ok;
}

I2cStatus Mpu9250::finishBurst(I2cStatus s, const uint8_t* b14) {
  fresh_ = false;
  // failed meanwhile, or not run (the list ended at an earlier hung transaction)
  if (state_ != State::Ready || s == I2cStatus::NotReady) return I2cStatus::NotReady;
  ++sinceCheck_;
  if (s == I2cStatus::Ok) s = takeSample(b14);
  if (s != I2cStatus::Ok) return fail(s);
  last_ = s;
  return s;
}

}  // namespace cc
