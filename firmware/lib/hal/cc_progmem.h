// Constant tables in flash on AVR (RAM is scarce: 2 KB on the Uno), plain const on host.
#pragma once
#include <stdint.h>

#if defined(ARDUINO) || defined(__AVR__)
#include <avr/pgmspace.h>
#define CC_PROGMEM PROGMEM
#define CC_PGM_BYTE(p) pgm_read_byte(p)
#define CC_PGM_WORD(p) pgm_read_word(p)
#else
#define CC_PROGMEM
#define CC_PGM_BYTE(p) (*(const uint8_t*)(p))
#define CC_PGM_WORD(p) (*(const uint16_t*)(p))
#endif
