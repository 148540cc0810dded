#include "input_app.h"

#include <math.h>
#include <string.h>

#include "diag_channel.h"
#include "tilt_math.h"

namespace cc {

namespace {

const float kRadPerCount = 6.28318530718f / 4096.0f;
const uint8_t kMaxDiagSkips = 12;
const uint8_t kMaxEventDefers = 32;
// health .. command_result: what changes between sets (faults, command acks)
const uint8_t kStatusOffset = CC_INPUT_SLAVE_TX_OFFSET_HEALTH;
const uint8_t kStatusLen = (uint8_t)(sizeof(cc_input_slave_tx_t) - kStatusOffset);
// cycle_us sits in that range but belongs to the set's values (filled with them)
const uint8_t kCycleUsAt = CC_INPUT_SLAVE_TX_OFFSET_CYCLE_US - kStatusOffset;

// health .. command_result of tx against what was sent, without what belongs to the
// set's values (cycle_us, the tof_fresh bit): true = a fault, recovery or command ack.
bool statusDiffers(const uint8_t* sent, const cc_input_slave_tx_t& tx) {
  const uint8_t* now = reinterpret_cast<const uint8_t*>(&tx) + kStatusOffset;
  uint16_t h;
  memcpy(&h, sent, 2);
  if ((uint16_t)((h ^ tx.health) & ~CC_INPUT_SLAVE_TX_HEALTH_TOF_FRESH_MASK) != 0) return true;
  return memcmp(sent + 2, now + 2, kCycleUsAt - 2) != 0 ||
         memcmp(sent + kCycleUsAt + 2, now + kCycleUsAt + 2, kStatusLen - kCycleUsAt - 2) != 0;
}

As5600::Config encoderConfig(uint8_t index) {
  As5600::Config c = As5600::defaultConfig();
  c.statusPhase = (uint8_t)(index * 3u);  // spread the STATUS reads over the cycles
  return c;
}

const uint16_t kOkBits[InputApp::kEncoders] = {
    CC_INPUT_SLAVE_TX_HEALTH_ENC1_OK_MASK, CC_INPUT_SLAVE_TX_HEALTH_ENC2_OK_MASK,
    CC_INPUT_SLAVE_TX_HEALTH_ENC3_OK_MASK};
const uint8_t kMagnetShift[InputApp::kEncoders] = {CC_INPUT_SLAVE_TX_HEALTH_ENC1_MAGNET_SHIFT,
                                                   CC_INPUT_SLAVE_TX_HEALTH_ENC2_MAGNET_SHIFT,
                                                   CC_INPUT_SLAVE_TX_HEALTH_ENC3_MAGNET_SHIFT};

}  // namespace

InputApp::InputApp(I2cBus& bus, I2cAsync& async, Esc& esc, NvStore& nv, const Clock& clock,
                   diag::Channel* diag, const Config& config)
    : bus_(bus, clock),
      esc_(esc),
      clock_(clock),
      diag_(diag),
      cfg_(config),
      mux_(bus_),
      enc1_(bus_, clock, &mux_, 1, encoderConfig(0)),  // TCA9548A channels 1..3, as wired
      enc2_(bus_, clock, &mux_, 2, encoderConfig(1)),
      enc3_(bus_, clock, &mux_, 3, encoderConfig(2)),
      tof_(bus_, clock),
      imu_(bus_, clock),
#if defined(CC_TILT_FILTER_MA32)
      tilt_(),
#else
      tilt_(config.tiltTauS),
#endif
      zeros_(nv),
      async_(&async) {
  enc_[0] = &enc1_;
  enc_[1] = &enc2_;
  enc_[2] = &enc3_;
  for (uint8_t i = 0; i < kEncoders; ++i) {
    encSkipped_[i] = false;
    muxMask_[i] = (uint8_t)(1u << enc_[i]->channel());
  }
  for (uint8_t k = 0; k < kSlots; ++k) slot_[k].full = false;
  memset(&tx_, 0, sizeof tx_);
  memset(&rx_, 0, sizeof rx_);
  memset(sentStatus_, 0, sizeof sentStatus_);
  for (uint8_t i = 0; i < kEncoders; ++i) {
    offset_[i] = 0;
    offsetSet_[i] = false;
  }
}

void InputApp::begin() {
  // Persisted rest-position zero; without one, the first reading is the zero (seed
  // behaviour: pose at power-up), flagged by zero_valid = 0.
  dpsPerLsb_ = 1.0f / imu_.gyroLsbPerDps();
  zeroValid_ = zeros_.load(offset_);
  for (uint8_t i = 0; i < kEncoders; ++i) offsetSet_[i] = zeroValid_;
  tof_.begin();
  imu_.begin();
  cycleStartUs_ = clock_.micros();
  lastTofPollUs_ = cycleStartUs_;
  lastPublishUs_ = cycleStartUs_;
  fillValues();
  fillStatus();
  statusPending_ = true;
}

void InputApp::reinitSensors() {
  for (uint8_t i = 0; i < kEncoders; ++i) enc_[i]->reset();
  tof_.begin();
  imu_.begin();
  tilt_.reset();
  imuHaveTime_ = false;
  accN_ = 0;
}

void InputApp::handleCommand(uint32_t now) {
  if (saving_) {
    finishSave(now);
    return;
  }
  if (!esc_.snapshot().outputsValid) return;
  if (!seqSeen_) {
    // First frame after boot: adopt the sequence number without executing, so a stale
    // command left in the master's outputs is not replayed by a slave reset.
    seqSeen_ = true;
    lastSeq_ = rx_.command_seq;
    return;
  }
  if (rx_.command_seq == lastSeq_) return;
  lastSeq_ = rx_.command_seq;
  uint8_t result = kResultOk;
  switch (rx_.command) {
    case kCmdNone:
      break;
    case kCmdZeroEncoders: {
      bool allOk = true;
      for (uint8_t i = 0; i < kEncoders; ++i) allOk = allOk && enc_[i]->valid() && enc_[i]->ok();
      if (!allOk) {
        result = kResultFailed;
        break;
      }
      int32_t off[kEncoders];
      for (uint8_t i = 0; i < kEncoders; ++i) {
        off[i] = enc_[i]->accumulated();
        offset_[i] = off[i];
        offsetSet_[i] = true;
      }
      zeros_.beginSave(off, now);  // acked once the record is written and verified
      saving_ = true;
      pendingSeq_ = lastSeq_;
      return;
    }
    case kCmdReinitSensors:
      reinitSensors();
      break;
    default:
      result = kResultUnknown;
      break;
  }
  tx_.command_ack = lastSeq_;
  tx_.command_result = result;
}

void InputApp::finishSave(uint32_t now) {
  ZeroStore::Save s = zeros_.step(now);
  if (s == ZeroStore::Save::Busy) return;
  saving_ = false;
  zeroValid_ = s == ZeroStore::Save::Ok;
  tx_.command_ack = pendingSeq_;
  tx_.command_result = zeroValid_ ? kResultOk : kResultFailed;
  if (diag_)
    diag_->event(now / 1000u, diag::Source::Eeprom, zeroValid_ ? diag::State::Ok : diag::State::Fail);
}

// One IMU sample into the tilt filter: the gyro rate every sample; the accelerometer
// correction with the vector averaged over TiltFilter::kCorrectEvery samples (integer
// sums), its pitch and roll in integer arithmetic; these are the published
// accel_pitch_deg / accel_roll_deg.
void InputApp::imuSample(uint32_t now) {
  const ImuSample& s = imu_.sample();
  rateDps_ = (float)s.gy * dpsPerLsb_;  // rotation about y = pitch rate
  const float dt = imuHaveTime_ ? (float)(uint32_t)(now - lastImuUs_) * 1e-6f : 0.0f;
  lastImuUs_ = now;
  imuHaveTime_ = true;
  if (tilt_.restarts(dt)) {
    accN_ = 0;
    accDt_ = 0.0f;
    accelAngles(s.ax, s.ay, s.az);
    tilt_.start(pitchDeg_);
  } else {
    tilt_.predict(rateDps_, dt);
    accDt_ += dt;
    sumAx_ += s.ax;
    sumAy_ += s.ay;
    sumAz_ += s.az;
    if (++accN_ == TiltFilter::kCorrectEvery) {
      const uint8_t sh = TiltFilter::kCorrectShift;
      const int32_t half = (int32_t)(TiltFilter::kCorrectEvery / 2);  // round the mean
      accelAngles((int16_t)((sumAx_ + half) >> sh), (int16_t)((sumAy_ + half) >> sh),
                  (int16_t)((sumAz_ + half) >> sh));
      tilt_.correct(pitchDeg_, accDt_);
      accN_ = 0;
      accDt_ = 0.0f;
    }
  }
  if (accN_ == 0) sumAx_ = sumAy_ = sumAz_ = 0;
  tiltDeg_ = tilt_.value();
}

// us -> ms without a 32-bit division per iteration (us never goes back; the first call
// and a long pause take the division).
uint32_t InputApp::msAt(uint32_t us) {
  uint32_t d = us - msUs_;
  if (d >= 4000u) {
    ms_ += d / 1000u;
    msUs_ += d / 1000u * 1000u;
    d = us - msUs_;
  }
  while (d >= 1000u) {
    d -= 1000u;
    msUs_ += 1000u;
    ++ms_;
  }
  return ms_;
}

void InputApp::accelAngles(int16_t ax, int16_t ay, int16_t az) {
  pitchDeg_ = (float)tilt_math::pitchDegQ10(ax, ay, az) * (1.0f / 1024.0f);
  rollDeg_ = (float)tilt_math::rollDegQ10(ay, az) * (1.0f / 1024.0f);
}

void InputApp::runStep(uint8_t step, uint32_t now) {
  switch (step) {
    case kStepEnc1:
    case kStepEnc2:
    case kStepEnc3: {
      As5600& e = *enc_[step];
      if (ok(e.update())) {
        freshThisSet_ = true;
        if (!offsetSet_[step]) {
          offset_[step] = e.accumulated();
          offsetSet_[step] = true;
        }
      }
      return;
    }
    case kStepImu:
      if (ok(imu_.update()) && imu_.ready() && imu_.fresh()) {
        freshThisSet_ = true;
        imuSample(now);
      }
      return;
    case kStepTof: {
      lastTofPollUs_ = now;
      tof_.poll();
      uint16_t mm;
      if (tof_.takeRange(&mm) && tof_.rangeValid()) {
        tofMm_ = range_.update(mm);
        tofFresh_ = true;
      }
      return;
    }
    default:
      return;
  }
}

namespace {
const uint8_t kRegAccelXoutH = 0x3B;  // MPU9250 burst start
bool hangs(I2cStatus s) {
  return s == I2cStatus::Timeout || s == I2cStatus::Other || s == I2cStatus::BusStuck;
}
}  // namespace

// A sensor needs a synchronous step (bus idle, no list in flight): one that a hung list
// did not reach (recheck_), every sensor in turn while the bus is stuck, the ToF while it
// initialises or, backing off, when its poll is due (ranging, its steps are listed), an
// encoder that cannot be listed for another
// reason than its back-off wait (the mux backs off: update() retries the select), the
// IMU when its next update is not the plain burst (init, health check, back-off).
bool InputApp::needsSlowStep(uint32_t now) const {
  if (bus_.stuck() || recheck_) return true;  // the synchronous steps retry the bus clear
  if (tof_.state() == Vl53l0x::State::Init ||
      (!tof_.ranging() && (uint32_t)(now - lastTofPollUs_) >= cfg_.tofPollUs))
    return true;
  for (uint8_t i = 0; i < kEncoders; ++i)
    if (encSkipped_[i] && !enc_[i]->backingOff()) return true;
  return !imu_.burstDue();
}

// The synchronous steps with the bus idle: the ToF when due, and one encoder or the IMU
// if it needs more than its listed read (round robin, so one that keeps needing it
// cannot starve the others). Bounded: a ToF step stays under ~0.65 ms, the other under
// ~0.3 ms. True if either ran.
bool InputApp::slowStep(uint32_t now) {
  bool ran = false;
  if (tof_.state() == Vl53l0x::State::Init ||
      (!tof_.ranging() && (uint32_t)(now - lastTofPollUs_) >= cfg_.tofPollUs)) {
    runStep(kStepTof, now);
    ran = true;
  }
  const bool stuck = bus_.stuck();
  for (uint8_t k = 0; k < kEncoders + 1; ++k) {
    const uint8_t c = (uint8_t)((slowNext_ + k) % (kEncoders + 1));
    const bool need = stuck || (recheck_ & (1u << c)) ||
                      (c < kEncoders ? encSkipped_[c] && !enc_[c]->backingOff()
                                     : !imu_.burstDue());
    if (!need) continue;
    recheck_ = (uint8_t)(recheck_ & ~(1u << c));
    slowNext_ = (uint8_t)((c + 1) % (kEncoders + 1));
    runStep(c < kEncoders ? c : (uint8_t)kStepImu, clock_.micros());
    if (c < kEncoders) encSkipped_[c] = false;
    return true;
  }
  return ran;
}

// One sample set as a transfer list into slot s; false if there is nothing to list.
// Every transaction's status is written when the list has run (the driver marks what
// did not run NotReady). The usual set (all three encoders and the IMU burst) keeps its
// layout in the slot: only the encoders' reads are rewritten.
bool InputApp::planSlot(Slot& s, uint32_t now) {
  uint8_t len[kEncoders];
  bool all = true;
  for (uint8_t i = 0; i < kEncoders; ++i) {
    len[i] = 0;
    encSkipped_[i] = !enc_[i]->planRead(&s.encReg[i], &len[i], &s.encKind[i]);
    all = all && !encSkipped_[i];
  }
  const bool burst = imu_.burstDue();
  if (!(all && burst) || !s.full) {
    s.n = 0;
    for (uint8_t i = 0; i < kEncoders; ++i) {
      s.enc[i] = 0xFF;
      if (encSkipped_[i]) continue;
      s.enc[i] = s.n;
      I2cXfer& sel = s.x[s.n++];
      sel.addr = mux_.address();
      sel.w = &muxMask_[i];
      sel.wlen = 1;
      sel.r = 0;
      sel.rlen = 0;
      I2cXfer& rd = s.x[s.n++];
      rd.addr = As5600::kAddress;
      rd.r = s.encBuf[i];
    }
    s.imu = 0xFF;
    if (burst) {
      static const uint8_t kReg = kRegAccelXoutH;
      s.imu = s.n;
      I2cXfer& b = s.x[s.n++];
      b.addr = Mpu9250::kDefaultAddress;
      b.w = &kReg;
      b.wlen = 1;
      b.r = s.imuBuf;
      b.rlen = 14;
    }
    s.full = all && burst;
  }
  s.n = (uint8_t)(s.imu == 0xFF ? 0 : s.imu + 1u);
  for (uint8_t i = 0; i < kEncoders; ++i) {
    if (s.enc[i] == 0xFF) continue;
    I2cXfer& rd = s.x[s.enc[i] + 1u];
    const bool pointer = s.encReg[i] != As5600::kNoPointerWrite;
    rd.w = pointer ? &s.encReg[i] : 0;
    rd.wlen = pointer ? 1 : 0;
    rd.rlen = len[i];
    if (s.n < s.enc[i] + 2u) s.n = (uint8_t)(s.enc[i] + 2u);
  }
  // The ToF while ranging: its status poll when due, the steps after a range is ready at
  // once; one at a time (the next one depends on this one's result).
  s.tof = 0xFF;
  if (!tofListed_ && tof_.ranging() &&
      (tof_.state() != Vl53l0x::State::Ranging || (uint32_t)(now - lastTofPollUs_) >= cfg_.tofPollUs)) {
    uint8_t wlen = 0, rlen = 0;
    if (tof_.planStep(s.tofW, &wlen, &rlen)) {
      if (tof_.state() == Vl53l0x::State::Ranging) lastTofPollUs_ = now;
      tofListed_ = true;
      s.tof = s.n;
      I2cXfer& t = s.x[s.n++];
      t.addr = tof_.address();
      t.w = s.tofW;
      t.wlen = wlen;
      t.r = s.tofBuf;
      t.rlen = rlen;
    }
  }
  return s.n != 0;
}

// A list has run: every result to its driver as the synchronous steps would, the IMU
// sample through the filter. True if a transaction left the bus hung.
bool InputApp::finishSlot(Slot& s, uint32_t now) {
  bool hung = false;
  for (uint8_t i = 0; i < s.n; ++i) hung = hung || hangs(s.x[i].status);
  if (hung) {
    // The sensors behind the hung transaction were not tried: each gets a synchronous
    // step of its own, so one that keeps hanging first cannot hide the others.
    for (uint8_t i = 0; i < kEncoders; ++i)
      if (s.enc[i] != 0xFF && s.x[s.enc[i]].status == I2cStatus::NotReady)
        recheck_ = (uint8_t)(recheck_ | (1u << i));
    if (s.imu != 0xFF && s.x[s.imu].status == I2cStatus::NotReady)
      recheck_ = (uint8_t)(recheck_ | (1u << kEncoders));
  }
  for (uint8_t i = 0; i < kEncoders; ++i) {
    const uint8_t k = s.enc[i];
    if (k == 0xFF) continue;
    if (ok(enc_[i]->finishPlannedRead(s.encKind[i], s.x[k].status, s.x[k + 1].status,
                                      s.encBuf[i]))) {
      freshThisSet_ = true;
      if (!offsetSet_[i]) {
        offset_[i] = enc_[i]->accumulated();
        offsetSet_[i] = true;
      }
    }
  }
  if (s.imu != 0xFF && ok(imu_.finishBurst(s.x[s.imu].status, s.imuBuf)) && imu_.fresh()) {
    freshThisSet_ = true;
    imuSample(now);
  }
  if (s.tof != 0xFF) {
    tofListed_ = false;
    tof_.finishStep(s.x[s.tof].status, s.tofBuf);
    uint16_t mm;
    if (tof_.takeRange(&mm) && tof_.rangeValid()) {
      tofMm_ = range_.update(mm);
      tofFresh_ = true;
    }
  }
  return hung;
}

// Sensors with background lists: finish every list that has run (each one a set), keep
// two lists in flight (the bus starts the queued one the moment the running one ends).
// When a sensor needs a synchronous step, no new list is planned; once the bus is idle
// the step runs and listing resumes.
// The lists that have run, oldest first, each one a completed set: one per call, a
// second only in a short iteration (a caller that is behind catches up over the next
// iterations while the queued lists keep the bus busy). now: the sets' time.
void InputApp::finishDone(uint32_t t0, uint32_t now) {
  for (uint8_t k = 0; k < 2 && inFlight_ != 0 && async_->listsDone() != listsSeen_; ++k) {
    if (k == 1 && (diagTurn_ || (uint32_t)(clock_.micros() - t0) >= cfg_.diagStartUs)) break;
    ++listsSeen_;
    if (finishSlot(slot_[head_], now)) hungPending_ = true;
    head_ = head_ + 1u == kSlots ? 0 : (uint8_t)(head_ + 1u);
    --inFlight_;
    setDone(now);
  }
}

void InputApp::pollSensorsAsync(uint32_t t0) {
  async_->busy();  // ends a hung list (its deadline)
  uint32_t now = t0;
  finishDone(t0, now);
  startLists(now);
  // A list that ran at once (the host's ImmediateI2cAsync: nothing overlaps there) is
  // this iteration's set, as its bytes were read now; on the board, lists that ended
  // meanwhile, while the iteration is still short.
  if (!diagTurn_ && inFlight_ != 0 && async_->listsDone() != listsSeen_) {
    const uint32_t now2 = clock_.micros();
    if ((uint32_t)(now2 - t0 - listUsThisIter_) < 2u * cfg_.diagStartUs) finishDone(t0, now2);
  }
}

// New lists into the free slots, or the synchronous steps once the bus is idle.
void InputApp::startLists(uint32_t now) {
  if (hungPending_) {  // no new list until the bus clear, as RecoveringI2cBus does
    if (inFlight_ != 0) return;
    hungPending_ = false;
    bus_.clearBus();
  }
  if (!planStopped_ && needsSlowStep(now)) planStopped_ = true;
  if (planStopped_) {
    if (inFlight_ != 0 || diagTurn_) return;
    planStopped_ = false;
    const uint32_t s0 = clock_.micros();
    const bool slow = slowStep(s0);
    now = clock_.micros();
    busUsThisIter_ = now - s0;
    bool listed = false;
    if (!bus_.stuck()) {  // a stuck bus: the synchronous steps retry the clear
      Slot& s = slot_[head_];
      listed = planSlot(s, now) && startList(s);
      if (listed) ++inFlight_;
    }
    // With nothing to list (every sensor down or coming up), a set is complete after each
    // synchronous step, so the PDO still moves.
    if (!listed && slow) setDone(now);
    return;
  }
  const uint8_t cap = async_->capacity() < kSlots ? async_->capacity() : kSlots;
  while (inFlight_ < cap && !bus_.stuck()) {
    uint8_t i = (uint8_t)(head_ + inFlight_);
    if (i >= kSlots) i = (uint8_t)(i - kSlots);
    Slot& s = slot_[i];
    if (!planSlot(s, now) || !startList(s)) break;
    ++inFlight_;
  }
}

// Hands a list to the bus. Where lists do not overlap (capacity 1: the host's
// ImmediateI2cAsync runs them at once) the time in here is bus time; it is not counted
// against the diag budget, as on the board the bus moves those bytes in the background.
bool InputApp::startList(Slot& s) {
  if (async_->capacity() > 1) return async_->startList(s.x, s.n);
  const uint32_t t = clock_.micros();
  const bool ok = async_->startList(s.x, s.n);
  listUsThisIter_ += clock_.micros() - t;
  return ok;
}

// Encoders 1..3 and the IMU have each had their step: publish the set.
void InputApp::setDone(uint32_t now) {
  if (freshThisSet_) ++samples_;  // stalls when every sensor is down: data is stale
  freshThisSet_ = false;
  const uint32_t d = now - cycleStartUs_;
  cycleUs_ = d > 0xFFFFu ? (uint16_t)0xFFFFu : (uint16_t)d;
  ++cycles_;
  cycleStartUs_ = now;
  valuesDue_ = true;  // filled when published (exchange, diag): the last set's values
}

uint16_t InputApp::health() const {
  uint16_t h = 0;
  for (uint8_t i = 0; i < kEncoders; ++i) {
    if (enc_[i]->ok()) h |= kOkBits[i];
    h |= (uint16_t)((uint16_t)enc_[i]->magnet() << kMagnetShift[i]);
  }
  if (tof_.ranging()) h |= CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK;
  // NotReady while Ready = the driver spent this cycle on its configuration check.
  if (imu_.ready() && (ok(imu_.lastStatus()) || imu_.lastStatus() == I2cStatus::NotReady))
    h |= CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK;
  if (zeroValid_) h |= CC_INPUT_SLAVE_TX_HEALTH_ZERO_VALID_MASK;
  if (tofFresh_) h |= CC_INPUT_SLAVE_TX_HEALTH_TOF_FRESH_MASK;
  return h;
}

// The measured values of one sample set (only when a set completes).
void InputApp::fillValues() {
  valuesDue_ = false;
  tx_.sample_counter = samples_;
  const float r1 = offsetSet_[0] ? (float)(enc1_.accumulated() - offset_[0]) * kRadPerCount : 0.0f;
  const float r2 = offsetSet_[1] ? (float)(enc2_.accumulated() - offset_[1]) * kRadPerCount : 0.0f;
  const float r3 = offsetSet_[2] ? (float)(enc3_.accumulated() - offset_[2]) * kRadPerCount : 0.0f;
  // Packed struct: assign members directly (no pointers to packed floats).
  tx_.encoder1_rad = r1;
  tx_.encoder2_rad = r2;
  tx_.encoder3_rad = r3;
  tx_.tof_mm = tofMm_;
  tx_.tilt_deg = tiltDeg_;
  tx_.accel_roll_deg = rollDeg_;
  tx_.accel_pitch_deg = pitchDeg_;
  tx_.gyro_rate_dps = rateDps_;
  tx_.cycle_us = cycleUs_;
}

// Health and error counters, every iteration: a fault shows in the next PDO.
void InputApp::fillStatus() {
  const uint16_t h = health();
  tx_.health = h;
  tx_.enc1_errors = enc1_.errors();
  tx_.enc2_errors = enc2_.errors();
  tx_.enc3_errors = enc3_.errors();
  tx_.tof_errors = tof_.errors();
  tx_.imu_errors = imu_.errors();
  tx_.bus_clears = bus_.clears();
}

// One sensor's ok bit. A sensor starts unknown: its first successful read makes it
// known silently, its first failure (error counter moved) reports Fail once, so a
// sensor missing from boot shows up as an EVT and not only as a 0 in the health word.
// After that every change of the bit is an event (Fail, or Ok on recovery).
// Returns true when it emitted an event.
bool InputApp::reportOk(uint32_t ms, uint16_t h, uint16_t mask, diag::Source src, I2cStatus err,
                        uint16_t errors) {
  const bool okNow = (h & mask) != 0;
  if (okKnown_ & mask) {
    if (((h ^ lastHealth_) & mask) == 0) return false;
  } else if (okNow) {
    okKnown_ = (uint16_t)(okKnown_ | mask);
    return false;
  } else if (errors == 0) {
    return false;  // not tried yet, or still initialising without a failure
  }
  okKnown_ = (uint16_t)(okKnown_ | mask);
  diag_->event(ms, src, okNow ? diag::State::Ok : diag::State::Fail, err, errors);
  return true;
}

// At most one EVT line per call (~0.3 ms of AVR CPU each): a sensor whose turn did not
// come keeps its old bits in lastHealth_ and is reported by a later call.
void InputApp::reportChanges(uint32_t ms, uint16_t h) {
  static const diag::Source kEncSrc[kEncoders] = {diag::Source::Enc1, diag::Source::Enc2,
                                                  diag::Source::Enc3};
  uint16_t done = (uint16_t)~(kOkBits[0] | kOkBits[1] | kOkBits[2] |
                              (3u << kMagnetShift[0]) | (3u << kMagnetShift[1]) |
                              (3u << kMagnetShift[2]) | CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK |
                              CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK);
  bool sent = false;
  for (uint8_t i = 0; i < kEncoders && !sent; ++i) {
    // magnet events only for an encoder already known and still answering as before
    const uint16_t diff = (uint16_t)(h ^ lastHealth_);
    const bool magnetChange = healthKnown_ && (okKnown_ & kOkBits[i]) && !(diff & kOkBits[i]) &&
                              (diff & (3u << kMagnetShift[i]));
    sent = reportOk(ms, h, kOkBits[i], kEncSrc[i], enc_[i]->lastStatus(), enc_[i]->errors());
    if (magnetChange) {
      diag_->event(ms, kEncSrc[i],
                   enc_[i]->magnet() == As5600::Magnet::Ok ? diag::State::Ok : diag::State::Degraded,
                   I2cStatus::Ok, (int32_t)enc_[i]->magnet());
      sent = true;
    }
    done = (uint16_t)(done | kOkBits[i] | (3u << kMagnetShift[i]));
  }
  if (!sent) {
    sent = reportOk(ms, h, CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK, diag::Source::Tof,
                    tof_.lastStatus(), tof_.errors());
    done = (uint16_t)(done | CC_INPUT_SLAVE_TX_HEALTH_TOF_OK_MASK);
  }
  if (!sent) {
    reportOk(ms, h, CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK, diag::Source::Imu, imu_.lastStatus(),
             imu_.errors());
    done = (uint16_t)(done | CC_INPUT_SLAVE_TX_HEALTH_IMU_OK_MASK);
  }
  lastHealth_ = (uint16_t)((lastHealth_ & ~done) | (h & done));
  healthKnown_ = true;
}

void InputApp::poll() {
  const uint32_t t0 = clock_.micros();
  // Publish what the previous iteration produced: a completed set, changed health /
  // counters / command ack (a fault shows in the next PDO), or after maxPublishGapUs
  // without either (commands, ESC status, PDI bring-up).
  // An iteration that owes diag its turn (kMaxDiagSkips skipped) stays light: a new set
  // waits for the next one, as do a second list and a synchronous step.
  diagTurn_ = diag_ && diagSkipped_ >= kMaxDiagSkips;
  if (statusPending_ || (setPending_ && !diagTurn_) ||
      (uint32_t)(t0 - lastPublishUs_) >= cfg_.maxPublishGapUs) {
    if (valuesDue_) fillValues();
    uint8_t rxBuf[sizeof(cc_input_slave_rx_t)];
    esc_.exchange(reinterpret_cast<const uint8_t*>(&tx_), (uint8_t)sizeof tx_, rxBuf,
                  (uint8_t)sizeof rxBuf);
    if (esc_.snapshot().outputsValid) memcpy(&rx_, rxBuf, sizeof rx_);
    memcpy(sentStatus_, reinterpret_cast<const uint8_t*>(&tx_) + kStatusOffset, kStatusLen);
    statusPending_ = setPending_ = false;
    tofFresh_ = false;  // tof_fresh = a new range since the last published PDO
    lastPublishUs_ = t0;
  }

  handleCommand(t0);

  const uint32_t before = cycles_;
  listUsThisIter_ = 0;
  pollSensorsAsync(t0);
  const bool setFilled = cycles_ != before;
  const uint32_t s1 = clock_.micros();
  fillStatus();
  if (setFilled) setPending_ = true;
  statusPending_ = statusDiffers(sentStatus_, tx_);

  // Diagnostics (a VAL chunk or an STA line costs ~0.65 / ~0.83 ms of AVR CPU) only in
  // an iteration that has been short so far, or after kMaxDiagSkips skips while it is
  // under 1.25 x diagStartUs; the lists queued in the TWI driver keep the bus busy
  // meanwhile.
  const uint32_t soFar = s1 - t0 - listUsThisIter_;
  const bool diagNow = soFar < cfg_.diagStartUs ||
                       (diagSkipped_ >= kMaxDiagSkips &&
                        soFar < cfg_.diagStartUs + cfg_.diagStartUs / 4u);
  if (diag_ && diagNow) {
    diagSkipped_ = 0;
    const uint32_t ms = msAt(s1);
    // An EVT line completes a VAL line in progress first (up to ~2 ms): events wait
    // (a few ms) until that line is queued, at most kMaxEventDefers iterations.
    if (!diag_->valuesInProgress() || ++eventDefers_ > kMaxEventDefers) {
      eventDefers_ = 0;
      reportChanges(ms, tx_.health);
    }
    const EscSnapshot& s = esc_.snapshot();
    diag_->esc(ms, (uint8_t)s.alStatus, s.alStatusCode, s.watchdogOk);
    const bool valBefore = diag_->valuesInProgress();
    if (valuesDue_) fillValues();
    diag_->publish(ms, tx_);
    // A VAL line that just completed had its last chunk here: the STA / ESC lines it held
    // back (diag poll) go in the next diag iteration, not on top of it.
    if (!(valBefore && !diag_->valuesInProgress())) diag_->poll(ms);
  } else if (diag_) {
    ++diagSkipped_;
  }
  const uint32_t t1 = clock_.micros();
  lastIterUs_ = t1 - t0;
  if (lastIterUs_ > worstIterUs_) worstIterUs_ = lastIterUs_;
  if (diag_)
    diag_->loopTick(lastIterUs_, busUsThisIter_,
                    (uint32_t)enc1_.errors() + enc2_.errors() + enc3_.errors() + tof_.errors() +
                        imu_.errors());
}

}  // namespace cc
