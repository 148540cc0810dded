#include "output_app.h"

#include <string.h>

#include "cc_progmem.h"
#include "diag_channel.h"

namespace cc {

namespace {

// {min, max, neutral} per channel, generated from esi/slaves.yaml. Flash on AVR.
const uint16_t kLimits[OutputApp::kServos][3] CC_PROGMEM = CC_OUTPUT_SLAVE_RX_SERVO_LIMITS;

inline uint16_t limit(uint8_t ch, uint8_t which) {
#if defined(ARDUINO) || defined(__AVR__)
  return pgm_read_word(&kLimits[ch][which]);
#else
  return kLimits[ch][which];
#endif
}

const uint16_t kBitForced = CC_OUTPUT_SLAVE_TX_STATUS_FORCED_NEUTRAL_MASK;
const uint16_t kBitNotOp = CC_OUTPUT_SLAVE_TX_STATUS_NOT_OP_MASK;
const uint16_t kBitWatchdog = CC_OUTPUT_SLAVE_TX_STATUS_WATCHDOG_EXPIRED_MASK;
const uint16_t kBitHeartbeat = CC_OUTPUT_SLAVE_TX_STATUS_HEARTBEAT_LOST_MASK;
const uint16_t kBitPca = CC_OUTPUT_SLAVE_TX_STATUS_PCA_FAULT_MASK;
const uint16_t kBitClamped = CC_OUTPUT_SLAVE_TX_STATUS_CLAMPED_MASK;

}  // namespace

OutputApp::OutputApp(Esc& esc, Pca9685& pca, const Clock& clock, diag::Channel* diag,
                     const Config& config)
    : esc_(esc), pca_(pca), clock_(clock), diag_(diag), cfg_(config) {
  memset(&rx_, 0, sizeof rx_);
  memset(&tx_, 0, sizeof tx_);
  for (uint8_t i = 0; i < kServos; ++i) target_[i] = neutral(i);
}

uint16_t OutputApp::neutral(uint8_t ch) { return limit(ch, 2); }

uint16_t OutputApp::clampCount(uint8_t ch, uint16_t cmd, bool* clamped) {
  if (cmd == 0) return neutral(ch);  // "no command" (also: master has not written yet)
  const uint16_t lo = limit(ch, 0);
  const uint16_t hi = limit(ch, 1);
  if (cmd < lo) {
    *clamped = true;
    return lo;
  }
  if (cmd > hi) {
    *clamped = true;
    return hi;
  }
  return cmd;
}

void OutputApp::begin() {
  pca_.begin();
  const uint32_t now = clock_.micros();
  lastWriteUs_ = now;
  lastHbChangeUs_ = now;
  fillTx(kBitForced | kBitNotOp | kBitHeartbeat);
  if (diag_) reportDiag(now, kBitForced | kBitNotOp | kBitHeartbeat);
}

// Comm supervision; returns the status bits it decided (without pca/clamped).
uint16_t OutputApp::supervise(uint32_t now) {
  const EscSnapshot& s = esc_.snapshot();
  uint16_t status = 0;
  if (!s.op) status |= kBitNotOp;
  // 0x0440 bit 0 reads 1 while the SM watchdog runs (or is disabled by the master).
  if (s.op && !s.watchdogOk) status |= kBitWatchdog;

  if (!s.op) {
    hbSeen_ = false;  // on re-entering OP the master must prove it is alive again
    hbAlive_ = false;
  } else if (s.outputsValid) {
    if (!hbSeen_) {
      hbSeen_ = true;
      lastHb_ = rx_.heartbeat;
      lastHbChangeUs_ = now;
      hbAlive_ = false;  // a counter that never moves is not a heartbeat
    } else if (rx_.heartbeat != lastHb_) {
      lastHb_ = rx_.heartbeat;
      lastHbChangeUs_ = now;
      hbAlive_ = true;
    }
  }
  if (hbAlive_ && (uint32_t)(now - lastHbChangeUs_) >= cfg_.heartbeatTimeoutUs) hbAlive_ = false;
  if (!hbAlive_) status |= kBitHeartbeat;
  return status;
}

void OutputApp::drivePca(uint32_t now, bool changed) {
  pca_.poll();  // init steps, oscillator wait, MODE1 reset check: all bounded
  if (!pca_.ready()) {
    pcaInSync_ = false;
    return;
  }
  if (pca_.generation() != pcaGeneration_) {
    pcaGeneration_ = pca_.generation();  // fresh (re)init: the chip holds nothing of ours
    pcaInSync_ = false;
  }
  const bool refreshDue = (uint32_t)(now - lastWriteUs_) >= cfg_.refreshUs;
  if (!changed && pcaInSync_ && !refreshDue) return;
  const I2cStatus st = pca_.setPulses(kFirstPcaChannel, kServos, target_);
  lastWriteUs_ = now;
  pcaInSync_ = ok(st);
}

// applied_* are the counts sent to the PCA9685 (after clamp / forced neutral); while
// pca_fault is set they are what the slave is trying to apply, not confirmed output.
void OutputApp::fillTx(uint16_t status) {
  tx_.heartbeat_echo = rx_.heartbeat;
  tx_.applied_slew = target_[0];
  tx_.applied_jib = target_[1];
  tx_.applied_rotator = target_[2];
  tx_.applied_boom = target_[3];
  tx_.applied_claw = target_[4];
  tx_.applied_telescope = target_[5];
  tx_.status = status;
  tx_.pca_errors = pca_.errors();
  tx_.pca_reinits = pca_.reinits();
}

// Diagnostics for the status just decided. At most one EVT line per call, and none while
// a VAL line is being built (an EVT would complete it at once, ~0.75 ms): a change whose
// turn has not come stays in lastStatus_ / pcaReported_ and is reported by a later call.
void OutputApp::reportDiag(uint32_t now, uint16_t status) {
  const uint32_t ms = now / 1000u;
  const EscSnapshot& s = esc_.snapshot();
  diag_->esc(ms, (uint8_t)s.alStatus, s.alStatusCode, s.watchdogOk);
  if (!statusKnown_) {
    lastStatus_ = status;
    statusKnown_ = true;
  } else if (!diag_->valuesInProgress() || ++eventDefers_ > kMaxEventDefers) {
    eventDefers_ = 0;
    const uint16_t diff = (uint16_t)(status ^ lastStatus_);
    // PCA9685: pca_fault while it is still initialising without any error is not a
    // failure. So a chip that works from boot reports nothing, one missing from boot a
    // Fail (with the I2C error) and then Ok when it answers, a reset chip Fail + Ok.
    const bool pcaBad = (status & kBitPca) != 0;
    if ((!pcaBad || pca_.errors() != 0 || pca_.reinits() != 0) && pcaBad != pcaReported_) {
      pcaReported_ = pcaBad;
      diag_->event(ms, diag::Source::Pca, pcaBad ? diag::State::Fail : diag::State::Ok,
                   pca_.lastStatus(), pca_.reinits());
    } else if (diff & kBitWatchdog) {
      lastStatus_ = (uint16_t)(lastStatus_ ^ kBitWatchdog);
      diag_->event(ms, diag::Source::Watchdog,
                   (status & kBitWatchdog) ? diag::State::Fail : diag::State::Ok);
    } else if (diff & kBitHeartbeat) {
      lastStatus_ = (uint16_t)(lastStatus_ ^ kBitHeartbeat);
      diag_->event(ms, diag::Source::Heartbeat,
                   (status & kBitHeartbeat) ? diag::State::Fail : diag::State::Ok);
    }
  }
  if (!valStarted_) valStarted_ = ms >= kValHoldOffMs;  // ms since boot; latched
  if (valStarted_) diag_->publish(ms, tx_);
}

void OutputApp::poll() {
  const uint32_t t0 = clock_.micros();
  uint8_t rxBuf[sizeof(cc_output_slave_rx_t)];
  esc_.exchange(reinterpret_cast<const uint8_t*>(&tx_), (uint8_t)sizeof tx_, rxBuf,
                (uint8_t)sizeof rxBuf);
  if (esc_.snapshot().outputsValid) memcpy(&rx_, rxBuf, sizeof rx_);

  const uint32_t now = clock_.micros();
  uint16_t status = supervise(now);
  const bool forced = status != 0;  // any comm fault -> every channel to neutral
  if (forced) status |= kBitForced;

  // six consecutive UINTs in the packed struct; copy them out, never take their address
  const uint8_t* cmd = reinterpret_cast<const uint8_t*>(&rx_) + CC_OUTPUT_SLAVE_RX_OFFSET_SERVO_SLEW;
  bool changed = false;
  bool clamped = false;
  for (uint8_t i = 0; i < kServos; ++i) {
    uint16_t c;
    memcpy(&c, cmd + 2u * i, sizeof c);
    const uint16_t v = forced ? neutral(i) : clampCount(i, c, &clamped);
    if (v != target_[i]) {
      target_[i] = v;
      changed = true;
    }
  }
  if (clamped) status |= kBitClamped;

  const uint32_t p0 = clock_.micros();
  drivePca(now, changed);
  const uint32_t i2cUs = clock_.micros() - p0;  // PCA9685 upkeep + writes: the I2C bus time
  if (!pcaInSync_) status |= kBitPca;

  fillTx(status);
  // Diag only in an iteration that is still short (the ESC exchange and a PCA9685 burst
  // take up to ~1 ms at 400 kHz), never skipped more than kMaxDiagSkips times in a row.
  if (diag_ && ((uint32_t)(clock_.micros() - t0) < kDiagStartUs || diagSkipped_ >= kMaxDiagSkips)) {
    diagSkipped_ = 0;
    reportDiag(now, status);
    diag_->poll(now / 1000u);
  } else if (diag_) {
    ++diagSkipped_;
  }

  const uint32_t t1 = clock_.micros();
  lastIterUs_ = t1 - t0;
  if (lastIterUs_ > worstIterUs_) worstIterUs_ = lastIterUs_;
  ++iterations_;
  if (diag_) diag_->loopTick(lastIterUs_, i2cUs, pca_.errors());
}

}  // namespace cc
