#if defined(ARDUINO)
#include "avr_twi_async.h"

#include <avr/interrupt.h>
#include <util/twi.h>

namespace {

const uint8_t kGo = _BV(TWINT) | _BV(TWEN) | _BV(TWIE);

// The transaction in flight and what is left of it (the interrupt's working set).
volatile bool g_running = false;
cc::I2cXfer* g_x = 0;    // transaction in flight
cc::I2cXfer* g_end = 0;  // one past the last of its list
const uint8_t* g_wp = 0;
uint8_t* g_rp = 0;
uint8_t g_wleft = 0;
uint8_t g_rleft = 0;
uint8_t g_sla = 0;                // address byte of the next START (R/W bit set for the read)
cc::I2cXfer* g_queued = 0;        // list waiting behind the running one
uint8_t g_queuedN = 0;            // 0 = none
volatile uint8_t g_events = 0;    // TWI interrupts so far (the handler does not read the time)
volatile uint8_t g_done = 0;      // lists that have run

inline void setUp(cc::I2cXfer* x) __attribute__((always_inline));
inline void setUp(cc::I2cXfer* x) {
  g_wp = x->w;
  g_wleft = x->wlen;
  g_rp = x->r;
  g_rleft = x->rlen;
  g_sla = (uint8_t)((uint8_t)(x->addr << 1) | (x->wlen ? 0u : 1u));
}

// Transaction over: the next one of the list or of the queued list (STOP + START in one
// go), or the final STOP.
inline void next(cc::I2cStatus s) __attribute__((always_inline));
inline void next(cc::I2cStatus s) {
  cc::I2cXfer* x = g_x;
  x->status = s;
  ++x;
  if (x == g_end) {
    g_done = (uint8_t)(g_done + 1u);
    if (!g_queuedN) {
      TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);  // STOP, interrupt off
      g_running = false;
      return;
    }
    x = g_queued;
    g_end = x + g_queuedN;
    g_queuedN = 0;
  }
  TWCR = kGo | _BV(TWSTA) | _BV(TWSTO);
  g_x = x;
  setUp(x);
}

}  // namespace

ISR(TWI_vect) {
  g_events = (uint8_t)(g_events + 1u);
  switch (TW_STATUS) {
    case TW_MR_DATA_ACK:
    case TW_MR_DATA_NACK: {
      const uint8_t b = TWDR;  // before TWINT is cleared: the next byte shifts in
      const uint8_t left = (uint8_t)(g_rleft - 1u);
      if (left) TWCR = left > 1u ? (uint8_t)(kGo | _BV(TWEA)) : kGo;  // NACK the last byte
      *g_rp++ = b;
      g_rleft = left;
      if (!left) next(cc::I2cStatus::Ok);
      return;
    }
    case TW_START:
    case TW_REP_START:
      TWDR = g_sla;
      TWCR = kGo;
      return;
    case TW_MT_SLA_ACK:
    case TW_MT_DATA_ACK:
      if (g_wleft) {
        TWDR = *g_wp++;
        TWCR = kGo;
        --g_wleft;
      } else if (g_rleft) {
        TWCR = (uint8_t)(kGo | _BV(TWSTA));  // repeated START for the read
        g_sla = (uint8_t)(g_sla | 1u);
      } else {
        next(cc::I2cStatus::Ok);
      }
      return;
    case TW_MR_SLA_ACK:
      TWCR = g_rleft > 1u ? (uint8_t)(kGo | _BV(TWEA)) : kGo;
      return;
    case TW_MT_SLA_NACK:
    case TW_MR_SLA_NACK:
      next(cc::I2cStatus::AddrNack);
      return;
    case TW_MT_DATA_NACK:  // simavr with --raw-twi also answers an absent SLA+W so
      next(cc::I2cStatus::DataNack);
      return;
    default:
      if (!g_running) {
        TWCR = _BV(TWEN);  // stray interrupt: TWIE off
        return;
      }
      next(cc::I2cStatus::Other);  // arbitration lost, bus error
      return;
  }
}

namespace cc {

bool AvrTwiAsync::startList(I2cXfer* list, uint8_t n) {
  if (n == 0) return true;
  bool ok = true;
  const uint8_t sreg = SREG;
  cli();
  if (!g_running) {
    g_x = list;
    g_end = list + n;
    setUp(list);
    seenEvents_ = g_events;
    seenUs_ = ::micros();
    g_running = true;
    TWCR = (uint8_t)(kGo | _BV(TWSTA));
  } else if (!g_queuedN) {
    g_queued = list;
    g_queuedN = n;
  } else {
    ok = false;
  }
  SREG = sreg;
  return ok;
}

uint8_t AvrTwiAsync::listsDone() { return g_done; }

bool AvrTwiAsync::busy() {
  if (!g_running) return false;
  const uint32_t now = ::micros();
  const uint8_t ev = g_events;
  if (ev != seenEvents_) {  // progress since the last look: the wait starts again
    seenEvents_ = ev;
    seenUs_ = now;
    return true;
  }
  bool running;
  const uint8_t sreg = SREG;
  cli();
  if (g_running && g_events == ev && (uint32_t)(now - seenUs_) > timeoutUs_) {
    TWCR = 0;  // reset the TWI block: the bus is left to the caller's recovery
    TWCR = _BV(TWEN);
    ++timeouts_;
    g_x->status = I2cStatus::Timeout;
    for (I2cXfer* x = g_x + 1; x < g_end; ++x) x->status = I2cStatus::NotReady;
    uint8_t done = 1;
    if (g_queuedN) {
      for (uint8_t k = 0; k < g_queuedN; ++k) g_queued[k].status = I2cStatus::NotReady;
      g_queuedN = 0;
      ++done;
    }
    g_done = (uint8_t)(g_done + done);
    g_running = false;
  }
  running = g_running;
  SREG = sreg;
  return running;
}

}  // namespace cc

#endif  // ARDUINO
