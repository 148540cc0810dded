#include "emu_esc.h"

#include <string.h>

namespace emu {

namespace {
const uint32_t kByteTest = 0x87654321UL;
const uint32_t kIdRev = 0x92520001UL;
const uint32_t kHwCfgReady = 1UL << 27;
}  // namespace

EmuEsc::EmuEsc(VirtualClock& clock) : clock_(clock) {
  memset(rdFifo_, 0, sizeof(rdFifo_));
  memset(own_, 0, sizeof(own_));
  powerOn();
}

void EmuEsc::attachMemory(uint8_t* mem, uint32_t size) {
  esc_ = mem;
  size_ = size;
  external_ = true;
}

void EmuEsc::powerOn() {
  digitalReset();
  resets_ = 0;
}

void EmuEsc::digitalReset() {
  ++resets_;
  readyAtUs_ = clock_.micros() + resetDelayUs_;
  csrData_ = csrCmd_ = 0;
  rdAddrLen_ = wrAddrLen_ = 0;
  rdBusy_ = wrBusy_ = false;
  rdCount_ = rdHead_ = 0;
  wrOffset_ = 0;
  // The EtherCAT core restarts in INIT; the master has to bring it up again. An attached
  // ESC memory belongs to its owner (the host emulator's ESC), which keeps the core state.
  if (external_) return;
  esc_[0x130] = 0x01;
  esc_[0x131] = 0;
  esc_[0x134] = esc_[0x135] = 0;
  esc_[0x440] = 0;
}

bool EmuEsc::ready() const { return cc::timeReached(clock_.micros(), readyAtUs_); }

void EmuEsc::spend(uint32_t ns) {
  totalNs_ += ns;
  clock_.advanceNs(ns);
}

void EmuEsc::setAlState(uint8_t state, bool error, uint16_t code) {
  esc_[0x130] = (uint8_t)((state & 0x0F) | (error ? 0x10 : 0));
  esc_[0x134] = (uint8_t)code;
  esc_[0x135] = (uint8_t)(code >> 8);
}

void EmuEsc::masterWriteOutputs(const void* data, uint16_t len, uint16_t addr) {
  if ((uint32_t)addr + len > size_) return;
  memcpy(esc_ + addr, data, len);
  lastOutputsUs_ = clock_.micros();  // a write to the SM0 area re-triggers the watchdog
  if (wdTimeUs_) esc_[0x440] = 1;
}

void EmuEsc::updateWatchdog() {
  if (wdTimeUs_ && (uint32_t)(clock_.micros() - lastOutputsUs_) >= wdTimeUs_) esc_[0x440] = 0;
}

void EmuEsc::masterReadInputs(void* data, uint16_t len, uint16_t addr) const {
  if ((uint32_t)addr + len > size_) return;
  memcpy(data, esc_ + addr, len);
}

void EmuEsc::select() {
  spend(kSelectNs);
  if (selected_) ++protocolErrors_;  // nested select: the driver lost track of CS
  ++transactions_;
  selected_ = true;
  phase_ = Phase::Cmd;
  byteIdx_ = 0;
}

void EmuEsc::deselect() {
  if (!selected_) ++protocolErrors_;
  // A write that stopped mid-DWORD is discarded, as on the real part.
  if (phase_ == Phase::Data && byteIdx_ != 0) ++protocolErrors_;
  selected_ = false;
  phase_ = Phase::Idle;
}

uint32_t EmuEsc::readRegister(uint16_t a) {
  if (a < 0x020) {  // read FIFO data port (aliased)
    if (rdCount_ == 0) {
      ++protocolErrors_;
      return 0;
    }
    uint32_t v = rdFifo_[rdHead_];
    rdHead_ = (uint8_t)((rdHead_ + 1u) & 15u);
    --rdCount_;
    if (rdCount_ == 0) rdBusy_ = false;
    return v;
  }
  if (a == 0x064) ++byteTestReads_;
  if (!ready()) return 0;  // before READY the PDI returns nothing useful
  switch (a) {
    case 0x050:
      return kIdRev;
    case 0x064:
      ++byteTestOk_;
      return kByteTest;
    case 0x074:
      ++hwCfgReady_;
      return kHwCfgReady;
    case 0x300:
      return csrData_;
    case 0x304:
      return csrCmd_;
    case 0x308:
      return rdAddrLen_;
    case 0x30C:
      return (rdBusy_ ? 0x80000000UL : 0) | (rdCount_ ? 1u : 0u) | ((uint32_t)rdCount_ << 8);
    case 0x310:
      return wrAddrLen_;
    case 0x314: {
      const uint8_t free = 16;  // the model drains the write FIFO instantly
      return (wrBusy_ ? 0x80000000UL | 1u | ((uint32_t)free << 8) : 0);
    }
    default:
      return 0;
  }
}

void EmuEsc::writeRegister(uint16_t a, uint32_t v) {
  if (a >= 0x020 && a < 0x040) {  // write FIFO data port (aliased)
    if (!wrBusy_) {
      ++protocolErrors_;
      return;
    }
    const uint16_t base = (uint16_t)(wrAddrLen_ & 0xFFFFu);
    const uint16_t len = (uint16_t)(wrAddrLen_ >> 16);
    for (uint8_t i = 0; i < 4 && wrOffset_ < len; ++i, ++wrOffset_) {
      uint32_t at = (uint32_t)base + wrOffset_;
      if (at < size_) esc_[at] = (uint8_t)(v >> (8u * i));
    }
    if (wrOffset_ >= len) {
      wrBusy_ = false;
      lastWrite_.addr = base;
      lastWrite_.len = len;
      lastWrite_.atNs = clock_.nanos();
      for (uint16_t i = 0; i < len && i < sizeof(lastWrite_.data); ++i)
        lastWrite_.data[i] = (uint32_t)base + i < size_ ? esc_[base + i] : 0;
    }
    return;
  }
  if (!ready()) return;
  switch (a) {
    case 0x1F8:
      if (v & 1u) digitalReset();
      return;
    case 0x300:
      csrData_ = v;
      return;
    case 0x304: {
      csrCmd_ = v & ~0x80000000UL;  // completes immediately
      if (!(v & 0x80000000UL)) return;
      ++csrAccesses_;
      const uint16_t addr = (uint16_t)(v & 0xFFFFu);
      const uint8_t size = (uint8_t)((v >> 16) & 7u);
      if ((size != 1 && size != 2 && size != 4) || (uint32_t)addr + size > size_) {
        ++protocolErrors_;
        return;
      }
      if (v & 0x40000000UL) {
        ++csrReads_;
        if (addr == 0x130) ++alReads_;
        updateWatchdog();
        uint32_t d = 0;
        for (uint8_t i = 0; i < size; ++i) d |= (uint32_t)esc_[addr + i] << (8u * i);
        csrData_ = d;
      } else {
        for (uint8_t i = 0; i < size; ++i) esc_[addr + i] = (uint8_t)(csrData_ >> (8u * i));
      }
      return;
    }
    case 0x308:
      rdAddrLen_ = v;
      return;
    case 0x30C:
      if (v & 0x40000000UL) {  // abort
        rdBusy_ = false;
        rdCount_ = rdHead_ = 0;
      } else if (v & 0x80000000UL) {
        const uint16_t base = (uint16_t)(rdAddrLen_ & 0xFFFFu);
        const uint16_t len = (uint16_t)(rdAddrLen_ >> 16);
        if (len == 0 || len > 64 || (uint32_t)base + len > size_) {
          ++protocolErrors_;
          return;
        }
        ++pramReads_;
        rdHead_ = 0;
        rdCount_ = (uint8_t)((len + 3u) / 4u);
        for (uint8_t w = 0; w < rdCount_; ++w) {
          uint32_t d = 0;
          for (uint8_t i = 0; i < 4; ++i) {
            uint32_t at = (uint32_t)base + w * 4u + i;
            if (at < (uint32_t)base + len) d |= (uint32_t)esc_[at] << (8u * i);
          }
          rdFifo_[w] = d;
        }
        rdBusy_ = true;
      }
      return;
    case 0x310:
      wrAddrLen_ = v;
      return;
    case 0x314:
      if (v & 0x40000000UL) {
        wrBusy_ = false;
        wrOffset_ = 0;
      } else if (v & 0x80000000UL) {
        const uint16_t len = (uint16_t)(wrAddrLen_ >> 16);
        if (len == 0 || len > 64) {
          ++protocolErrors_;
          return;
        }
        ++pramWrites_;
        wrOffset_ = 0;
        wrBusy_ = true;
      }
      return;
    default:
      return;
  }
}

uint8_t EmuEsc::transfer(uint8_t out) {
  spend(kByteNs);
  if (miso_ == Miso::Absent) return 0xFF;  // nothing on the bus: MISO pulled high
  if (!selected_) {
    ++protocolErrors_;
    return 0xFF;
  }
  ++spiBytes_;
  uint8_t in = 0xFF;
  switch (phase_) {
    case Phase::Cmd:
      cmd_ = out;
      phase_ = (out == 0x02 || out == 0x03) ? Phase::AddrHi : Phase::Ignore;
      if (phase_ == Phase::Ignore) ++protocolErrors_;
      break;
    case Phase::AddrHi:
      addr_ = (uint16_t)(out << 8);
      phase_ = Phase::AddrLo;
      break;
    case Phase::AddrLo:
      addr_ = (uint16_t)(addr_ | out);
      if (addr_ & 3u) ++protocolErrors_;  // the driver only does DWORD accesses
      addr_ &= 0x3FFCu;
      phase_ = Phase::Data;
      byteIdx_ = 0;
      break;
    case Phase::Data:
      if (cmd_ == 0x03) {
        if (byteIdx_ == 0) shift_ = readRegister(addr_);
        in = (uint8_t)(shift_ >> (8u * byteIdx_));
      } else {
        if (byteIdx_ == 0) shift_ = 0;
        shift_ |= (uint32_t)out << (8u * byteIdx_);
        if (byteIdx_ == 3) writeRegister(addr_, shift_);
      }
      if (++byteIdx_ == 4) {
        byteIdx_ = 0;
        addr_ = (uint16_t)(addr_ + 4u);
      }
      break;
    case Phase::Idle:
    case Phase::Ignore:
      break;
  }
  switch (miso_) {
    case Miso::AllOnes:
    case Miso::Absent:
      return 0xFF;
    case Miso::AllZeros:
      return 0x00;
    case Miso::Normal:
      break;
  }
  return in;
}

}  // namespace emu
