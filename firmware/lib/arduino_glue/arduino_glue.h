// Thin Arduino/AVR adapters for the cranecat HAL interfaces. AVR-only (declares nothing
// on the host); the applications never see Arduino APIs directly.
#pragma once

#if defined(ARDUINO)
#include <Arduino.h>
#include <SPI.h>
#include <avr/eeprom.h>
#include <stdint.h>

#include "clock.h"
#include "nv_store.h"
#include "serial_port.h"
#include "spi_bus.h"

namespace cc {

class ArduinoClock : public Clock {
 public:
  uint32_t micros() const override { return ::micros(); }
};

// LAN9252 on the EasyCAT shield: SPI mode 0, 8 MHz, MSB first, chip select on pin 9.
// The LAN9252 is the only SPI device, so the bus settings are applied once in begin()
// and CS is driven through the port register (digitalWrite costs ~3 us per edge, and an
// exchange has ~30 CS cycles).
class ArduinoSpi : public SpiBus {
 public:
  // constexpr: a global ArduinoSpi is constant-initialised (no constructor code, and the
  // SpiBus base vtable with its default transferBlock() is not pulled into the image).
  explicit constexpr ArduinoSpi(uint8_t csPin = 9) : cs_(csPin) {}
  void begin() {
    pinMode(cs_, OUTPUT);
    digitalWrite(cs_, HIGH);
    csPort_ = portOutputRegister(digitalPinToPort(cs_));
    csMask_ = digitalPinToBitMask(cs_);
    SPI.begin();
    SPI.beginTransaction(SPISettings(8000000UL, MSBFIRST, SPI_MODE0));
  }
  // Only loop() touches this port's other pins, so the read-modify-write is safe.
  void select() override { *csPort_ &= (uint8_t)~csMask_; }
  void deselect() override { *csPort_ |= csMask_; }
  uint8_t transfer(uint8_t out) override { return SPI.transfer(out); }
  // SPDR polled inline, next byte fetched while the current one shifts (spi_block.cpp).
  void transferBlock(const uint8_t* out, uint8_t* in, uint8_t len) override;

 private:
  uint8_t cs_;
  uint8_t csMask_ = 0;
  uint8_t unused_ = 0;
  volatile uint8_t* csPort_ = &unused_;  // harmless target until begin() ran
};

// USART0 (USB serial on both boards), 8N1, interrupt-driven, never blocks: write()
// hands over only what fits the TX ring. Replaces HardwareSerial/Serial, which cost
// ~0.7 KB of flash and 157 B of RAM on the Uno for features the diag link does not use.
// One instance only (it owns the USART0 vectors); implemented in uart_serial_port.cpp.
class UartSerialPort : public SerialPort {
 public:
  static const uint8_t kTxSize = 64;  // power of two; ~5.6 ms of 115200 baud
  static const uint8_t kRxSize = 32;  // power of two; > the longest request (24 + "?*HH\r\n")

  void begin(uint32_t baud);
  size_t availableForWrite() const override;
  size_t write(const uint8_t* data, size_t len) override;
  int available() const override;
  int read() override;
};

// AVR EEPROM. write() updates only changed bytes; each programmed byte takes ~3.4 ms, so
// callers that must not block write one byte at a time (see ZeroStore).
class EepromStore : public NvStore {
 public:
  void read(uint16_t addr, uint8_t* data, uint16_t len) const override {
    eeprom_read_block(data, (const void*)(uintptr_t)addr, len);
  }
  void write(uint16_t addr, const uint8_t* data, uint16_t len) override {
    for (uint16_t i = 0; i < len; ++i) eeprom_update_byte((uint8_t*)(uintptr_t)(addr + i), data[i]);
  }
};

// Reset flags (MCUSR bits: watchdog / brown-out / external / power-on) as the bootloader
// hands them over: MCUSR captured in .init3 (intact without a bootloader), OR r2 captured
// in .init0 when the bootloader is an Optiboot >= 4.6 (it clears MCUSR and passes the
// flags in r2). The stock Uno Optiboot 4.4 and the Mega's stk500v2 clear MCUSR and pass
// nothing, so behind them a watchdog reset cannot be told from any other: resetCause()
// is then 0 (docs/firmware-apps.md, "Watchdog reset cause").
uint8_t resetCause();
bool bootloaderPassesResetCause();  // last flash word = Optiboot version >= 4.6

}  // namespace cc

#endif  // ARDUINO
