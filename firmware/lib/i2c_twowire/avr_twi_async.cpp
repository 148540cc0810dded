#if defined(ARDUINO)
#include "avr_twi_async.h"

#include <avr/interrupt.h>
#include <string.h>
#include <util/twi.h>

namespace {

const uint8_t kGo = _BV(TWINT) | _BV(TWEN) | _BV(TWIE);

volatile bool g_running = false;
cc::I2cXfer* g_end = 0;  // one past the last of the running list
// Lists waiting behind the running one, oldest first: g_queued[0] with cc_twi.queuedN
// transactions (0 = none; the interrupt's assembly reads it), the others with
// g_queuedLen[k].
const uint8_t kQ = cc::I2cAsync::kMaxQueued;
cc::I2cXfer* g_queued[kQ];
uint8_t g_queuedLen[kQ];  // [0] unused: cc_twi.queuedN
volatile uint8_t g_done = 0;      // lists that have run

}  // namespace

// What is left of the transaction in flight: the interrupt's fast paths (assembly,
// below) use only this, at fixed offsets.
extern "C" {
struct CcTwiState {
  uint8_t* rp;        // +0 next read byte
  const uint8_t* wp;  // +2 next write byte
  uint8_t rleft;      // +4
  uint8_t wleft;      // +5
  uint8_t sla;        // +6 address byte of the next START (R/W bit set for the read)
  uint8_t rcr;        // +7 TWCR that requests the next read byte (ACK unless the last)
  uint8_t more;       // +8 another transaction follows this one (STOP + START at its end)
  cc::I2cXfer* x;     // +9 transaction in flight
  cc::I2cXfer* last;  // +11 the last one of its list
  uint8_t queuedN;    // +13 transactions of the next queued list, 0 = none
  uint8_t wnext;      // +14 *wp, loaded ahead so a written byte is answered at once
};
static_assert(sizeof(cc::I2cXfer) == 8, "the interrupt's assembly steps over 8-byte I2cXfers");
CcTwiState cc_twi;
void cc_twi_slow(uint8_t what) __attribute__((used));
}

namespace {

#define g_rp cc_twi.rp
#define g_wp cc_twi.wp
#define g_rleft cc_twi.rleft
#define g_wleft cc_twi.wleft
#define g_sla cc_twi.sla
#define g_x cc_twi.x
#define g_queuedN cc_twi.queuedN


inline void setUp(cc::I2cXfer* x) __attribute__((always_inline));
inline void setUp(cc::I2cXfer* x) {
  g_wp = x->w;
  g_wleft = x->wlen;
  g_rp = x->r;
  g_rleft = x->rlen;
  g_sla = (uint8_t)((uint8_t)(x->addr << 1) | (x->wlen ? 0u : 1u));
}

inline void noteMore() { cc_twi.more = (g_x + 1 != g_end || g_queuedN) ? 1u : 0u; }

// Transaction over: the next one of the list or of the queued list (STOP + START in one
// go), or the final STOP. written: the interrupt has already issued STOP + START (it
// does so from cc_twi.more before anything else).
inline void next(cc::I2cStatus s, bool written = false) __attribute__((always_inline));
inline void next(cc::I2cStatus s, bool written) {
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
    x = g_queued[0];
    g_end = x + g_queuedN;
    cc_twi.last = g_end - 1;
    for (uint8_t k = 1; k < kQ; ++k) g_queued[k - 1] = g_queued[k];
    g_queuedN = g_queuedLen[1];
    for (uint8_t k = 1; k + 1 < kQ; ++k) g_queuedLen[k] = g_queuedLen[k + 1];
    g_queuedLen[kQ - 1] = 0;
  }
  if (!written) TWCR = kGo | _BV(TWSTA) | _BV(TWSTO);
  g_x = x;
  setUp(x);
  noteMore();
}

}  // namespace

// The interrupt's C part: what = 0 / 1: a transaction ended well (its last byte read
// and stored, or its last byte written; 1 = STOP + START already issued); what = 0xFF:
// every other event (NACKs, errors, a stray interrupt).
void cc_twi_slow(uint8_t what) {
  if (what != 0xFF) {
    next(cc::I2cStatus::Ok, what != 0);
    return;
  }
  switch (TW_STATUS) {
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


// TWI_vect. SCL is held low until TWCR is written, so the cycles up to that write are
// bus time (~40 times per sample set): every common event is answered from values
// prepared earlier (the next write byte, the TWCR for the next read byte, the address
// byte), with 2-4 registers saved, and the bookkeeping follows the TWCR write:
//   START / repeated START -> address byte;  address or byte written -> next byte,
//   repeated START for the read, or the end;  SLA+R ACK -> first read;  byte read ->
//   store it, request the next;  end of a transaction -> STOP + START for the next one
//   of the list (set up here) when cc_twi.more says one follows.
// cc_twi_slow() (C, call-clobbered registers saved) takes the end of a list (the queued
// one, or the final STOP), NACKs, errors and stray interrupts.
ISR(TWI_vect, ISR_NAKED) {
  asm volatile(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "lds r24, %[twsr]\n\t"
      "andi r24, 0xF8\n\t"
      // --- 0x50 byte read, ACK sent: more follow
      "cpi r24, 0x50\n\t"
      "brne 20f\n\t"
      "push r25\n\t"
      "lds r25, %[twdr]\n\t"
      "lds r24, cc_twi+7\n\t"
      "sts %[twcr], r24\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r30, cc_twi+0\n\t"
      "lds r31, cc_twi+1\n\t"
      "st Z+, r25\n\t"
      "sts cc_twi+0, r30\n\t"
      "sts cc_twi+1, r31\n\t"
      "lds r24, cc_twi+4\n\t"
      "dec r24\n\t"
      "sts cc_twi+4, r24\n\t"
      "cpi r24, 3\n\t"  // the byte after the one now requested is not the last: ACK it
      "ldi r24, %[go]\n\t"
      "brlo 1f\n\t"
      "ldi r24, %[goAck]\n\t"
      "1: sts cc_twi+7, r24\n\t"
      "rjmp 8f\n\t"
      // --- 0x28 / 0x18 byte or SLA+W written, ACK received
      "20: cpi r24, 0x28\n\t"
      "breq 21f\n\t"
      "cpi r24, 0x18\n\t"
      "brne 30f\n\t"
      "21: lds r24, cc_twi+5\n\t"
      "tst r24\n\t"
      "breq 22f\n\t"
      "lds r24, cc_twi+14\n\t"  // next write byte
      "sts %[twdr], r24\n\t"
      "ldi r24, %[go]\n\t"
      "sts %[twcr], r24\n\t"
      "push r25\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r24, cc_twi+5\n\t"
      "dec r24\n\t"
      "sts cc_twi+5, r24\n\t"
      "lds r30, cc_twi+2\n\t"
      "lds r31, cc_twi+3\n\t"
      "adiw r30, 1\n\t"
      "sts cc_twi+2, r30\n\t"
      "sts cc_twi+3, r31\n\t"
      "ld r24, Z\n\t"  // the one after (past the end when none is left: not used)
      "sts cc_twi+14, r24\n\t"
      "rjmp 8f\n\t"
      "22: lds r24, cc_twi+4\n\t"
      "tst r24\n\t"
      "breq 23f\n\t"
      "ldi r24, %[goStart]\n\t"  // repeated START for the read
      "sts %[twcr], r24\n\t"
      "lds r24, cc_twi+6\n\t"
      "ori r24, 1\n\t"
      "sts cc_twi+6, r24\n\t"
      "rjmp 7f\n\t"
      "23: push r25\n\t"  // write-only transaction done
      "push r30\n\t"
      "push r31\n\t"
      "rjmp 50f\n\t"
      // --- 0x08 / 0x10 START, repeated START: the address byte
      "30: cpi r24, 0x08\n\t"
      "breq 31f\n\t"
      "cpi r24, 0x10\n\t"
      "brne 40f\n\t"
      "31: lds r24, cc_twi+6\n\t"
      "sts %[twdr], r24\n\t"
      "ldi r24, %[go]\n\t"
      "sts %[twcr], r24\n\t"
      "push r30\n\t"  // the first write byte, for the SLA+W ACK
      "push r31\n\t"
      "lds r30, cc_twi+2\n\t"
      "lds r31, cc_twi+3\n\t"
      "ld r24, Z\n\t"
      "sts cc_twi+14, r24\n\t"
      "pop r31\n\t"
      "pop r30\n\t"
      "rjmp 7f\n\t"
      // --- 0x40 SLA+R ACK: request the first byte (NACK it if it is the only one)
      "40: cpi r24, 0x40\n\t"
      "brne 45f\n\t"
      "lds r24, cc_twi+4\n\t"
      "cpi r24, 2\n\t"
      "ldi r24, %[go]\n\t"
      "brlo 41f\n\t"
      "ldi r24, %[goAck]\n\t"
      "41: sts %[twcr], r24\n\t"
      "lds r24, cc_twi+4\n\t"
      "cpi r24, 3\n\t"
      "ldi r24, %[go]\n\t"
      "brlo 42f\n\t"
      "ldi r24, %[goAck]\n\t"
      "42: sts cc_twi+7, r24\n\t"
      "rjmp 7f\n\t"
      // --- 0x58 last byte read, NACK sent: store it, the end of the transaction
      "45: cpi r24, 0x58\n\t"
      "brne 49f\n\t"
      "push r25\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r25, %[twdr]\n\t"
      "lds r30, cc_twi+0\n\t"
      "lds r31, cc_twi+1\n\t"
      "st Z, r25\n\t"
      "rjmp 50f\n\t"
      // --- anything else: C
      "49: push r25\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "ldi r24, 0xFF\n\t"
      "rjmp 9f\n\t"
      // --- transaction done (status Ok); r25, r30, r31 saved
      "50: lds r24, cc_twi+8\n\t"
      "tst r24\n\t"
      "brne 51f\n\t"
      "rjmp 9f\n\t"  // nothing follows: C (final STOP), r24 = 0
      "51: ldi r25, %[goNext]\n\t"
      "sts %[twcr], r25\n\t"
      "lds r30, cc_twi+9\n\t"
      "lds r31, cc_twi+10\n\t"
      "clr r24\n\t"
      "std Z+7, r24\n\t"  // status = Ok
      "lds r24, cc_twi+11\n\t"
      "lds r25, cc_twi+12\n\t"
      "cp r30, r24\n\t"
      "cpc r31, r25\n\t"
      "brne 52f\n\t"
      "ldi r24, 1\n\t"  // the list's last: the queued list in C, STOP + START issued
      "rjmp 9f\n\t"
      "52: adiw r30, 8\n\t"
      "sts cc_twi+9, r30\n\t"
      "sts cc_twi+10, r31\n\t"
      "ldd r24, Z+1\n\t"  // w
      "sts cc_twi+2, r24\n\t"
      "ldd r24, Z+2\n\t"
      "sts cc_twi+3, r24\n\t"
      "ldd r24, Z+4\n\t"  // r
      "sts cc_twi+0, r24\n\t"
      "ldd r24, Z+5\n\t"
      "sts cc_twi+1, r24\n\t"
      "ldd r24, Z+6\n\t"  // rlen
      "sts cc_twi+4, r24\n\t"
      "ld r25, Z\n\t"  // addr
      "lsl r25\n\t"
      "ldd r24, Z+3\n\t"  // wlen
      "sts cc_twi+5, r24\n\t"
      "tst r24\n\t"
      "brne 53f\n\t"
      "ori r25, 1\n\t"  // read only: SLA+R first
      "53: sts cc_twi+6, r25\n\t"
      "lds r24, cc_twi+13\n\t"  // more = not the last, or a list is queued
      "lds r25, cc_twi+11\n\t"
      "cp r30, r25\n\t"
      "lds r25, cc_twi+12\n\t"
      "cpc r31, r25\n\t"
      "breq 54f\n\t"
      "ldi r24, 1\n\t"
      "54: sts cc_twi+8, r24\n\t"
      "rjmp 8f\n\t"
      // --- C, with r24 = what; r24, r25, r30, r31, SREG saved
      "9: push r0\n\t"
      "push r1\n\t"
      "clr r1\n\t"
      "push r18\n\t"
      "push r19\n\t"
      "push r20\n\t"
      "push r21\n\t"
      "push r22\n\t"
      "push r23\n\t"
      "push r26\n\t"
      "push r27\n\t"
      "call cc_twi_slow\n\t"
      "pop r27\n\t"
      "pop r26\n\t"
      "pop r23\n\t"
      "pop r22\n\t"
      "pop r21\n\t"
      "pop r20\n\t"
      "pop r19\n\t"
      "pop r18\n\t"
      "pop r1\n\t"
      "pop r0\n\t"
      "8: pop r31\n\t"
      "pop r30\n\t"
      "pop r25\n\t"
      "7: pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti\n\t"
      :
      : [twsr] "i"(_SFR_MEM_ADDR(TWSR)), [twdr] "i"(_SFR_MEM_ADDR(TWDR)),
        [twcr] "i"(_SFR_MEM_ADDR(TWCR)), [go] "n"(_BV(TWINT) | _BV(TWEN) | _BV(TWIE)),
        [goAck] "n"(_BV(TWINT) | _BV(TWEN) | _BV(TWIE) | _BV(TWEA)),
        [goStart] "n"(_BV(TWINT) | _BV(TWEN) | _BV(TWIE) | _BV(TWSTA)),
        [goNext] "n"(_BV(TWINT) | _BV(TWEN) | _BV(TWIE) | _BV(TWSTA) | _BV(TWSTO)));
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
    cc_twi.last = g_end - 1;
    setUp(list);
    noteMore();
    seen_.x = 0;  // busy() takes its first look as progress
    seenUs_ = ::micros();
    g_running = true;
    TWCR = (uint8_t)(kGo | _BV(TWSTA));
  } else if (!g_queuedN) {
    g_queued[0] = list;
    g_queuedN = n;
    noteMore();
  } else {
    ok = false;
    for (uint8_t k = 1; k < kQ; ++k) {
      if (g_queuedLen[k]) continue;
      g_queued[k] = list;
      g_queuedLen[k] = n;
      ok = true;
      break;
    }
  }
  SREG = sreg;
  return ok;
}

uint8_t AvrTwiAsync::listsDone() { return g_done; }

bool AvrTwiAsync::busy() {
  if (!g_running) return false;
  const uint32_t now = ::micros();
  bool running;
  const uint8_t sreg = SREG;
  cli();
  // Progress: every step of a transaction moves one of these (bytes left, the read's
  // address bit, the transaction), at most ~3 bus events apart.
  const Progress p = {g_x, g_rleft, g_wleft, g_sla};
  if (memcmp(&p, &seen_, sizeof p) != 0) {  // the wait starts again
    seen_ = p;
    seenUs_ = now;
  } else if (g_running && (uint32_t)(now - seenUs_) > timeoutUs_) {
    TWCR = 0;  // reset the TWI block: the bus is left to the caller's recovery
    TWCR = _BV(TWEN);
    ++timeouts_;
    g_x->status = I2cStatus::Timeout;
    for (I2cXfer* x = g_x + 1; x < g_end; ++x) x->status = I2cStatus::NotReady;
    uint8_t done = 1;
    if (g_queuedN) {
      for (uint8_t k = 0; k < g_queuedN; ++k) g_queued[0][k].status = I2cStatus::NotReady;
      g_queuedN = 0;
      ++done;
    }
    for (uint8_t q = 1; q < kQ; ++q) {
      if (!g_queuedLen[q]) continue;
      for (uint8_t k = 0; k < g_queuedLen[q]; ++k) g_queued[q][k].status = I2cStatus::NotReady;
      g_queuedLen[q] = 0;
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
