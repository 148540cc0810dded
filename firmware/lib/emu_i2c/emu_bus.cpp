// Host-only (never built into a firmware image).
#if !defined(ARDUINO)
#include "emu_bus.h"

#include "emu_devices.h"

namespace emu {

using cc::I2cStatus;

// ---- Device presence ---------------------------------------------------------------------

void Device::setPresent(bool present) {
  if (present && !present_) {
    powerOnReset();  // returning from absence = power-on
    ++powerOns_;
  }
  present_ = present;
}

void Device::scheduleAbsence(uint32_t fromUs, uint32_t toUs) {
  hasWindow_ = true;
  absentFromUs_ = fromUs;
  absentToUs_ = toUs;
}

void Device::updatePresence(uint32_t nowUs) {
  if (!hasWindow_) return;
  bool started = (int32_t)(nowUs - absentFromUs_) >= 0;
  bool ended = (int32_t)(nowUs - absentToUs_) >= 0;
  if (started && !ended) {
    setPresent(false);
  } else if (ended) {
    setPresent(true);
    hasWindow_ = false;  // window over: manual setPresent() rules again
  }
}

// ---- Bus ---------------------------------------------------------------------------------

EmuBus::EmuBus(VirtualClock& clock, uint32_t clockHz, uint32_t timeoutUs)
    : clock_(clock), clockHz_(clockHz), timeoutUs_(timeoutUs) {
  for (uint8_t i = 0; i < kMaxDevices; ++i) devs_[i] = 0;
}

bool EmuBus::attach(Device& dev) {
  if (count_ >= kMaxDevices) return false;
  dev.mux_ = 0;
  devs_[count_++] = &dev;
  return true;
}

bool EmuBus::attach(Device& dev, EmuTca9548a& mux, uint8_t channel) {
  if (count_ >= kMaxDevices || channel >= 8) return false;
  dev.mux_ = &mux;
  dev.channel_ = channel;
  devs_[count_++] = &dev;
  return true;
}

bool EmuBus::visible(const Device& d) const {
  if (!d.present_) return false;
  if (d.mux_ == 0) return true;
  // Downstream of a switch: the switch must be powered and the channel enabled.
  return visible(*d.mux_) && ((d.mux_->mask() >> d.channel_) & 1u);
}

void EmuBus::spend(uint64_t ns) {
  clock_.advanceNs(ns);
  busyNs_ += ns;
  lastNs_ += ns;
}

void EmuBus::tickDevices() {
  uint32_t now = clock_.micros();
  for (uint8_t i = 0; i < count_; ++i) {
    devs_[i]->updatePresence(now);
    if (devs_[i]->present_) devs_[i]->tick(clock_.nanos());
  }
}

void EmuBus::idle(uint32_t us) {
  clock_.advanceUs(us);
  tickDevices();
}

I2cStatus EmuBus::transact(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r,
                           uint8_t rlen, bool doWrite, bool doRead) {
  if (wlen > 32 || rlen > 32) return I2cStatus::TooLong;  // Wire buffer
  lastNs_ = 0;
  ++transactions_;
  tickDevices();
  const uint64_t timeoutNs = (uint64_t)timeoutUs_ * 1000u;
  if (sdaStuck_) {
    // START cannot be generated; Wire's timeout fires.
    spend(timeoutNs);
    return I2cStatus::Timeout;
  }

  Device* hit[kMaxDevices];
  uint8_t n = 0;
  for (uint8_t i = 0; i < count_; ++i) {
    if (devs_[i]->address_ == addr && visible(*devs_[i])) hit[n++] = devs_[i];
  }
  uint32_t bits = 1u + 9u;  // START + address byte
  if (n == 0) {
    spend(bitsToNs(bits + 1u));
    return I2cStatus::AddrNack;
  }
  Device& p = *hit[0];  // faults are taken from the first responder
  Faults& f = p.faults;
  Faults none;
  if (f.after) {
    --f.after;
    return deliver(hit, n, w, wlen, r, rlen, doWrite, doRead, none, bits, timeoutNs);
  }
  return deliver(hit, n, w, wlen, r, rlen, doWrite, doRead, f, bits, timeoutNs);
}

I2cStatus EmuBus::deliver(Device** hit, uint8_t n, const uint8_t* w, uint8_t wlen,
                                uint8_t* r, uint8_t rlen, bool doWrite, bool doRead,
                                Faults& f, uint32_t bits, uint64_t timeoutNs) {
  if (f.addrNack) {
    if (f.addrNack != Faults::kForever) --f.addrNack;
    spend(bitsToNs(bits + 1u));
    return I2cStatus::AddrNack;
  }
  if (f.timeouts) {
    if (f.timeouts != Faults::kForever) --f.timeouts;
    spend(timeoutNs);  // SCL held low; Wire gives up and resets the TWI block
    return I2cStatus::Timeout;
  }
  if (f.sdaStuckNext) {
    f.sdaStuckNext = false;
    sdaStuck_ = true;
    stuckReleaseClocks_ = f.sdaReleaseClocks;
    spend(timeoutNs);
    return I2cStatus::Timeout;
  }
  for (uint8_t k = 0; k < n; ++k) {
    ++hit[k]->transactions_;
    if (doWrite) hit[k]->bytesWritten_ += wlen;
    if (doRead) hit[k]->bytesRead_ += rlen;
  }

  if (doWrite) {
    for (uint8_t k = 0; k < n; ++k) hit[k]->onStart(false, clock_.nanos());
    for (uint8_t i = 0; i < wlen; ++i) {
      bits += 9u;
      bool ack = false;
      if (f.dataNack) {
        if (f.dataNack != Faults::kForever) --f.dataNack;
      } else {
        for (uint8_t k = 0; k < n; ++k) ack = hit[k]->onWrite(w[i], i == 0) || ack;
      }
      if (!ack) {
        for (uint8_t k = 0; k < n; ++k) hit[k]->onStop();
        spend(bitsToNs(bits + 1u));
        return I2cStatus::DataNack;
      }
    }
  }
  if (doRead) {
    if (doWrite) bits += 1u + 9u;  // repeated START + address byte
    for (uint8_t k = 0; k < n; ++k) hit[k]->onStart(true, clock_.nanos());
    for (uint8_t i = 0; i < rlen; ++i) {
      bits += 9u;
      uint8_t v = 0xFF;  // open drain: several drivers give the wired AND
      for (uint8_t k = 0; k < n; ++k) v &= hit[k]->onRead();
      if (f.corruptReads) {
        if (f.corruptReads != Faults::kForever) --f.corruptReads;
        v = f.corruptReplace ? f.corruptMask : (uint8_t)(v ^ f.corruptMask);
      }
      r[i] = v;
    }
  }
  for (uint8_t k = 0; k < n; ++k) hit[k]->onStop();
  spend(bitsToNs(bits + 1u));  // + STOP
  return I2cStatus::Ok;
}

bool EmuBus::byteStart(uint8_t addr, bool read) {
  tickDevices();
  Device* hit[kMaxDevices];
  uint8_t n = 0;
  for (uint8_t i = 0; i < count_; ++i) {
    if (devs_[i]->address_ == addr && visible(*devs_[i])) hit[n++] = devs_[i];
  }
  // A repeated START to another device ends the previous one's part of the transaction.
  for (uint8_t k = 0; k < curN_; ++k) {
    bool again = false;
    for (uint8_t j = 0; j < n; ++j) again = again || hit[j] == cur_[k];
    if (!again) cur_[k]->onStop();
  }
  const bool repeated = curOpen_;
  curN_ = 0;
  curOpen_ = true;
  if (!repeated) ++transactions_;
  if (n == 0) return false;
  Faults& f = hit[0]->faults;  // faults are taken from the first responder
  curFaults_ = &f;
  if (!repeated && f.after) {
    --f.after;
    curFaults_ = 0;
  } else if (f.addrNack) {
    if (f.addrNack != Faults::kForever) --f.addrNack;
    return false;
  }
  for (uint8_t k = 0; k < n; ++k) {
    if (!repeated) ++hit[k]->transactions_;
    hit[k]->onStart(read, clock_.nanos());
    cur_[k] = hit[k];
  }
  curN_ = n;
  curFirst_ = !read;
  return true;
}

bool EmuBus::byteWrite(uint8_t byte) {
  if (curN_ == 0) return false;
  if (curFaults_ && curFaults_->dataNack) {
    if (curFaults_->dataNack != Faults::kForever) --curFaults_->dataNack;
    return false;
  }
  bool ack = false;
  for (uint8_t k = 0; k < curN_; ++k) {
    ++cur_[k]->bytesWritten_;
    ack = cur_[k]->onWrite(byte, curFirst_) || ack;
  }
  curFirst_ = false;
  return ack;
}

uint8_t EmuBus::byteRead() {
  uint8_t v = 0xFF;  // open drain: several drivers give the wired AND
  for (uint8_t k = 0; k < curN_; ++k) {
    ++cur_[k]->bytesRead_;
    v &= cur_[k]->onRead();
  }
  if (curN_ && curFaults_ && curFaults_->corruptReads) {
    Faults& f = *curFaults_;
    if (f.corruptReads != Faults::kForever) --f.corruptReads;
    v = f.corruptReplace ? f.corruptMask : (uint8_t)(v ^ f.corruptMask);
  }
  return v;
}

void EmuBus::byteStop() {
  for (uint8_t k = 0; k < curN_; ++k) cur_[k]->onStop();
  curN_ = 0;
  curOpen_ = false;
  curFaults_ = 0;
}

I2cStatus EmuBus::write(uint8_t addr, const uint8_t* data, uint8_t len) {
  return transact(addr, data, len, 0, 0, true, false);
}

I2cStatus EmuBus::read(uint8_t addr, uint8_t* data, uint8_t len) {
  if (len == 0) return I2cStatus::TooLong;
  return transact(addr, 0, 0, data, len, false, true);
}

I2cStatus EmuBus::writeRead(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r,
                            uint8_t rlen) {
  if (rlen == 0) return I2cStatus::TooLong;
  return transact(addr, w, wlen, r, rlen, true, true);
}

I2cStatus EmuBus::clearBus() {
  ++clears_;
  lastNs_ = 0;
  uint32_t clocks = 0;
  if (sdaStuck_) {
    bool clearable = stuckReleaseClocks_ >= 1 && stuckReleaseClocks_ <= 9;
    clocks = clearable ? stuckReleaseClocks_ : 9u;
    if (clearable) sdaStuck_ = false;
  }
  clearClocks_ += clocks;
  // clocks + STOP + the SDA checks, then Wire re-begin.
  spend((uint64_t)(clocks + 2u) * clearClockNs_);
  return sdaStuck_ ? I2cStatus::BusStuck : I2cStatus::Ok;
}

}  // namespace emu
#endif  // !ARDUINO
