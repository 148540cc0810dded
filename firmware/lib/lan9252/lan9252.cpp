#include "lan9252.h"

#include <string.h>

namespace cc {

namespace {

bool validAlState(uint8_t s) {
  return s == (uint8_t)AlState::Init || s == (uint8_t)AlState::PreOp ||
         s == (uint8_t)AlState::Boot || s == (uint8_t)AlState::SafeOp ||
         s == (uint8_t)AlState::Op;
}

inline uint8_t dwords(uint8_t len) { return (uint8_t)((len + 3u) / 4u); }

// Register values are little-endian on the wire, as in AVR and x86 memory.
inline void put32(uint8_t* p, uint32_t v) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  memcpy(p, &v, 4);
#else
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
#endif
}

inline uint32_t get32(const uint8_t* p) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  uint32_t v;
  memcpy(&v, p, 4);
  return v;
#else
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
#endif
}

// A PRAM_RD_CMD / PRAM_WR_CMD read-back (little endian) that says "available, at least
// need DWORDs": byte 0 = AVAIL (bit 0) + reserved, byte 1 = DWORD count (bits 12..8) +
// reserved, byte 2 reserved, byte 3 = BUSY/ABORT + reserved. Reserved bits read 0, so a
// MISO stuck high (0xFF...) fails here instead of passing as "ready, 31 DWORDs".
inline bool pramReady(const uint8_t* v, uint8_t need) {
  return v[0] == 1u && v[1] < 0x20u && v[1] >= need && v[2] == 0 && (v[3] & 0x3Fu) == 0;
}

}  // namespace

// One SPI transaction: instruction, 16-bit address, then len data bytes (DWORD
// registers auto-increment), clocked up to a whole DWORD: for reads buf receives len
// bytes and the rest of the last DWORD is dropped, for writes buf supplies len bytes and
// the rest goes out as 0xFF (the PRAM FIFO ignores bytes past the programmed length).
// Kept out of line: every register, CSR, PRAM command and FIFO access goes through here
// (flash is scarce on the Uno).
__attribute__((noinline)) void Lan9252::access(uint8_t cmd, uint16_t addr, uint8_t* buf,
                                               uint8_t len) {
  const uint8_t hdr[3] = {cmd, (uint8_t)(addr >> 8), (uint8_t)addr};
  const bool write = cmd == kCmdWrite;
  spi_.select();
  spi_.transferBlock(hdr, 0, 3);
  spi_.transferBlock(write ? buf : 0, write ? 0 : buf, len);
  spi_.transferBlock(0, 0, (uint8_t)(-len & 3u));
  spi_.deselect();
}

uint32_t Lan9252::readReg(uint16_t addr) {
  uint8_t b[4];
  access(kCmdRead, addr, b, 4);
  return get32(b);
}

void Lan9252::writeReg(uint16_t addr, uint32_t value) {
  uint8_t b[4];
  put32(b, value);
  access(kCmdWrite, addr, b, 4);
}

// Bounded poll: true once (reg & mask) == want; never more than kMaxPolls reads.
bool Lan9252::pollReg(uint16_t reg, uint32_t mask, uint32_t want, uint32_t* last) {
  for (uint8_t i = 0; i < kMaxPolls; ++i) {
    uint32_t v = readReg(reg);
    if (last) *last = v;
    if ((v & mask) == want) return true;
  }
  return false;
}

bool Lan9252::readCsr(uint16_t addr, uint8_t size, uint32_t* value) {
  writeReg(kRegCsrCmd, kCsrBusy | kCsrRead | ((uint32_t)size << 16) | addr);
  if (!pollReg(kRegCsrCmd, kCsrBusy, 0, 0)) return false;
  uint32_t v = readReg(kRegCsrData);
  if (size < 4) v &= (1UL << (8u * size)) - 1u;
  *value = v;
  return true;
}

bool Lan9252::writeCsr(uint16_t addr, uint8_t size, uint32_t value) {
  writeReg(kRegCsrData, value);
  writeReg(kRegCsrCmd, kCsrBusy | ((uint32_t)size << 16) | addr);
  return pollReg(kRegCsrCmd, kCsrBusy, 0, 0);
}

// FIFO bursts. The data ports are aliased over 0x000..0x01F (read) and 0x020..0x03F
// (write), so one incrementing transaction moves up to 8 DWORDs straight between the
// caller's buffer and the bus. (The EasyCAT library bursts up to 64 bytes at once; 32
// keeps every access inside the documented alias window.)
__attribute__((noinline)) void Lan9252::fifo(uint8_t cmd, uint8_t* buf, uint8_t len) {
  const uint16_t port = cmd == kCmdWrite ? kRegWrFifo : kRegRdFifo;
  while (len > 0) {
    const uint8_t n = len > 32 ? 32 : len;
    access(cmd, port, buf, n);
    buf += n;
    len = (uint8_t)(len - n);
  }
}

__attribute__((noinline)) bool Lan9252::pram(uint8_t* rx, uint8_t rxLen, const uint8_t* tx,
                                             uint8_t txLen) {
  if (rxLen > kMaxPdoBytes || txLen > kMaxPdoBytes) return false;
  const uint8_t len[2] = {rxLen, txLen};
  uint8_t b[16];
  // 1. one write transaction 0x308..0x317: RD_ADDR_LEN, RD_CMD, WR_ADDR_LEN, WR_CMD.
  //    ADDR_LEN = addr lo, addr hi, len, 0; CMD byte 3 = BUSY (start) / ABORT, 0 for a
  //    direction without data. After a failed access the same block with ABORT in both
  //    CMDs goes first, to clear what that access left in the FIFOs.
  uint8_t cmd = pramDirty_ ? (uint8_t)(kPramAbort >> 24) : (uint8_t)(kPramBusy >> 24);
  for (;;) {
    memset(b, 0, sizeof b);
    b[1] = (uint8_t)(kOutputsAddr >> 8);
    b[9] = (uint8_t)(kInputsAddr >> 8);
    for (uint8_t k = 0; k < 2; ++k) {
      b[8 * k + 2] = len[k];
      if (len[k] || cmd != (uint8_t)(kPramBusy >> 24)) b[8 * k + 7] = cmd;  // abort: both
    }
    access(kCmdWrite, kRegPramRdAddrLen, b, sizeof b);
    if (cmd == (uint8_t)(kPramBusy >> 24)) break;
    cmd = (uint8_t)(kPramBusy >> 24);
  }
  pramDirty_ = true;  // until this access has completed
  // 2. both FIFO status words in one read (0x30C..0x317: RD_CMD, WR_ADDR_LEN, WR_CMD),
  //    again (bounded) only while one of them is not ready yet
  bool ready = false;
  for (uint8_t i = 0; i < kMaxPolls && !ready; ++i) {
    access(kCmdRead, kRegPramRdCmd, b, 12);
    ready = true;
    for (uint8_t k = 0; k < 2; ++k)
      if (len[k] && !pramReady(b + 8 * k, dwords(len[k]))) ready = false;
  }
  if (!ready) return false;
  // 3. the data
  fifo(kCmdRead, rx, rxLen);
  fifo(kCmdWrite, const_cast<uint8_t*>(tx), txLen);  // access() only reads a write's buffer
  pramDirty_ = false;
  return true;
}

void Lan9252::startReset() {
  ++resets_;
  consecutive_ = 0;
  writeReg(kRegResetCtl, kResetDigital);
  deadlineUs_ = clock_.micros() + cfg_.readyTimeoutUs;
  state_ = State::WaitByteTest;
}

void Lan9252::lost() {
  snap_ = EscSnapshot();  // nothing we know about the ESC is trustworthy any more
  deadlineUs_ = clock_.micros() + cfg_.backoffUs;
  state_ = State::Backoff;
}

void Lan9252::noteError() {
  ++errors_;
  snap_.outputsValid = false;
  if (++consecutive_ >= cfg_.maxConsecutiveErrors) lost();
}

// AL status, SM watchdog and (on an error indication) the AL status code.
bool Lan9252::readStatus() {
  uint32_t wd = 0, al = 0;
  if (!readCsr(kEscWdStatusPd, 2, &wd) || !readCsr(kEscAlStatus, 2, &al) ||
      !validAlState((uint8_t)(al & 0x0Fu))) {
    // Garbage or a stuck busy flag: an all-ones/all-zeros MISO reads like this.
    snap_.op = false;
    snap_.watchdogOk = false;
    return false;
  }
  snap_.alStatus = (uint16_t)al;
  snap_.watchdogOk = (wd & 1u) != 0;
  snap_.op = (al & 0x0Fu) == (uint8_t)AlState::Op;
  if (al & 0x10u) {  // error indication: fetch the AL status code for diagnostics
    uint32_t code = 0;
    if (readCsr(kEscAlStatusCode, 2, &code)) snap_.alStatusCode = (uint16_t)code;
  } else {
    snap_.alStatusCode = 0;
  }
  return true;
}

void Lan9252::running(const uint8_t* tx, uint8_t txLen, uint8_t* rx, uint8_t rxLen,
                      uint32_t now) {
  snap_.outputsValid = false;
  if (statusDue_ || timeReached(now, nextStatusUs_)) {
    statusDue_ = true;  // stays due until a read succeeds
    if (!readStatus()) {
      noteError();
      return;
    }
    statusDue_ = false;
    nextStatusUs_ = now + kStatusPeriodUs;
  }
  // Outputs only in OP; inputs in every state so the master finds fresh data on
  // SAFEOP->OP.
  const uint8_t rl = snap_.op ? rxLen : 0;
  if (pram(rx, rl, tx, txLen)) {
    consecutive_ = 0;
    snap_.outputsValid = rl > 0;
  } else {
    statusDue_ = true;  // something is off: look at the chip's state next time
    noteError();
  }
}

void Lan9252::exchange(const uint8_t* tx, uint8_t txLen, uint8_t* rx, uint8_t rxLen) {
  const uint32_t now = clock_.micros();
  switch (state_) {
    case State::Reset:
      startReset();
      return;
    case State::WaitByteTest:
      // One probe per call: the chip needs a few ms after a digital reset.
      if (readReg(kRegByteTest) == kByteTestValue) {
        state_ = State::WaitReady;
      } else if (timeReached(now, deadlineUs_)) {
        ++errors_;
        lost();
      }
      return;
    case State::WaitReady:
      if (readReg(kRegHwCfg) & kHwCfgReady) {
        idRev_ = readReg(kRegIdRev);
        snap_.pdiReady = true;
        statusDue_ = true;
        pramDirty_ = false;  // fresh from a digital reset: both FIFOs idle
        state_ = State::Running;
      } else if (timeReached(now, deadlineUs_)) {
        ++errors_;
        lost();
      }
      return;
    case State::Running:
      running(tx, txLen, rx, rxLen, now);
      return;
    case State::Backoff:
      if (timeReached(now, deadlineUs_)) state_ = State::Reset;
      return;
  }
}

}  // namespace cc
