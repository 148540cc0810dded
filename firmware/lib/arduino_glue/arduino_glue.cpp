#if defined(ARDUINO)
#include "arduino_glue.h"

#include <avr/pgmspace.h>
#include <avr/wdt.h>

// Reset flags as the board's bootloader leaves them. Without a bootloader (ISP-flashed)
// MCUSR still holds them. Optiboot >= 4.6 clears MCUSR and hands the flags over in r2,
// which the C start-up code does not touch before .init0 ends. The stock Uno Optiboot 4.4
// and the Mega's stk500v2 clear MCUSR and pass nothing: r2 then holds whatever the
// application had in it, so r2 is only taken when the last flash word is an Optiboot
// version >= 4.6 (stk500v2 leaves it erased, 0xFFFF; 4.4 stores 0x0404).
extern "C" {
uint8_t cc_boot_r2 __attribute__((section(".noinit"), used));
uint8_t cc_mcusr __attribute__((section(".noinit"), used));
}

extern "C" void cc_capture_r2(void) __attribute__((naked, used, section(".init0")));
extern "C" void cc_capture_r2(void) { __asm__ __volatile__("sts cc_boot_r2, r2"); }

// .init3 (after the stack and r1 are set up, before any constructor): MCUSR, then the
// watchdog off, so a watchdog reset cannot turn into a reset loop while setup() runs.
extern "C" void cc_capture_reset_cause(void) __attribute__((naked, used, section(".init3")));
extern "C" void cc_capture_reset_cause(void) {
  cc_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

namespace cc {

namespace {
const uint16_t kOptibootR2Version = 0x0406;  // first Optiboot that passes the flags in r2

uint16_t lastFlashWord() {
#if FLASHEND > 0xFFFF
  return pgm_read_word_far((uint32_t)FLASHEND - 1u);
#else
  return pgm_read_word((uint16_t)(FLASHEND - 1u));
#endif
}
}  // namespace

bool bootloaderPassesResetCause() {
  const uint16_t v = lastFlashWord();
  return v != 0xFFFFu && v >= kOptibootR2Version;
}

uint8_t resetCause() {
  return bootloaderPassesResetCause() ? (uint8_t)(cc_mcusr | cc_boot_r2) : cc_mcusr;
}

}  // namespace cc

#endif  // ARDUINO
