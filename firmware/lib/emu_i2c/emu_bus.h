// Host-only emulated I2C bus with a bus-time model and per-device fault injection.
//
// Time model (advances the VirtualClock): one bit = 1/clockHz; a transaction costs
// START(1) + 9 bits per byte incl. the address byte(s) + 1 for a repeated START + STOP(1).
// E.g. an AS5600 2-byte register read at 400 kHz:
//   S + [addr+W, reg] + Sr + [addr+R, 2 data] + P = 1 + 18 + 1 + 27 + 1 = 48 bits = 120 us.
// A transaction that times out costs the configured timeout once (AvrTwiBus bounds each
// single wait and ends the transaction at the first one that runs out).
//
// Topology: devices attach upstream or behind a TCA9548A channel; downstream devices are
// only visible while that channel is enabled (and the switch itself is powered).
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "i2c_bus.h"
#include "virtual_clock.h"

namespace emu {

class EmuBus;
class EmuTca9548a;

// Fault injection. Counters are "next N occurrences"; kForever never runs out.
struct Faults {
  static const uint32_t kForever = 0xFFFFFFFFu;
  // The counters below apply only after this many more transactions to this device have
  // passed untouched (a fault at exactly the (after+1)-th transaction).
  uint32_t after = 0;
  uint32_t addrNack = 0;      // NACK the address byte of the next N transactions
  uint32_t dataNack = 0;      // NACK the next N written data bytes
  uint32_t timeouts = 0;      // next N transactions hang (SCL stretched) until the timeout
  uint32_t corruptReads = 0;  // corrupt the next N read bytes:
  uint8_t corruptMask = 0xFF; //   XOR with corruptMask (bit flips) or, when
  bool corruptReplace = false;//   corruptReplace, replace by corruptMask (line stuck)
  // SDA stuck low: the next transaction to this device leaves SDA held low. The device
  // lets go after sdaReleaseClocks SCL clocks of a bus clear (1..9: clearable, 0 or >9:
  // permanent until unstickSda()).
  bool sdaStuckNext = false;
  uint8_t sdaReleaseClocks = 3;

  void clear() { *this = Faults(); }
};

class Device {
 public:
  explicit Device(uint8_t address) : address_(address) {}
  virtual ~Device() {}

  uint8_t address() const { return address_; }
  Faults faults;

  // Presence. Returning from absence is a power-on: registers back at reset values.
  void setPresent(bool present);
  bool present() const { return present_; }
  // Absent in [fromUs, toUs) of virtual time ("absent at boot" = from 0; "vanish then
  // return" = a later window). Evaluated by the bus before every transaction.
  void scheduleAbsence(uint32_t fromUs, uint32_t toUs);
  void updatePresence(uint32_t nowUs);

  uint32_t transactions() const { return transactions_; }
  uint32_t powerOns() const { return powerOns_; }
  uint32_t bytesWritten() const { return bytesWritten_; }  // data bytes, incl. pointers
  uint32_t bytesRead() const { return bytesRead_; }

  // Protocol hooks, called by the bus while the device is visible.
  virtual void powerOnReset() = 0;
  virtual void onStart(bool read, uint64_t nowNs) { (void)read; (void)nowNs; }
  virtual bool onWrite(uint8_t byte, bool first) = 0;  // return ACK
  virtual uint8_t onRead() = 0;
  virtual void onStop() {}
  virtual void tick(uint64_t nowNs) { (void)nowNs; }   // time-driven behaviour

 private:
  friend class EmuBus;
  uint8_t address_;
  bool present_ = true;
  bool hasWindow_ = false;
  uint32_t absentFromUs_ = 0;
  uint32_t absentToUs_ = 0;
  uint32_t transactions_ = 0;
  uint32_t powerOns_ = 0;
  uint32_t bytesWritten_ = 0;
  uint32_t bytesRead_ = 0;
  EmuTca9548a* mux_ = 0;
  uint8_t channel_ = 0;
};

class EmuBus : public cc::I2cBus {
 public:
  static const uint8_t kMaxDevices = 16;

  explicit EmuBus(VirtualClock& clock, uint32_t clockHz = 400000u,
                  uint32_t timeoutUs = 1000u);

  bool attach(Device& dev);                                  // upstream
  bool attach(Device& dev, EmuTca9548a& mux, uint8_t channel);

  void setClockHz(uint32_t hz) { clockHz_ = hz; }
  uint32_t clockHz() const { return clockHz_; }
  void setTimeoutUs(uint32_t us) { timeoutUs_ = us; }
  // Bit-bang clock period used by clearBus() (TwoWireBus uses ~10 us per clock).
  void setClearClockNs(uint32_t ns) { clearClockNs_ = ns; }

  // The bus-time model, exposed so tests and tools compute the same figure.
  uint64_t bitNs() const { return 1000000000ull / clockHz_; }
  static uint32_t writeBits(uint8_t wlen) { return 1u + 9u * (1u + wlen) + 1u; }
  static uint32_t readBits(uint8_t rlen) { return 1u + 9u * (1u + rlen) + 1u; }
  static uint32_t writeReadBits(uint8_t wlen, uint8_t rlen) {
    return 1u + 9u * (1u + wlen) + 1u + 9u * (1u + rlen) + 1u;
  }
  uint64_t bitsToNs(uint32_t bits) const { return (uint64_t)bits * 1000000000ull / clockHz_; }

  // cc::I2cBus
  cc::I2cStatus write(uint8_t addr, const uint8_t* data, uint8_t len) override;
  cc::I2cStatus read(uint8_t addr, uint8_t* data, uint8_t len) override;
  cc::I2cStatus writeRead(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r,
                          uint8_t rlen) override;
  cc::I2cStatus clearBus() override;

  // Bus-level state and statistics.
  bool sdaStuck() const { return sdaStuck_; }
  void unstickSda() { sdaStuck_ = false; }
  uint32_t transactionCount() const { return transactions_; }
  uint32_t clearCount() const { return clears_; }
  uint32_t clearClocksTotal() const { return clearClocks_; }
  uint64_t lastTransactionNs() const { return lastNs_; }
  uint64_t busyNs() const { return busyNs_; }
  // Advance time without bus traffic (the test's "rest of the loop") and let devices tick.
  void idle(uint32_t us);
  void tickDevices();

  // Byte-level access for a master that clocks the bus itself (the simavr harness: one
  // call per TWI event of the AVR, time kept by whoever sets the VirtualClock). The same
  // topology, presence and fault rules as the transactions above; no bus time is spent.
  // A START while one is open is a repeated START. Faults applied: addrNack, dataNack,
  // corruptReads (with `after`).
  bool byteStart(uint8_t addr, bool read);  // START/Sr + address byte: ACK?
  bool byteWrite(uint8_t byte);             // data byte: ACK?
  uint8_t byteRead();                       // the addressed devices' wired AND
  void byteStop();

 private:
  cc::I2cStatus transact(uint8_t addr, const uint8_t* w, uint8_t wlen, uint8_t* r,
                         uint8_t rlen, bool doWrite, bool doRead);
  // The transaction as the addressed devices see it, with the faults f applied.
  cc::I2cStatus deliver(Device** hit, uint8_t n, const uint8_t* w, uint8_t wlen, uint8_t* r,
                        uint8_t rlen, bool doWrite, bool doRead, Faults& f, uint32_t bits,
                        uint64_t timeoutNs);
  bool visible(const Device& d) const;
  void spend(uint64_t ns);

  VirtualClock& clock_;
  // byte-level session
  Device* cur_[kMaxDevices];
  uint8_t curN_ = 0;
  bool curOpen_ = false;
  bool curFirst_ = false;
  Faults* curFaults_ = 0;
  uint32_t clockHz_;
  uint32_t timeoutUs_;
  uint32_t clearClockNs_ = 10000;
  Device* devs_[kMaxDevices];
  uint8_t count_ = 0;
  bool sdaStuck_ = false;
  uint8_t stuckReleaseClocks_ = 0;
  uint32_t transactions_ = 0;
  uint32_t clears_ = 0;
  uint32_t clearClocks_ = 0;
  uint64_t lastNs_ = 0;
  uint64_t busyNs_ = 0;
};

}  // namespace emu
