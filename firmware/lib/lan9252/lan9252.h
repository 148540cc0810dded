// Microchip LAN9252 EtherCAT slave controller over SPI (EasyCAT shield: mode 0,
// 8 MHz, CS on pin 9). Process-data interface only: the SII EEPROM configures the
// SyncManagers (SM0 outputs @0x1000, SM1 inputs @0x1200), the master drives AL states.
//
// Never blocks: bring-up (digital reset, BYTE_TEST, HW_CFG.READY) is a state machine
// advanced by exchange(); busy/available flags are polled a bounded number of times
// (kMaxPolls SPI reads), and a PDI that stops answering sends the driver back to reset
// with a back-off.
//
// Lean exchange (one loop iteration in OP, ~80-110 SPI bytes in 4-5 transactions):
//   1. one write transaction programs PRAM_RD_ADDR_LEN, PRAM_RD_CMD, PRAM_WR_ADDR_LEN and
//      PRAM_WR_CMD (0x308..0x317 are contiguous, the SPI write auto-increments), which
//      starts the outputs read (only in OP; else RD_CMD = 0) and the inputs write at once;
//   2. one read transaction of 0x30C..0x317 returns both FIFO status words (polled again,
//      bounded, only if a FIFO is not ready yet; reserved bits must read 0);
//   3. the FIFO bursts (read 0x000, write 0x020, up to 8 DWORDs per transaction).
// AL status / AL status code / SM watchdog (CSR window, ~21 bytes each) are read every
// kStatusPeriodUs (10 ms) and right after any PDI error, not every iteration.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "esc.h"
#include "spi_bus.h"

namespace cc {

class Lan9252 : public Esc {
 public:
  // SPI instructions and system registers (LAN9252 data sheet, PDI register map).
  static const uint8_t kCmdWrite = 0x02;
  static const uint8_t kCmdRead = 0x03;
  static const uint16_t kRegRdFifo = 0x0000;      // process RAM read data FIFO
  static const uint16_t kRegWrFifo = 0x0020;      // process RAM write data FIFO
  static const uint16_t kRegIdRev = 0x0050;
  static const uint16_t kRegByteTest = 0x0064;
  static const uint16_t kRegHwCfg = 0x0074;
  static const uint16_t kRegResetCtl = 0x01F8;
  static const uint16_t kRegCsrData = 0x0300;
  static const uint16_t kRegCsrCmd = 0x0304;
  static const uint16_t kRegPramRdAddrLen = 0x0308;
  static const uint16_t kRegPramRdCmd = 0x030C;
  static const uint16_t kRegPramWrAddrLen = 0x0310;
  static const uint16_t kRegPramWrCmd = 0x0314;
  static const uint32_t kByteTestValue = 0x87654321UL;
  static const uint32_t kHwCfgReady = 1UL << 27;
  static const uint32_t kResetDigital = 1UL << 0;
  static const uint32_t kCsrBusy = 1UL << 31;
  static const uint32_t kCsrRead = 1UL << 30;
  static const uint32_t kPramBusy = 1UL << 31;
  static const uint32_t kPramAbort = 1UL << 30;
  static const uint32_t kPramAvail = 1UL << 0;
  // ESC (EtherCAT core) registers, reached through the CSR window.
  static const uint16_t kEscAlStatus = 0x0130;
  static const uint16_t kEscAlStatusCode = 0x0134;
  static const uint16_t kEscWdStatusPd = 0x0440;
  static const uint16_t kOutputsAddr = 0x1000;    // SM0 (master -> slave)
  static const uint16_t kInputsAddr = 0x1200;     // SM1 (slave -> master)

  static const uint8_t kMaxPolls = 8;             // busy/avail polls per access
  static const uint8_t kMaxPdoBytes = 64;         // the FIFO holds 16 DWORDs
  // AL status / watchdog are re-read this often. The output slave's 100 ms neutral budget
  // allows far more; 10 ms = one master cycle.
  static const uint32_t kStatusPeriodUs = 10000;

  enum class State : uint8_t { Reset, WaitByteTest, WaitReady, Running, Backoff };

  struct Config {
    uint32_t readyTimeoutUs;  // reset -> BYTE_TEST + READY must take less than this
    uint32_t backoffUs;       // after a failed bring-up / lost PDI, wait before reset
    uint8_t maxConsecutiveErrors;  // PDI errors in a row that mean "chip lost"
  };
  static Config defaultConfig() {
    Config c;
    c.readyTimeoutUs = 200000;
    c.backoffUs = 50000;
    c.maxConsecutiveErrors = 3;
    return c;
  }

  Lan9252(SpiBus& spi, const Clock& clock, const Config& config = defaultConfig())
      : spi_(spi), clock_(clock), cfg_(config) {}

  void exchange(const uint8_t* tx, uint8_t txLen, uint8_t* rx, uint8_t rxLen) override;
  const EscSnapshot& snapshot() const override { return snap_; }
  uint16_t pdiErrors() const override { return errors_; }
  uint16_t resets() const override { return resets_; }

  State state() const { return state_; }
  uint32_t idRev() const { return idRev_; }

  // Raw PDI access (also used by tests). Register values are little-endian on the wire.
  uint32_t readReg(uint16_t addr);
  void writeReg(uint16_t addr, uint32_t value);
  // ESC core register through the CSR window; size 1, 2 or 4. false on a busy timeout.
  bool readCsr(uint16_t addr, uint8_t size, uint32_t* value);
  bool writeCsr(uint16_t addr, uint8_t size, uint32_t value);
  // Process RAM through the FIFOs: outputs (SM0 area, rxLen bytes, 0 = none) read into
  // rx and inputs (SM1 area, txLen bytes, 0 = none) written from tx in one combined
  // sequence; len <= kMaxPdoBytes each. false on a FIFO that never became ready.
  bool pram(uint8_t* rx, uint8_t rxLen, const uint8_t* tx, uint8_t txLen);

 private:
  void access(uint8_t cmd, uint16_t addr, uint8_t* buf, uint8_t len);
  bool pollReg(uint16_t reg, uint32_t mask, uint32_t want, uint32_t* last);
  void fifo(uint8_t cmd, uint8_t* buf, uint8_t len);
  bool readStatus();
  void startReset();
  void lost();
  void noteError();
  void running(const uint8_t* tx, uint8_t txLen, uint8_t* rx, uint8_t rxLen, uint32_t now);

  SpiBus& spi_;
  const Clock& clock_;
  Config cfg_;
  EscSnapshot snap_;
  State state_ = State::Reset;
  uint32_t deadlineUs_ = 0;
  uint32_t idRev_ = 0;
  uint16_t errors_ = 0;
  uint16_t resets_ = 0;
  uint32_t nextStatusUs_ = 0;
  uint8_t consecutive_ = 0;
  bool statusDue_ = true;   // read AL/watchdog on the next exchange regardless of the period
  bool pramDirty_ = false;  // a PRAM access failed: abort both FIFOs before the next one
};

}  // namespace cc
