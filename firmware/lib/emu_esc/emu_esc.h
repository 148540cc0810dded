// Host-only model of a LAN9252 as seen over its SPI PDI, for native tests.
//
// Modelled: serial read/write instructions with address auto-increment (also across
// several registers, e.g. 0x308..0x317 programmed in one write), BYTE_TEST,
// HW_CFG.READY after a digital reset (configurable delay), ID_REV, the CSR window
// (0x300/0x304) onto a 8 KB ESC address space (registers + process RAM), and the
// process RAM read/write FIFOs (0x000/0x020, command/address registers 0x308..0x314).
// The test plays the EtherCAT master: it sets the AL state, the SM watchdog, writes
// the output SyncManager area and reads the input area.
//
// Time: every SPI byte costs kByteNs (8 MHz clock) plus kSelectNs per CS cycle, added
// to the shared VirtualClock (emu_i2c), so ESC traffic shows up in loop-time budgets.
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "spi_bus.h"
#include "virtual_clock.h"

namespace emu {

class EmuEsc : public cc::SpiBus {
 public:
  static const uint32_t kByteNs = 1000;    // 8 bits at 8 MHz
  static const uint32_t kSelectNs = 500;   // CS setup/hold + MCU overhead
  static const uint16_t kEscSize = 0x2000; // registers 0x0000..0x0FFF, PRAM 0x1000..0x1FFF

  // Fault injection: Absent = no chip (nothing decoded, MISO high); AllOnes/AllZeros =
  // chip receives but its MISO line is stuck.
  enum class Miso : uint8_t { Normal, AllOnes, AllZeros, Absent };

  explicit EmuEsc(VirtualClock& clock);

  // SpiBus
  void select() override;
  void deselect() override;
  uint8_t transfer(uint8_t out) override;

  // ---- master / test side -------------------------------------------------
  void setAlState(uint8_t state, bool error = false, uint16_t code = 0);
  uint8_t alState() const { return esc_[0x130] & 0x0F; }
  void setWatchdogOk(bool ok) { esc_[0x440] = ok ? 1 : 0; }
  // Automatic SM watchdog (as the ESC does it): expires when the master has not written
  // the outputs for `us`; 0 = manual control through setWatchdogOk().
  void setWatchdogTimeUs(uint32_t us) { wdTimeUs_ = us; }
  void masterWriteOutputs(const void* data, uint16_t len, uint16_t addr = 0x1000);
  void masterReadInputs(void* data, uint16_t len, uint16_t addr = 0x1200) const;
  uint8_t* escMemory() { return esc_; }
  // Use `mem` (size bytes, ESC addresses from 0) as the ESC's memory instead of the
  // built-in 8 KB: the host emulator's EtherCAT side owns process RAM, AL status and the
  // SM watchdog there, the PDI model only reads and writes them.
  void attachMemory(uint8_t* mem, uint32_t size);
  void setMiso(Miso m) { miso_ = m; }
  void setResetDelayUs(uint32_t us) { resetDelayUs_ = us; }
  // Power-on: chip not ready until resetDelayUs after construction/powerOn().
  void powerOn();

  // ---- statistics ----------------------------------------------------------
  uint32_t digitalResets() const { return resets_; }
  uint32_t pramReads() const { return pramReads_; }
  uint32_t pramWrites() const { return pramWrites_; }
  uint32_t csrAccesses() const { return csrAccesses_; }
  uint32_t protocolErrors() const { return protocolErrors_; }  // malformed accesses seen
  uint32_t transactions() const { return transactions_; }      // CS low..high cycles
  uint32_t spiBytes() const { return spiBytes_; }              // bytes clocked while selected
  uint64_t busyNs() const { return totalNs_; }
  uint32_t byteTestReads() const { return byteTestReads_; }
  uint32_t byteTestOkReads() const { return byteTestOk_; }    // after READY
  uint32_t hwCfgReadyReads() const { return hwCfgReady_; }
  uint32_t csrReads() const { return csrReads_; }
  uint32_t csrWrites() const { return csrAccesses_ - csrReads_; }
  uint32_t alStatusReads() const { return alReads_; }         // CSR reads of 0x130
  // The last completed process RAM write (the firmware's inputs image).
  struct PramWrite {
    uint16_t addr;
    uint16_t len;
    uint64_t atNs;
    uint8_t data[64];
  };
  const PramWrite& lastPramWrite() const { return lastWrite_; }

 private:
  enum class Phase : uint8_t { Idle, Cmd, AddrHi, AddrLo, Data, Ignore };
  bool ready() const;
  uint32_t readRegister(uint16_t addr);           // DWORD-aligned
  void writeRegister(uint16_t addr, uint32_t v);  // DWORD-aligned
  void spend(uint32_t ns);
  void digitalReset();
  void updateWatchdog();

  VirtualClock& clock_;
  uint64_t totalNs_ = 0;

  // SPI transaction decoding
  Phase phase_ = Phase::Idle;
  bool selected_ = false;
  uint8_t cmd_ = 0;
  uint16_t addr_ = 0;
  uint32_t shift_ = 0;   // DWORD being read/written
  uint8_t byteIdx_ = 0;

  // chip state
  uint32_t readyAtUs_ = 0;
  uint32_t wdTimeUs_ = 0;
  uint32_t lastOutputsUs_ = 0;
  uint32_t resetDelayUs_ = 2000;
  Miso miso_ = Miso::Normal;
  uint32_t csrData_ = 0;
  uint32_t csrCmd_ = 0;
  uint32_t rdAddrLen_ = 0, wrAddrLen_ = 0;
  bool rdBusy_ = false, wrBusy_ = false;
  uint32_t rdFifo_[16];
  uint8_t rdCount_ = 0, rdHead_ = 0;
  uint16_t wrOffset_ = 0;    // bytes written so far in the current PRAM write
  uint8_t own_[kEscSize];
  uint8_t* esc_ = own_;
  uint32_t size_ = kEscSize;
  bool external_ = false;

  uint32_t resets_ = 0, pramReads_ = 0, pramWrites_ = 0, csrAccesses_ = 0, protocolErrors_ = 0;
  uint32_t transactions_ = 0, spiBytes_ = 0;
  uint32_t byteTestReads_ = 0, byteTestOk_ = 0, hwCfgReady_ = 0, csrReads_ = 0, alReads_ = 0;
  PramWrite lastWrite_ = {};
};

}  // namespace emu
