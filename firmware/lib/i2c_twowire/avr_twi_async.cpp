#if defined(ARDUINO)
#include "avr_twi_async.h"

#include <avr/interrupt.h>
#include <util/twi.h>

namespace cc {

namespace {
AvrTwiAsync* g_owner = 0;
const uint8_t kGo = _BV(TWINT) | _BV(TWEN) | _BV(TWIE);
enum Phase : uint8_t { kStart, kSlaW, kWrite, kRestart, kSlaR, kRead };
}  // namespace

bool AvrTwiAsync::startList(I2cXfer* list, uint8_t n) {
  if (running_) return false;
  if (n == 0) return true;
  g_owner = this;
  list_ = list;
  n_ = n;
  i_ = 0;
  seenEvents_ = events_;
  seenUs_ = ::micros();
  running_ = true;
  startXfer(0);
  return true;
}

bool AvrTwiAsync::busy() {
  if (!running_) return false;
  const uint32_t now = ::micros();
  const uint8_t ev = events_;
  if (ev != seenEvents_) {  // progress since the last look: the wait starts again
    seenEvents_ = ev;
    seenUs_ = now;
    return running_;
  }
  const uint8_t sreg = SREG;
  cli();
  if (running_ && events_ == ev && (uint32_t)(now - seenUs_) > timeoutUs_) {
    TWCR = 0;  // reset the TWI block: the bus is left to the caller's recovery
    TWCR = _BV(TWEN);
    ++timeouts_;
    list_[i_].status = I2cStatus::Timeout;
    for (uint8_t k = (uint8_t)(i_ + 1); k < n_; ++k) list_[k].status = I2cStatus::NotReady;
    running_ = false;
  }
  SREG = sreg;
  return running_;
}

// START for transaction i_ (twcrExtra = TWSTO: STOP of the previous one first).
void AvrTwiAsync::startXfer(uint8_t twcrExtra) {
  const I2cXfer& x = list_[i_];
  phase_ = x.wlen != 0 || x.rlen == 0 ? kStart : kRestart;
  TWCR = (uint8_t)(kGo | _BV(TWSTA) | twcrExtra);
}

// Transaction i_ is over: the next one (STOP + START in one go) or the final STOP.
void AvrTwiAsync::endXfer(I2cStatus s) {
  list_[i_].status = s;
  if (++i_ < n_) {
    startXfer(_BV(TWSTO));
    return;
  }
  TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);  // STOP, interrupt off
  running_ = false;
}

void AvrTwiAsync::onInterrupt() {
  events_ = (uint8_t)(events_ + 1u);
  const uint8_t tw = TW_STATUS;
  I2cXfer& x = list_[i_];
  switch (phase_) {
    case kStart:
      if (tw != TW_START && tw != TW_REP_START) return endXfer(I2cStatus::Other);
      TWDR = (uint8_t)(x.addr << 1);
      phase_ = kSlaW;
      TWCR = kGo;
      return;
    case kRestart:  // START / repeated START before SLA+R
      if (tw != TW_START && tw != TW_REP_START) return endXfer(I2cStatus::Other);
      TWDR = (uint8_t)((x.addr << 1) | 1u);
      phase_ = kSlaR;
      TWCR = kGo;
      return;
    case kSlaW:
    case kWrite:
      if (tw == TW_MT_SLA_NACK) return endXfer(I2cStatus::AddrNack);
      if (tw == TW_MT_DATA_NACK) return endXfer(I2cStatus::DataNack);
      if (tw != (phase_ == kSlaW ? TW_MT_SLA_ACK : TW_MT_DATA_ACK)) {
        // simavr (and a data-phase code after SLA+W) answers an absent address with 0x30
        return endXfer(tw == TW_MT_DATA_NACK ? I2cStatus::DataNack : I2cStatus::Other);
      }
      if (phase_ == kSlaW) pos_ = 0;
      phase_ = kWrite;
      if (pos_ < x.wlen) {
        TWDR = x.w[pos_++];
        TWCR = kGo;
        return;
      }
      if (x.rlen == 0) return endXfer(I2cStatus::Ok);
      phase_ = kRestart;
      TWCR = (uint8_t)(kGo | _BV(TWSTA));  // repeated START
      return;
    case kSlaR:
      if (tw == TW_MR_SLA_NACK) return endXfer(I2cStatus::AddrNack);
      if (tw != TW_MR_SLA_ACK) return endXfer(I2cStatus::Other);
      pos_ = 0;
      phase_ = kRead;
      TWCR = x.rlen > 1 ? (uint8_t)(kGo | _BV(TWEA)) : kGo;  // NACK the last byte
      return;
    case kRead:
      if (tw != TW_MR_DATA_ACK && tw != TW_MR_DATA_NACK) return endXfer(I2cStatus::Other);
      x.r[pos_++] = TWDR;
      if (pos_ >= x.rlen) return endXfer(I2cStatus::Ok);
      TWCR = pos_ + 1u < x.rlen ? (uint8_t)(kGo | _BV(TWEA)) : kGo;
      return;
    default:
      return endXfer(I2cStatus::Other);
  }
}

}  // namespace cc

ISR(TWI_vect) {
  if (cc::g_owner) cc::g_owner->onInterrupt();
  else TWCR = _BV(TWEN);  // stray interrupt: TWIE off
}

#endif  // ARDUINO
