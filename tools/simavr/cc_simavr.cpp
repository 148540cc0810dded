/*
 * cc_simavr — run a cranecat firmware image (.elf) in simavr for a fixed simulated time.
 *
 *   cc_simavr -m atmega2560 [-f 16000000] --ms 3000 [--esc none|ff|lan9252]
 *             [--uart FILE] [--report FILE] [--at MS:ACTION]... firmware.elf
 *
 * - UART0 TX is written byte for byte to --uart (default: stdout; libsimavr's own
 *   console prints are moved to stderr so stdout carries only the firmware's bytes);
 *   --uart-times FILE gets the simulated ms of every '$' (line start), one a line.
 * - I2C: by default nothing attached, every address NACKs. --i2c LIST attaches the
 *   project's device models (firmware/lib/emu_i2c, the ones the native tests use) to
 *   simavr's TWI irqs through an emu::EmuBus driven byte by byte (LIST: pca9685, tca9548a,
 *   as5600, mpu9250, vl53l0x, comma separated):
 *     pca9685  0x40 (EmuPca9685): register write counts and the register change log
 *     tca9548a 0x70 (EmuTca9548a)
 *     as5600   three at 0x36 behind mux channels 1..3 (implies tca9548a; EmuAs5600)
 *     mpu9250  0x68 (EmuMpu9250)
 *     vl53l0x  0x29 (EmuVl53l0x): a range every timing budget the firmware programs
 *   Address attempts (and acknowledgements) are counted per 7-bit address.
 * - SPI: --esc none   no chip: every byte reads 0x00,
 *        --esc ff     MISO stuck high (every byte reads 0xFF),
 *        --esc lan9252 the LAN9252 PDI model (firmware/lib/emu_esc, emu::EmuEsc) behind
 *          CS (D9; Mega PH6, Uno PB1) on the harness's ESC core memory; ready at
 *          power-on, after a RESET_CTL digital reset only after --ready-us.
 *        A master transfer completes after --spi-cycles (16 = 8 MHz) instead of
 *        simavr 1.6's fixed 100 us per byte (--slow-spi keeps simavr's timing).
 * - TWI: simavr 1.6 reports SLA+W with data-phase codes (NACK 0x30, ACK 0x28) and never
 *   clears TWINT when the program writes 1 to it (a polled master sees a stale flag); the
 *   harness rewrites the codes to 0x20 / 0x18 and clears TWINT as the silicon does
 *   (--raw-twi keeps simavr's behaviour). Bus timing (--twi-timing real, default): TWINT
 *   rises after the time TWBR / TWPS set, 9 SCL periods per address or data byte (incl.
 *   ACK), 1 per START and STOP (simavr alone: 9 us per byte whatever TWBR says;
 *   --twi-timing simavr keeps that). CC_SIMAVR_TWI_TRACE=1 traces the bus.
 * - Watchdog: every reset of the core (PC back at the reset vector) is counted and its
 *   time reported; a simavr "crash" (old watchdog behaviour) ends the run.
 *   --boot none|optiboot|optiboot44|stk500v2 reproduces what that bootloader hands over
 *   at each reset (MCUSR, r2, its version word at the end of flash; see boot_handover).
 * - Loop rate: every executed WDR instruction is counted per address; the address
 *   executed most often is the main-loop wdt_reset(), the intervals between its
 *   executions are the loop iteration times (min / p50 / p99 / max / mean).
 * - Long iterations (> 2 ms): PC samples every 128 cycles, reported per ELF function.
 * The report is one JSON object (--report FILE, default stderr).
 *
 * --at MS:ACTION (simulated milliseconds; may be repeated, any order):
 *   al=0x08          ESC core AL status (0x130, 16 bit)     alcode=0x001B  (0x134)
 *   wd=1|0           PD watchdog status 0x440 bit 0 (1 = running / not expired)
 *   pram=ADDR:HEX    write bytes into ESC memory, e.g. pram=0x1000:00009001
 *   hb=ADDR:PERIOD   increment the u16 at ADDR every PERIOD ms (hb=off stops)
 *   esc=off|on       the LAN9252 stops / starts answering (MISO reads 0x00)
 *   uart=TEXT        send TEXT to UART0 RX (\r \n escapes), one byte per 100 us
 *   enc1..3=RAW|off|on  AS5600 raw angle (0..4095), or the encoder vanishes / returns
 *   mag1..3=STATUS   AS5600 STATUS register (0x20 = MD, 0x30 = MD|ML, 0x00 = no magnet)
 *   pca=reset|off|on PCA9685 power cycle (every register to its power-on value) / absent
 *   imu=AX,AY,AZ,GX,GY,GZ  MPU9250 raw readings; imu=off|on
 *   tof=MM|off|on    VL53L0X distance in mm / absent / back
 *   scl=low|ok|stretch:US  SCL held low by a slave / released / every byte stretched by US
 *   wdreset          reset the core as the watchdog does (MCUSR = WDRF), then --boot's hand-over
 */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

extern "C" {
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_irq.h>
#include <avr_ioport.h>
#include <avr_spi.h>
#include <avr_twi.h>
#include <avr_uart.h>
}

#include <vector>

#include "emu_bus.h"
#include "emu_devices.h"
#include "emu_esc.h"
#include "virtual_clock.h"

/* One simulated board per thread: all harness state at file scope is BOARD (thread_local),
   so the shared library (cc_simavr_lib.cpp, the same code) runs each AVR with its own
   device models in a thread of its own; the command line runs one in its main thread. */
#define BOARD static thread_local

/* ------------------------------------------------------------------ utilities */

#ifdef CC_SIMAVR_LIB
/* the library reports a bad start to its caller instead of ending the process */
struct BoardError {
  char what[256];
};
#endif

[[noreturn]] static void die(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
#ifdef CC_SIMAVR_LIB
  BoardError e;
  vsnprintf(e.what, sizeof e.what, fmt, ap);
  va_end(ap);
  throw e;
#else
  fprintf(stderr, "cc_simavr: ");
  vfprintf(stderr, fmt, ap);
  fprintf(stderr, "\n");
  va_end(ap);
  exit(2);
#endif
}

static double now_wall(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static unsigned long parse_num(const char* s, const char* what) {
  char* end = 0;
  errno = 0;
  unsigned long v = strtoul(s, &end, 0);
  if (errno || end == s || (*end && *end != ':')) die("bad number for %s: '%s'", what, s);
  return v;
}

BOARD avr_t* g_avr;
BOARD uint64_t g_freq = 16000000;

static double cyc_ms(uint64_t c) { return (double)c * 1000.0 / (double)g_freq; }
static double cyc_us(uint64_t c) { return (double)c * 1e6 / (double)g_freq; }

/* ------------------------------------------------------------------ UART */

BOARD FILE* g_uart_out;
BOARD std::vector<uint8_t>* g_uart_capture; /* the library: TX bytes for its caller */
BOARD FILE* g_uart_times; /* --uart-times: simulated ms at which each '$' was sent */
BOARD uint64_t g_uart_bytes;

static void uart_tx_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  if (g_uart_out) fputc((int)(value & 0xFF), g_uart_out);
  if (g_uart_capture) g_uart_capture->push_back((uint8_t)value);
  ++g_uart_bytes;
  if (g_uart_times && (value & 0xFF) == '$') fprintf(g_uart_times, "%.3f\n", cyc_ms(g_avr->cycle));
}

typedef struct {
  uint64_t cycle;
  uint8_t byte;
} rx_byte_t;
BOARD rx_byte_t* g_rx;
BOARD size_t g_rx_len, g_rx_cap, g_rx_pos;
BOARD avr_irq_t* g_uart_in;

/* ------------------------------------------------------------------ I2C slave models */

/* Optional devices (--i2c pca9685,tca9548a,as5600,mpu9250,vl53l0x): the project's one
   model of each chip (firmware/lib/emu_i2c), on an emu::EmuBus driven byte by byte from
   simavr's TWI irqs: every master message (TWI_IRQ_OUTPUT: START+SLA, WRITE byte, READ
   request, STOP) becomes byteStart / byteWrite / byteRead / byteStop and is answered
   synchronously on TWI_IRQ_INPUT (ACK bit / read data), as the TWI expects. The models'
   VirtualClock follows the AVR's cycle counter. Addresses nobody claims are NACKed. */

#define LOG_MAX 4096

typedef struct {
  uint64_t cycle;
  uint8_t kind; /* 'L' LED channel, 'M' MODE1, 'P' PRESCALE, '2' MODE2, 'R' reset */
  uint8_t ch;
  uint16_t a, b;
} i2c_log_t;

BOARD i2c_log_t g_i2c_log[LOG_MAX];
BOARD uint32_t g_i2c_log_len, g_i2c_log_dropped;

BOARD emu::VirtualClock g_clock;

/* The models' time: the AVR's, before every call into a model. */
static void sync_clock(void) { g_clock.setNs(g_avr->cycle * 1000000000ull / g_freq); }

/* The PCA9685 model's register history, with the AVR cycle of each change. */
struct PcaLog : emu::EmuPca9685::ChangeLog {
  void pcaChanged(uint64_t nowNs, char kind, uint8_t ch, uint16_t a, uint16_t b) override {
    (void)nowNs; /* == the AVR's time: the clock was synced before the call */
    if (g_i2c_log_len >= LOG_MAX) {
      ++g_i2c_log_dropped;
      return;
    }
    i2c_log_t* e = &g_i2c_log[g_i2c_log_len++];
    e->cycle = g_avr->cycle;
    e->kind = (uint8_t)kind;
    e->ch = ch;
    e->a = a;
    e->b = b;
  }
};

#define N_ENC 3
BOARD emu::EmuBus g_bus(g_clock);
BOARD emu::EmuPca9685 g_pca;
BOARD emu::EmuTca9548a g_mux;
BOARD emu::EmuAs5600 g_enc[N_ENC];
BOARD emu::EmuMpu9250 g_mpu;
BOARD emu::EmuVl53l0x g_tof;
BOARD PcaLog g_pca_log;
BOARD int g_pca_on, g_mux_on, g_enc_on, g_mpu_on, g_tof_on;
BOARD uint16_t g_tof_mm = 500;
BOARD int16_t g_imu_raw[6] = {0, 0, 16384, 0, 0, 0}; /* ax ay az gx gy gz, raw counts */

/* imu= gives raw counts: hand the model the physical values that read back as exactly
   these counts at the full scales the firmware configured (GYRO_CONFIG, ACCEL_CONFIG). */
static void imu_apply(void) {
  const float alsb = (float)(16384 >> ((g_mpu.reg(0x1C) >> 3) & 3));
  const float glsb = 131.0f / (float)(1 << ((g_mpu.reg(0x1B) >> 3) & 3));
  g_mpu.setAccelG(g_imu_raw[0] / alsb, g_imu_raw[1] / alsb, g_imu_raw[2] / alsb);
  g_mpu.setGyroDps(g_imu_raw[3] / glsb, g_imu_raw[4] / glsb, g_imu_raw[5] / glsb);
}

/* An "off" action: the chip stops answering (loose connector), registers kept. */
static void set_answering(emu::Device& d, int on) {
  d.faults.addrNack = on ? 0 : emu::Faults::kForever;
}

BOARD int g_i2c_models;       /* any model attached */
BOARD int g_i2c_selected;     /* the current address was ACKed */
BOARD avr_irq_t* g_twi_in;
BOARD uint64_t g_i2c_acked, g_i2c_nacked, g_i2c_rbytes, g_i2c_wbytes;

static void twi_reply(uint8_t msg, uint8_t addr, uint8_t data) {
  avr_raise_irq(g_twi_in, avr_twi_irq_msg(msg, addr, data));
}

static int i2c_start(uint8_t sla) {
  sync_clock();
  if (g_mpu_on && (uint8_t)(sla >> 1) == g_mpu.address()) imu_apply();
  g_i2c_selected = g_bus.byteStart((uint8_t)(sla >> 1), (sla & 1) != 0);
  return g_i2c_selected;
}

static void i2c_end(void) {
  sync_clock();
  g_bus.byteStop();
  g_i2c_selected = 0;
}
/* ------------------------------------------------------------------ I2C master hook */

BOARD uint32_t g_twi_starts;
/* START (with its address) .. STOP of each transaction: the bus time the master saw */
BOARD int g_twi_in_txn;
BOARD uint64_t g_twi_txn_start, g_twi_txn_cycles, g_twi_txns;
BOARD uint32_t g_twi_addr_count[128];
BOARD uint32_t g_twi_addr_acked[128];
BOARD int g_twi_after_sla;   /* SLA+W sent, its status not seen yet: 1 NACKed, 2 ACKed */
BOARD int g_twi_fix = 1;     /* --raw-twi: keep simavr's status codes */
BOARD uint32_t g_twi_fixed;
BOARD uint32_t g_twi_sla_ack_fixed;
BOARD int g_twi_trace; /* CC_SIMAVR_TWI_TRACE=1: every TWI message and status on stderr */

static void twi_out_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  avr_twi_msg_irq_t m;
  m.u.v = value;
  const uint8_t msg = m.u.twi.msg;
  if (g_twi_trace)
    fprintf(stderr, "twi %.3f out msg=%02X addr=%02X data=%02X\n", cyc_ms(g_avr->cycle), msg,
            m.u.twi.addr, m.u.twi.data);
  /* the master announces SLA+R/W with a START message carrying the address byte */
  if ((msg & TWI_COND_START) && m.u.twi.addr) {
    if (!g_twi_in_txn) g_twi_txn_start = g_avr->cycle;
    g_twi_in_txn = 1;
    ++g_twi_starts;
    const uint8_t a7 = (uint8_t)((m.u.twi.addr >> 1) & 0x7F);
    ++g_twi_addr_count[a7];
    int ack = g_i2c_models && i2c_start(m.u.twi.addr);
    if (ack) {
      ++g_twi_addr_acked[a7];
      ++g_i2c_acked;
      twi_reply(TWI_COND_ACK, m.u.twi.addr, 1);
    } else {
      ++g_i2c_nacked;
    }
    g_twi_after_sla = (m.u.twi.addr & 1) ? 0 : ack ? 2 : 1;
    return;
  }
  if (msg & TWI_COND_STOP) {
    if (g_twi_in_txn) {
      g_twi_txn_cycles += g_avr->cycle - g_twi_txn_start;
      ++g_twi_txns;
    }
    g_twi_in_txn = 0;
    g_twi_after_sla = 0;
    if (g_i2c_models) i2c_end();
    return;
  }
  if (msg & (TWI_COND_WRITE | TWI_COND_READ)) g_twi_after_sla = 0;
  if (!g_i2c_selected) return;
  sync_clock();
  if (msg & TWI_COND_WRITE) {
    const bool ack = g_bus.byteWrite(m.u.twi.data);
    ++g_i2c_wbytes;
    if (ack) twi_reply(TWI_COND_ACK, m.u.twi.addr, 1);
  } else if (msg & TWI_COND_READ) {
    const uint8_t v = g_bus.byteRead(); /* open drain: the selected slaves' wired AND */
    ++g_i2c_rbytes;
    twi_reply(TWI_COND_READ, m.u.twi.addr, v);
  }
}

BOARD uint32_t g_twi_status[256]; /* TWSR values the TWI reported (0x20 SLA+W NACK, ...) */

/* simavr 1.6 reports the SLA+W phase with the data-phase codes: 0x30 (data byte NACKed)
   instead of 0x20 (SLA+W NACKed), and 0x28 (data ACKed) instead of 0x18 (SLA+W ACKed).
   An absent device would look like a data NACK to Wire (endTransmission() == 3, not 2),
   and a present one fails a driver that checks for 0x18 (AvrTwiBus). The first status
   after an SLA+W is rewritten to what the silicon reports. SLA+R codes are right. */
#define TWSR_ADDR 0xB9
static void twi_status_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  uint8_t st = (uint8_t)(value & 0xF8);
  if (g_twi_trace) fprintf(stderr, "twi %.3f status %02X\n", cyc_ms(g_avr->cycle), st);
  if (g_twi_fix && ((g_twi_after_sla == 1 && st == 0x30) || (g_twi_after_sla == 2 && st == 0x28))) {
    st = st == 0x30 ? 0x20 : 0x18;
    g_avr->data[TWSR_ADDR] = (uint8_t)((g_avr->data[TWSR_ADDR] & 0x07) | st);
    if (st == 0x20) ++g_twi_fixed;
    else ++g_twi_sla_ack_fixed;
  }
  if (st != 0x08 && st != 0x10) g_twi_after_sla = 0;
  ++g_twi_status[st];
}

/* simavr 1.6 declares TWINT "sticky" (raise_sticky) and never clears it when the program
   writes a 1 to it: an interrupt-driven master (Wire) does not notice, but a polled one
   (AvrTwiBus: write TWCR, wait for TWINT) sees TWINT still set and the previous status.
   On the silicon writing TWINT = 1 clears the flag and starts the next bus operation;
   this write hook (called after simavr's own TWCR handler) does that. */
#define TWCR_ADDR 0xBC
#define TWBR_ADDR 0xB8
#define TWCR_TWSTA 0x20
#define TWCR_TWSTO 0x10
#define TWCR_TWEN 0x04
BOARD uint64_t g_twint_cleared;

/* Bus timing of the TWI. simavr 1.6 raises TWINT a fixed time after each TWCR write
   (START at once, an address or data byte after 9 us) whatever TWBR / TWPS say, ~2.5x
   faster than a 400 kHz bus. With --twi-timing real (default) the harness moves simavr's
   pending TWINT/status timer to the silicon's time: one SCL period is
   16 + 2 * TWBR * 4^TWPS CPU cycles; START / repeated START take 1 period, an address or
   data byte 9 (8 bits + ACK), STOP + START together 2, and after a STOP TWSTO stays set
   for 1 period (the drivers wait for it). Clock stretching adds --at MS:scl=stretch:US to every byte;
   scl=low holds SCL low (no TWINT ever: the master's timeout, and SCL reads low on the
   pin for the bus clear); scl=ok ends both. --twi-timing simavr keeps simavr's timing. */
BOARD avr_twi_t* g_twi;
BOARD int g_twi_real = 1;
BOARD uint64_t g_twi_mine_when;  /* 'when' of the timer the harness registered last */
BOARD uint64_t g_twi_retimed, g_twi_bytes_timed, g_twi_stops_timed;
BOARD uint64_t g_twi_stretch_cycles;
BOARD int g_scl_low;
BOARD avr_irq_t* g_scl_pin;  /* SCL as an ioport input (Mega PD0, Uno PC5) */

static uint32_t twi_scl_cycles(avr_t* avr) {
  const uint8_t twps = avr->data[TWSR_ADDR] & 0x03;
  return 16u + 2u * (uint32_t)avr->data[TWBR_ADDR] * (1u << (2u * twps));
}

static avr_cycle_count_t twi_stop_done(struct avr_t* avr, avr_cycle_count_t when, void* param) {
  (void)when;
  (void)param;
  avr->data[TWCR_ADDR] &= (uint8_t)~TWCR_TWSTO;
  return 0;
}

static void twi_retime(avr_t* avr, uint8_t v) {
  avr_cycle_timer_slot_p t = avr->cycle_timers.timer;
  while (t && t->param != g_twi) t = t->next;
  const uint32_t period = twi_scl_cycles(avr);
  if (t && t->when != g_twi_mine_when) { /* registered by this very write */
    avr_cycle_timer_t fn = t->timer;
    avr_cycle_timer_cancel(avr, fn, g_twi);
    ++g_twi_retimed;
    if (!g_scl_low) {
      uint64_t d = (v & TWCR_TWSTO) ? 2u * (uint64_t)period : period; /* STOP + START */
      if (!(v & TWCR_TWSTA)) {
        d = 9u * (uint64_t)period + g_twi_stretch_cycles;
        ++g_twi_bytes_timed;
      }
      avr_cycle_timer_register(avr, d, fn, g_twi);
      g_twi_mine_when = avr->cycle + d;
    }
  }
  if ((v & TWCR_TWSTO) && (v & TWCR_TWEN)) { /* simavr ends the STOP at once */
    avr->data[TWCR_ADDR] |= TWCR_TWSTO;
    avr_cycle_timer_cancel(avr, twi_stop_done, 0);
    avr_cycle_timer_register(avr, period, twi_stop_done, 0);
    ++g_twi_stops_timed;
  }
}

static void twcr_write_hook(struct avr_t* avr, avr_io_addr_t addr, uint8_t v, void* param) {
  (void)addr;
  (void)param;
  if (g_twi_fix && (v & 0x80) && (avr->data[TWCR_ADDR] & 0x80)) {
    avr->data[TWCR_ADDR] &= (uint8_t)~0x80;
    ++g_twint_cleared;
  }
  if (g_twi_real && g_twi) twi_retime(avr, v);
}

/* scl=low|ok|stretch:US */
static void scl_action(const char* v) {
  if (!strcmp(v, "low")) {
    g_scl_low = 1;
  } else if (!strcmp(v, "ok")) {
    g_scl_low = 0;
    g_twi_stretch_cycles = 0;
  } else if (!strncmp(v, "stretch:", 8)) {
    g_twi_stretch_cycles = parse_num(v + 8, "scl stretch us") * g_freq / 1000000u;
  } else {
    die("scl=low|ok|stretch:US, not '%s'", v);
  }
  if (g_scl_pin) avr_raise_irq(g_scl_pin, g_scl_low ? 0 : 1);
}

static void i2c_enable(const char* list) {
  char* s = strdup(list);
  char* save = 0;
  for (char* tok = strtok_r(s, ",", &save); tok; tok = strtok_r(0, ",", &save)) {
    if (!strcmp(tok, "pca9685")) {
      g_pca_on = 1;
    } else if (!strcmp(tok, "tca9548a")) {
      g_mux_on = 1;
    } else if (!strcmp(tok, "as5600")) {
      g_enc_on = 1;
      g_mux_on = 1; /* the encoders sit behind the mux */
    } else if (!strcmp(tok, "mpu9250")) {
      g_mpu_on = 1;
    } else if (!strcmp(tok, "vl53l0x")) {
      g_tof_on = 1;
    } else {
      die("--i2c: unknown device '%s' (pca9685, tca9548a, as5600, mpu9250, vl53l0x)", tok);
    }
  }
  free(s);
  g_i2c_models = g_pca_on || g_mux_on || g_mpu_on || g_tof_on;
  /* the crane's topology: PCA9685 on the Uno; on the Mega the MPU9250, the VL53L0X and
     the TCA9548A upstream, the three AS5600 behind its channels 1..3 */
  if (g_pca_on) g_bus.attach(g_pca);
  if (g_mux_on) g_bus.attach(g_mux);
  if (g_mpu_on) g_bus.attach(g_mpu);
  if (g_tof_on) g_bus.attach(g_tof);
  if (g_enc_on)
    for (int i = 0; i < N_ENC; ++i) g_bus.attach(g_enc[i], g_mux, (uint8_t)(i + 1));
}

static void i2c_models_init(void) {
  g_pca.setChangeLog(&g_pca_log);
  g_tof.setDistanceMm(g_tof_mm);
  g_tof.setSpadInfo(0x86);      /* 6 aperture reference SPADs */
  g_tof.setMeasurementUs(0);    /* a range every timing budget the firmware programs */
  for (int i = 0; i < N_ENC; ++i) g_enc[i].setRaw((uint16_t)(1000 + 1000 * i));
  for (int i = 0; i < N_ENC; ++i) g_enc[i].setMagnitude(0x800);
  imu_apply();
}

/* --at actions for the models; returns 0 if KEY is not an I2C one */
static int i2c_action(const char* key, size_t klen, const char* v) {
  sync_clock();
  if (klen == 4 && !strncmp(key, "enc", 3) && key[3] >= '1' && key[3] <= '3') {
    emu::EmuAs5600& e = g_enc[key[3] - '1'];
    if (!strcmp(v, "off")) set_answering(e, 0);
    else if (!strcmp(v, "on")) set_answering(e, 1);
    else e.setRaw((uint16_t)parse_num(v, "enc raw angle"));
    return 1;
  }
  if (klen == 4 && !strncmp(key, "mag", 3) && key[3] >= '1' && key[3] <= '3') {
    g_enc[key[3] - '1'].setStatus((uint8_t)parse_num(v, "AS5600 STATUS"));
    return 1;
  }
  if (klen == 3 && !strncmp(key, "pca", 3)) {
    if (!strcmp(v, "reset")) {
      g_pca.tick(g_clock.nanos());
      g_pca.simulateReset();
    } else if (!strcmp(v, "off")) set_answering(g_pca, 0);
    else if (!strcmp(v, "on")) set_answering(g_pca, 1);
    else die("pca=reset|off|on, not '%s'", v);
    return 1;
  }
  if (klen == 3 && !strncmp(key, "scl", 3)) {
    scl_action(v);
    return 1;
  }
  if (klen == 3 && !strncmp(key, "tof", 3)) {
    if (!strcmp(v, "off")) set_answering(g_tof, 0);
    else if (!strcmp(v, "on")) set_answering(g_tof, 1);
    else g_tof.setDistanceMm(g_tof_mm = (uint16_t)parse_num(v, "tof mm"));
    return 1;
  }
  if (klen == 3 && !strncmp(key, "imu", 3)) {
    if (!strcmp(v, "off")) set_answering(g_mpu, 0);
    else if (!strcmp(v, "on")) set_answering(g_mpu, 1);
    else {
      int16_t x[6];
      if (sscanf(v, "%hd,%hd,%hd,%hd,%hd,%hd", &x[0], &x[1], &x[2], &x[3], &x[4], &x[5]) != 6)
        die("imu=AX,AY,AZ,GX,GY,GZ (raw counts), not '%s'", v);
      memcpy(g_imu_raw, x, sizeof x);
      imu_apply();
    }
    return 1;
  }
  return 0;
}

static void report_dev(FILE* f, const emu::Device& d, int on, const char* sep) {
  fprintf(f, "\"on\": %s, \"present\": %s, \"transactions\": %u, \"wbytes\": %u,"
             " \"rbytes\": %u%s",
          on ? "true" : "false", d.faults.addrNack ? "false" : "true", d.transactions(),
          d.bytesWritten(), d.bytesRead(), sep);
}

static void report_i2c_models(FILE* f) {
  fprintf(f, "  \"i2c_models\": {\"acked\": %llu, \"nacked\": %llu, \"wbytes\": %llu,"
             " \"rbytes\": %llu,\n",
          (unsigned long long)g_i2c_acked, (unsigned long long)g_i2c_nacked,
          (unsigned long long)g_i2c_wbytes, (unsigned long long)g_i2c_rbytes);
  fprintf(f, "    \"pca9685\": {");
  report_dev(f, g_pca, g_pca_on, ", ");
  fprintf(f, "\"mode1\": %u, \"mode2\": %u, \"prescale\": %u, \"resets\": %u,"
             " \"prescale_blocked\": %u, \"restart_early\": %u, \"led_on\": [",
          g_pca.mode1(), g_pca.mode2(), g_pca.prescale(), g_pca.resets(),
          g_pca.prescaleWritesIgnored(), g_pca.earlyRestarts());
  for (uint8_t ch = 0; ch < 16; ++ch) fprintf(f, "%s%u", ch ? ", " : "", g_pca.onCount(ch));
  fprintf(f, "], \"led_off\": [");
  for (uint8_t ch = 0; ch < 16; ++ch) fprintf(f, "%s%u", ch ? ", " : "", g_pca.offCount(ch));
  fprintf(f, "], \"reg_writes\": {");
  int first = 1;
  for (int r = 0; r < 256; ++r)
    if (g_pca.regWrites((uint8_t)r)) {
      fprintf(f, "%s\"0x%02X\": %u", first ? "" : ", ", r, g_pca.regWrites((uint8_t)r));
      first = 0;
    }
  fprintf(f, "}},\n    \"tca9548a\": {");
  report_dev(f, g_mux, g_mux_on, ", ");
  fprintf(f, "\"ctrl\": %u, \"selects\": %u},\n    \"as5600\": [", g_mux.mask(), g_mux.maskWrites());
  for (int i = 0; i < N_ENC; ++i) {
    fprintf(f, "%s{\"channel\": %d, ", i ? ", " : "", i + 1);
    report_dev(f, g_enc[i], g_enc_on, ", ");
    fprintf(f, "\"raw\": %u}", g_enc[i].raw());
  }
  fprintf(f, "],\n    \"mpu9250\": {");
  report_dev(f, g_mpu, g_mpu_on, ", ");
  fprintf(f, "\"pwr_mgmt_1\": %u, \"config\": [%u, %u, %u, %u, %u]},\n", g_mpu.reg(0x6B),
          g_mpu.reg(0x19), g_mpu.reg(0x1A), g_mpu.reg(0x1B), g_mpu.reg(0x1C), g_mpu.reg(0x1D));
  fprintf(f, "    \"vl53l0x\": {");
  report_dev(f, g_tof, g_tof_on, ", ");
  fprintf(f, "\"mode\": %u, \"mm\": %u, \"starts\": %u, \"ranges\": %u, \"clears\": %u,"
             " \"final_timeout\": %u, \"sequence\": %u, \"budget_us\": %u,"
             " \"spad_map\": [%u, %u, %u, %u, %u, %u]},\n",
          g_tof.mode(), g_tof_mm, g_tof.starts(), g_tof.measurements(), g_tof.clears(),
          (unsigned)(g_tof.reg(0, 0x71) << 8 | g_tof.reg(0, 0x72)), g_tof.reg(0, 0x01),
          g_tof.budgetUs(), g_tof.reg(0, 0xB0), g_tof.reg(0, 0xB1), g_tof.reg(0, 0xB2),
          g_tof.reg(0, 0xB3), g_tof.reg(0, 0xB4), g_tof.reg(0, 0xB5));
  /* register-level history: [ms, kind, channel, a, b] (L: on, off; M/P/2: value) */
  fprintf(f, "    \"log_dropped\": %u, \"log\": [", g_i2c_log_dropped);
  for (uint32_t k = 0; k < g_i2c_log_len; ++k) {
    const i2c_log_t* e = &g_i2c_log[k];
    fprintf(f, "%s[%.3f, \"%c\", %u, %u, %u]", k ? ", " : "", cyc_ms(e->cycle), e->kind, e->ch, e->a, e->b);
  }
  fprintf(f, "]},\n");
}

/* ------------------------------------------------------------------ LAN9252 */

/* --esc lan9252: the project's LAN9252 PDI model (firmware/lib/emu_esc) behind CS, on
   the harness's ESC core memory (registers + process RAM 0x1000..0x2FFF), which the
   --al / --wd / --at actions play the EtherCAT master on. */
enum { ESC_NONE = 0, ESC_FF = 1, ESC_LAN9252 = 2 };

#define CORE_SIZE 0x3000u

typedef struct {
  int mode;
  int present;      /* esc=off: the chip vanishes (nothing drives MISO: bytes read 0x00) */
  int cs_high;      /* current CS level */
  uint8_t core[CORE_SIZE];
  uint64_t bytes, transactions;
  /* heartbeat generator */
  uint16_t hb_addr;
  uint64_t hb_period, hb_next;
  int hb_on;
  uint64_t hb_count;
} lan_t;

BOARD lan_t g_lan;
BOARD emu::EmuEsc g_esc(g_clock);
BOARD avr_irq_t* g_spi_in;

static uint32_t core_get(uint16_t addr, uint32_t size) {
  uint32_t v = 0;
  for (uint32_t i = 0; i < size; ++i) {
    uint32_t a = (uint32_t)addr + i;
    if (a < CORE_SIZE) v |= (uint32_t)g_lan.core[a] << (8 * i);
  }
  return v;
}

static void core_put(uint16_t addr, uint32_t size, uint32_t v) {
  for (uint32_t i = 0; i < size; ++i) {
    uint32_t a = (uint32_t)addr + i;
    if (a < CORE_SIZE) g_lan.core[a] = (uint8_t)(v >> (8 * i));
  }
}

/* MISO for one byte the master clocks out (called at the SPDR write). */
static uint8_t spi_miso(uint8_t mosi, int* driven) {
  *driven = 1;
  if (g_lan.mode == ESC_FF) return 0xFF;
  if (g_lan.mode == ESC_LAN9252 && !g_lan.cs_high && g_lan.present) {
    ++g_lan.bytes;
    sync_clock();
    return g_esc.transfer(mosi);
  }
  *driven = 0;
  return 0x00; /* nobody drives MISO: the byte reads 0x00 */
}

#define SPCR_ADDR 0x4C
#define SPDR_ADDR 0x4E
BOARD int g_fast_spi = 1;
BOARD uint32_t g_spi_cycles = 16;
BOARD uint8_t g_spi_pending;
BOARD uint64_t g_spi_fast_bytes;

static avr_cycle_count_t spi_done(struct avr_t* avr, avr_cycle_count_t when, void* param) {
  (void)avr;
  (void)when;
  (void)param;
  avr_raise_irq(g_spi_in, g_spi_pending);
  return 0;
}

static void spdr_write_hook(struct avr_t* avr, avr_io_addr_t addr, uint8_t v, void* param) {
  (void)addr;
  (void)param;
  const uint8_t spcr = avr->data[SPCR_ADDR];
  if (!(spcr & (1u << 6)) || !(spcr & (1u << 4))) return; /* SPE and MSTR */
  int driven;
  g_spi_pending = spi_miso(v, &driven);
  ++g_spi_fast_bytes;
  avr_cycle_timer_register(avr, g_spi_cycles, spi_done, 0);
}

/* simavr's own completion (slow path, or the late one in fast mode). */
static void spi_out_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  if (g_fast_spi) return;
  int driven;
  uint8_t miso = spi_miso((uint8_t)value, &driven);
  if (driven) avr_raise_irq(g_spi_in, miso);
}

static void cs_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  int high = value != 0;
  if (high == g_lan.cs_high) return;
  g_lan.cs_high = high;
  if (g_lan.mode != ESC_LAN9252 || !g_lan.present) return;
  sync_clock();
  if (!high) {
    ++g_lan.transactions;
    g_esc.select();
  } else {
    g_esc.deselect();
  }
}

#define MAX_RESETS 64
BOARD uint64_t g_reset_cycle[MAX_RESETS];
BOARD uint32_t g_resets;

/* Bootloader hand-over (--boot): what the board's bootloader leaves for the application
   at every reset, applied when the core is back at the reset vector.
     none        no bootloader (ISP-flashed): MCUSR as the reset set it,
     optiboot    Optiboot >= 4.6 (8.0 here): version word 0x0800 at the end of flash, the
                 reset flags in r2, MCUSR cleared,
     optiboot44  stock Uno Optiboot 4.4 (arduino-core-avr 1.8.7): version word 0x0404,
                 MCUSR cleared, r2 not set (it keeps what the application left: a WDRF
                 pattern here, so a firmware that trusted it would be caught),
     stk500v2    stock Mega bootloader: MCUSR cleared, r2 not set (same pattern), the last
                 flash word erased.
   The power-on at cycle 0 sets PORF first. --at MS:wdreset resets the core as the
   watchdog does (MCUSR = WDRF). */
enum { BOOT_NONE = 0, BOOT_OPTIBOOT, BOOT_OPTIBOOT44, BOOT_STK500V2 };
BOARD int g_boot = BOOT_NONE;
BOARD uint32_t g_boot_handovers;
#define MCUSR_ADDR 0x54
#define MCUSR_WDRF 0x08

static void boot_handover(void) {
  if (g_boot == BOOT_NONE) return;
  ++g_boot_handovers;
  const uint8_t flags = g_avr->data[MCUSR_ADDR];
  g_avr->data[MCUSR_ADDR] = 0;
  g_avr->data[2] = g_boot == BOOT_OPTIBOOT ? flags : MCUSR_WDRF;
}

static void boot_install(void) {
  if (g_boot == BOOT_NONE) return;
  const uint32_t last = g_avr->flashend; /* version word: minor at -1, major at last */
  if (g_boot == BOOT_OPTIBOOT) g_avr->flash[last - 1] = 0x00, g_avr->flash[last] = 0x08;
  if (g_boot == BOOT_OPTIBOOT44) g_avr->flash[last - 1] = 0x04, g_avr->flash[last] = 0x04;
  if (g_boot == BOOT_STK500V2) g_avr->flash[last - 1] = 0xFF, g_avr->flash[last] = 0xFF;
  g_avr->data[MCUSR_ADDR] = 0x01; /* PORF */
  boot_handover();
}

/* ------------------------------------------------------------------ timed actions */

typedef struct {
  uint64_t cycle;
  char* action;
} ev_t;
BOARD ev_t* g_ev;
BOARD size_t g_ev_len, g_ev_pos;

static int ev_cmp(const void* a, const void* b) {
  const ev_t* x = (const ev_t*)a;
  const ev_t* y = (const ev_t*)b;
  return x->cycle < y->cycle ? -1 : x->cycle > y->cycle;
}

static void queue_uart(const char* text) {
  uint64_t t = g_avr->cycle;
  if (g_rx_len > g_rx_pos && g_rx[g_rx_len - 1].cycle > t) t = g_rx[g_rx_len - 1].cycle;
  for (const char* p = text; *p; ++p) {
    uint8_t b = (uint8_t)*p;
    if (*p == '\\' && p[1]) {
      ++p;
      b = *p == 'r' ? '\r' : *p == 'n' ? '\n' : (uint8_t)*p;
    }
    if (g_rx_len == g_rx_cap) {
      g_rx_cap = g_rx_cap ? 2 * g_rx_cap : 256;
      g_rx = (rx_byte_t*)realloc(g_rx, g_rx_cap * sizeof *g_rx);
      if (!g_rx) die("out of memory");
    }
    t += g_freq / 10000; /* 100 us per byte (115200 baud needs 87 us) */
    g_rx[g_rx_len].cycle = t;
    g_rx[g_rx_len].byte = b;
    ++g_rx_len;
  }
}

static void run_action(const char* act) {
  if (!strcmp(act, "wdreset")) {
    avr_reset(g_avr);
    g_avr->data[MCUSR_ADDR] = MCUSR_WDRF;
    if (g_resets < MAX_RESETS) g_reset_cycle[g_resets] = g_avr->cycle;
    ++g_resets;
    boot_handover();
    return;
  }
  const char* eq = strchr(act, '=');
  if (!eq) die("bad action '%s'", act);
  size_t klen = (size_t)(eq - act);
  const char* v = eq + 1;
  if (i2c_action(act, klen, v)) {
    /* enc1..3=RAW|off|on, mag1..3=STATUS, pca=reset|off|on, imu=AX,..,GZ|off|on */
  } else if (klen == 2 && !strncmp(act, "al", 2)) {
    core_put(0x0130, 2, (uint32_t)parse_num(v, "al"));
  } else if (klen == 6 && !strncmp(act, "alcode", 6)) {
    core_put(0x0134, 2, (uint32_t)parse_num(v, "alcode"));
  } else if (klen == 2 && !strncmp(act, "wd", 2)) {
    core_put(0x0440, 2, parse_num(v, "wd") ? 1u : 0u);
  } else if (klen == 4 && !strncmp(act, "pram", 4)) {
    unsigned long a = parse_num(v, "pram address");
    const char* hex = strchr(v, ':');
    if (!hex) die("pram=ADDR:HEX expected, got '%s'", v);
    ++hex;
    size_t n = strlen(hex);
    if (n % 2) die("odd hex length in '%s'", act);
    for (size_t i = 0; i < n / 2; ++i) {
      unsigned int b;
      if (sscanf(hex + 2 * i, "%2x", &b) != 1) die("bad hex in '%s'", act);
      core_put((uint16_t)(a + i), 1, b);
    }
  } else if (klen == 2 && !strncmp(act, "hb", 2)) {
    if (!strcmp(v, "off")) {
      g_lan.hb_on = 0;
    } else {
      const char* per = strchr(v, ':');
      if (!per) die("hb=ADDR:PERIOD_MS expected, got '%s'", v);
      g_lan.hb_addr = (uint16_t)parse_num(v, "hb address");
      g_lan.hb_period = parse_num(per + 1, "hb period") * g_freq / 1000u;
      if (!g_lan.hb_period) die("hb period must be > 0");
      g_lan.hb_next = g_avr->cycle + g_lan.hb_period;
      g_lan.hb_on = 1;
    }
  } else if (klen == 3 && !strncmp(act, "esc", 3)) {
    g_lan.present = strcmp(v, "off") != 0;
  } else if (klen == 4 && !strncmp(act, "uart", 4)) {
    queue_uart(v);

  } else {
    die("unknown action '%s'", act);
  }
}

/* ------------------------------------------------------------------ watchdog / loop */

#define MAX_WDR_PCS 8
typedef struct {
  uint32_t pc;
  uint64_t count;
  uint64_t first, last;
  uint64_t* iv; /* intervals in cycles */
  uint64_t long_end[32]; /* end of the first iterations longer than 2 ms */
  size_t long_n;
  size_t iv_len, iv_cap;
} wdr_site_t;
BOARD wdr_site_t g_wdr[MAX_WDR_PCS];
BOARD int g_wdr_sites;

/* Long-iteration profile: the PC is sampled every PROF_PERIOD cycles into a ring; when
   a main-loop iteration ends after more than 2 ms, the samples of that iteration are
   added to a histogram of PCs, reported per function (ELF symbols) at the end. */
#define PROF_PERIOD 128u
#define PROF_RING 8192u /* 65 ms at 16 MHz */
BOARD uint32_t g_prof_ring[PROF_RING];
BOARD uint64_t g_prof_n;          /* samples taken */
BOARD uint64_t g_prof_mark;       /* g_prof_n at the previous main-loop WDR */
BOARD uint64_t g_prof_next;       /* cycle of the next sample */
BOARD uint32_t* g_prof_hist;      /* per flash byte address / 2 */
BOARD uint64_t g_prof_total;

static void prof_fold(void) {
  uint64_t from = g_prof_mark;
  if (g_prof_n - from > PROF_RING) from = g_prof_n - PROF_RING;
  for (uint64_t k = from; k < g_prof_n; ++k) {
    uint32_t pc = g_prof_ring[k % PROF_RING];
    if (g_prof_hist && pc / 2 <= g_avr->flashend / 2) ++g_prof_hist[pc / 2];
    ++g_prof_total;
  }
}

BOARD int g_loop_stats = 1;   /* the library only counts WDRs: no intervals, no profile */
BOARD uint64_t g_wdr_total;

static void note_wdr(uint32_t pc) {
  ++g_wdr_total;
  if (!g_loop_stats) return;
  int i;
  for (i = 0; i < g_wdr_sites; ++i)
    if (g_wdr[i].pc == pc) break;
  if (i == g_wdr_sites) {
    if (g_wdr_sites == MAX_WDR_PCS) return;
    memset(&g_wdr[i], 0, sizeof g_wdr[i]);
    g_wdr[i].pc = pc;
    g_wdr[i].first = g_avr->cycle;
    ++g_wdr_sites;
  } else {
    wdr_site_t* s = &g_wdr[i];
    if (s->iv_len == s->iv_cap) {
      s->iv_cap = s->iv_cap ? 2 * s->iv_cap : 1024;
      s->iv = (uint64_t*)realloc(s->iv, s->iv_cap * sizeof *s->iv);
      if (!s->iv) die("out of memory");
    }
    s->iv[s->iv_len++] = g_avr->cycle - s->last;
    if (g_avr->cycle - s->last > g_freq / 500u) {
      if (s->long_n < 32) s->long_end[s->long_n++] = g_avr->cycle;
      if (s->count > 10) prof_fold(); /* a main-loop site, not setup's */
    }
    if (s->count > 10) g_prof_mark = g_prof_n;
  }
  g_wdr[i].last = g_avr->cycle;
  ++g_wdr[i].count;
}

static int u64_cmp(const void* a, const void* b) {
  uint64_t x = *(const uint64_t*)a, y = *(const uint64_t*)b;
  return x < y ? -1 : x > y;
}

BOARD uint32_t g_wd_log_msgs;

static void logger(avr_t* avr, const int level, const char* fmt, va_list ap) {
  char buf[512];
  vsnprintf(buf, sizeof buf, fmt, ap);
  if (strcasestr(buf, "watchdog") && strcasestr(buf, "fired")) ++g_wd_log_msgs;
  if (!avr || level <= avr->log) fprintf(stderr, "simavr: %s", buf);
}

static void no_sleep(avr_t* avr, avr_cycle_count_t how_long) {
  (void)avr;
  (void)how_long;
}

/* Function of a flash byte address: the text symbol with the greatest address <= pc. */
static const char* symbol_for(elf_firmware_t* f, uint32_t pc, uint32_t* base) {
  const char* best = 0;
  uint32_t best_addr = 0;
#if ELF_SYMBOLS
  for (uint32_t i = 0; f->symbol && i < f->symbolcount; ++i) {
    const avr_symbol_t* sym = f->symbol[i];
    if (!sym || sym->addr > pc || sym->addr >= 0x800000u) continue; /* data: 0x800000+ */
    if (sym->symbol[0] == '.' || sym->symbol[0] == 0) continue;
    if (!best || sym->addr > best_addr) {
      best = sym->symbol;
      best_addr = sym->addr;
    }
  }
#else
  (void)f;
#endif
  *base = best_addr;
  return best;
}

typedef struct {
  const char* name;
  uint32_t base;
  uint64_t n;
} prof_fn_t;

static int prof_cmp(const void* a, const void* b) {
  const prof_fn_t* x = (const prof_fn_t*)a;
  const prof_fn_t* y = (const prof_fn_t*)b;
  return x->n < y->n ? 1 : x->n > y->n ? -1 : 0;
}

static void report_profile(FILE* report, elf_firmware_t* f) {
  fprintf(report, "  \"long_iteration_profile\": {\"samples\": %llu, \"period_cycles\": %u,"
                  " \"top\": [", (unsigned long long)g_prof_total, PROF_PERIOD);
  if (g_prof_hist && g_prof_total) {
    size_t cap = 256, len = 0;
    prof_fn_t* fns = (prof_fn_t*)calloc(cap, sizeof *fns);
    for (uint32_t w = 0; w <= g_avr->flashend / 2 && fns; ++w) {
      if (!g_prof_hist[w]) continue;
      uint32_t base;
      const char* name = symbol_for(f, w * 2u, &base);
      size_t k;
      for (k = 0; k < len; ++k)
        if (fns[k].base == base && fns[k].name == name) break;
      if (k == len) {
        if (len == cap) {
          cap *= 2;
          fns = (prof_fn_t*)realloc(fns, cap * sizeof *fns);
          if (!fns) break;
        }
        fns[len].name = name;
        fns[len].base = base;
        fns[len].n = 0;
        ++len;
      }
      fns[k].n += g_prof_hist[w];
    }
    if (fns) {
      qsort(fns, len, sizeof *fns, prof_cmp);
      for (size_t k = 0; k < len && k < 12; ++k)
        fprintf(report, "%s{\"fn\": \"%s\", \"addr\": \"0x%05X\", \"pct\": %.1f}", k ? ", " : "",
                fns[k].name ? fns[k].name : "?", fns[k].base,
                100.0 * (double)fns[k].n / (double)g_prof_total);
      free(fns);
    }
  }
  fprintf(report, "]},\n");
}

/* the struct layout depends on ELF_SYMBOLS; give the library room either way */
BOARD union {
  elf_firmware_t f;
  uint8_t pad[sizeof(elf_firmware_t) + 4096];
} g_fw;

/* Load the image into a new core and attach the hooks and models (--i2c chosen before). */
static void board_setup(const char* mcu, const char* elf, int esc_mode, unsigned long ready_us,
                        const char* cs_spec, int verbose) {
  avr_global_logger_set(logger);

  memset(&g_fw, 0, sizeof g_fw);
  if (elf_read_firmware(elf, &g_fw.f) != 0) die("cannot read ELF '%s'", elf);
  g_fw.f.frequency = (uint32_t)g_freq;
  snprintf(g_fw.f.mmcu, sizeof g_fw.f.mmcu, "%s", mcu);

  g_avr = avr_make_mcu_by_name(mcu);
  if (!g_avr) die("unknown MCU '%s'", mcu);
  avr_init(g_avr);
  g_avr->log = verbose ? (verbose > 1 ? LOG_TRACE : LOG_WARNING) : LOG_ERROR;
  avr_load_firmware(g_avr, &g_fw.f);
  g_avr->frequency = (uint32_t)g_freq;
  g_avr->sleep = no_sleep; /* never pace to wall-clock time */
  g_prof_hist = (uint32_t*)calloc(g_avr->flashend / 2 + 1, sizeof *g_prof_hist);

  /* UART0: capture TX, no console echo, no host-side sleeping while the AVR polls */
  uint32_t uflags = 0;
  avr_ioctl(g_avr, AVR_IOCTL_UART_GET_FLAGS('0'), &uflags);
  uflags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(g_avr, AVR_IOCTL_UART_SET_FLAGS('0'), &uflags);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          uart_tx_hook, 0);
  g_uart_in = avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);

  avr_irq_t* twi_out = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT);
  if (!twi_out) twi_out = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ('0'), TWI_IRQ_OUTPUT);
  if (twi_out) {
    twi_out->flags &= (uint8_t)~IRQ_FLAG_FILTERED; /* equal consecutive bytes must arrive */
    avr_irq_register_notify(twi_out, twi_out_hook, 0);
  }
  g_twi_in = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  if (!g_twi_in) g_twi_in = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ('0'), TWI_IRQ_INPUT);
  if (g_twi_in) g_twi_in->flags &= (uint8_t)~IRQ_FLAG_FILTERED;
  else if (g_i2c_models) die("no TWI input IRQ on %s", mcu);
  for (avr_io_t* io = g_avr->io_port; io; io = io->next)
    if (io->kind && !strcmp(io->kind, "twi")) g_twi = (avr_twi_t*)io;
  if (g_twi_real && !g_twi) die("no TWI on %s", mcu);
  if (g_twi_fix || g_twi_real) avr_register_io_write(g_avr, TWCR_ADDR, twcr_write_hook, 0);
  /* SCL: Mega D21 = PD0, Uno A5 = PC5 */
  if (!strcmp(mcu, "atmega2560") || !strcmp(mcu, "atmega1280"))
    g_scl_pin = avr_io_getirq(g_avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 0);
  else
    g_scl_pin = avr_io_getirq(g_avr, AVR_IOCTL_IOPORT_GETIRQ('C'), 5);
  avr_irq_t* twi_st = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS);
  if (!twi_st) twi_st = avr_io_getirq(g_avr, AVR_IOCTL_TWI_GETIRQ('0'), TWI_IRQ_STATUS);
  if (twi_st) {
    twi_st->flags &= (uint8_t)~IRQ_FLAG_FILTERED;
    avr_irq_register_notify(twi_st, twi_status_hook, 0);
  }

  memset(&g_lan, 0, sizeof g_lan);
  g_lan.mode = esc_mode;
  g_lan.present = 1;
  g_lan.cs_high = 1;
  /* the chip is ready at power-on; a digital reset (RESET_CTL) takes --ready-us */
  g_esc.setResetDelayUs(0);
  g_esc.powerOn();
  g_esc.setResetDelayUs((uint32_t)ready_us);
  g_esc.attachMemory(g_lan.core, CORE_SIZE);
  {
    char port;
    unsigned pin;
    if (cs_spec) {
      if (sscanf(cs_spec, "%c:%u", &port, &pin) != 2 || pin > 7) die("--cs PORT:PIN, e.g. H:6");
    } else if (!strcmp(mcu, "atmega2560") || !strcmp(mcu, "atmega1280")) {
      port = 'H', pin = 6; /* Mega D9 = PH6 */
    } else {
      port = 'B', pin = 1; /* Uno D9 = PB1 */
    }
    avr_irq_t* cs = avr_io_getirq(g_avr, AVR_IOCTL_IOPORT_GETIRQ(toupper((unsigned char)port)), (int)pin);
    /* the cores declare SPI without a name (0); newer ones use '0' */
    g_spi_in = avr_io_getirq(g_avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_INPUT);
    avr_irq_t* spi_out = avr_io_getirq(g_avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_OUTPUT);
    if (!g_spi_in || !spi_out) {
      g_spi_in = avr_io_getirq(g_avr, AVR_IOCTL_SPI_GETIRQ('0'), SPI_IRQ_INPUT);
      spi_out = avr_io_getirq(g_avr, AVR_IOCTL_SPI_GETIRQ('0'), SPI_IRQ_OUTPUT);
    }
    if (!cs || !g_spi_in || !spi_out) die("no SPI0 / CS port IRQs on %s", mcu);
    g_spi_in->flags &= (uint8_t)~IRQ_FLAG_FILTERED; /* equal consecutive bytes must arrive */
    avr_irq_register_notify(cs, cs_hook, 0);
    avr_irq_register_notify(spi_out, spi_out_hook, 0);
    if (g_fast_spi) avr_register_io_write(g_avr, SPDR_ADDR, spdr_write_hook, 0);
  }

  boot_install();
}

/* Run the core up to end_cycle, one avr_run() step at a time with what the harness does
   between steps; NULL when there, else why the run ended early. One call per stretch keeps
   the thread_local state's addresses out of the per-instruction path. */
static const char* board_run(uint64_t end_cycle, double wall_limit_s) {
  avr_t* const avr = g_avr;
  const double t0 = wall_limit_s > 0 ? now_wall() : 0.0;
  uint64_t steps = 0;
  while (avr->cycle < end_cycle) {
    const uint32_t pc = avr->pc;
    if (avr->state == cpu_Running && pc + 1 < avr->flashend + 1u && avr->flash[pc] == 0xA8 &&
        avr->flash[pc + 1] == 0x95)
      note_wdr(pc);
    if (g_loop_stats && avr->cycle >= g_prof_next) {
      g_prof_ring[g_prof_n++ % PROF_RING] = pc;
      g_prof_next = avr->cycle + PROF_PERIOD;
    }
    const int st = avr_run(avr);
    if (st == cpu_Done || st == cpu_Crashed) return st == cpu_Done ? "done" : "crashed";
    if (avr->pc == 0 && avr->cycle > 0) {
      if (g_resets < MAX_RESETS) g_reset_cycle[g_resets] = avr->cycle;
      ++g_resets;
      boot_handover();
    }
    while (g_ev_pos < g_ev_len && avr->cycle >= g_ev[g_ev_pos].cycle)
      run_action(g_ev[g_ev_pos++].action);
    while (g_rx_pos < g_rx_len && avr->cycle >= g_rx[g_rx_pos].cycle)
      avr_raise_irq(g_uart_in, g_rx[g_rx_pos++].byte);
    if (g_lan.hb_on && avr->cycle >= g_lan.hb_next) {
      core_put(g_lan.hb_addr, 2, (core_get(g_lan.hb_addr, 2) + 1u) & 0xFFFFu);
      g_lan.hb_next += g_lan.hb_period;
      ++g_lan.hb_count;
    }
    if (wall_limit_s > 0 && (++steps & 0xFFFFF) == 0 && now_wall() - t0 > wall_limit_s)
      return "wall-limit";
  }
  return 0;
}

#ifndef CC_SIMAVR_LIB
/* ------------------------------------------------------------------ main */

static void usage(void) {
  fprintf(stderr,
          "usage: cc_simavr -m MCU [-f HZ] [--ms N] [--esc none|ff|lan9252] [--al HEX] [--wd 0|1]\n"
          "                 [--ready-us N] [--cs PORT:PIN] [--uart FILE] [--uart-times FILE]\n"
          "                 [--report FILE]\n"
          "                 [--at MS:ACTION]... [--slow-spi] [--spi-cycles N] [--raw-twi]\n"
          "                 [--twi-timing real|simavr] [--boot none|optiboot|optiboot44|stk500v2]\n"
          "                 [--i2c pca9685,tca9548a,as5600,mpu9250,vl53l0x]\n"
          "                 [--wall-limit S] [-v] firmware.elf\n"
          "see the header of tools/simavr/cc_simavr.cpp for the actions\n");
  exit(2);
}

int main(int argc, char** argv) {
  const char* mcu = 0;
  const char* elf = 0;
  const char* uart_path = 0;
  const char* report_path = 0;
  const char* cs_spec = 0;
  double ms = 3000.0;
  double wall_limit = 0;
  int esc_mode = ESC_NONE;
  unsigned long al0 = 0x01, wd0 = 0, ready_us = 1000;
  int verbose = 0;
  const char* i2c_list = 0;

  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
#define NEXT() (i + 1 < argc ? argv[++i] : (usage(), (char*)0))
    if (!strcmp(a, "-m") || !strcmp(a, "--mcu")) mcu = NEXT();
    else if (!strcmp(a, "-f") || !strcmp(a, "--freq")) g_freq = parse_num(NEXT(), "-f");
    else if (!strcmp(a, "--ms")) ms = atof(NEXT());
    else if (!strcmp(a, "--uart")) uart_path = NEXT();
    else if (!strcmp(a, "--report")) report_path = NEXT();
    else if (!strcmp(a, "--uart-times")) {
      const char* path = NEXT();
      g_uart_times = fopen(path, "w");
      if (!g_uart_times) die("cannot open %s: %s", path, strerror(errno));
    }
    else if (!strcmp(a, "--cs")) cs_spec = NEXT();
    else if (!strcmp(a, "--al")) al0 = parse_num(NEXT(), "--al");
    else if (!strcmp(a, "--wd")) wd0 = parse_num(NEXT(), "--wd");
    else if (!strcmp(a, "--ready-us")) ready_us = parse_num(NEXT(), "--ready-us");
    else if (!strcmp(a, "--wall-limit")) wall_limit = atof(NEXT());
    else if (!strcmp(a, "-v")) ++verbose;
    else if (!strcmp(a, "--slow-spi")) g_fast_spi = 0;
    else if (!strcmp(a, "--raw-twi")) g_twi_fix = 0;
    else if (!strcmp(a, "--twi-timing")) {
      const char* m = NEXT();
      if (!strcmp(m, "real")) g_twi_real = 1;
      else if (!strcmp(m, "simavr")) g_twi_real = 0;
      else die("--twi-timing real|simavr, not '%s'", m);
    }
    else if (!strcmp(a, "--boot")) {
      const char* m = NEXT();
      if (!strcmp(m, "none")) g_boot = BOOT_NONE;
      else if (!strcmp(m, "optiboot")) g_boot = BOOT_OPTIBOOT;
      else if (!strcmp(m, "optiboot44")) g_boot = BOOT_OPTIBOOT44;
      else if (!strcmp(m, "stk500v2")) g_boot = BOOT_STK500V2;
      else die("--boot none|optiboot|optiboot44|stk500v2, not '%s'", m);
    }
    else if (!strcmp(a, "--i2c")) i2c_list = NEXT();
    else if (!strcmp(a, "--spi-cycles")) g_spi_cycles = (uint32_t)parse_num(NEXT(), "--spi-cycles");
    else if (!strcmp(a, "--esc")) {
      const char* m = NEXT();
      if (!strcmp(m, "none")) esc_mode = ESC_NONE;
      else if (!strcmp(m, "ff")) esc_mode = ESC_FF;
      else if (!strcmp(m, "lan9252")) esc_mode = ESC_LAN9252;
      else die("--esc none|ff|lan9252, not '%s'", m);
    } else if (!strcmp(a, "--at")) {
      const char* spec = NEXT();
      const char* colon = strchr(spec, ':');
      if (!colon) die("--at MS:ACTION, not '%s'", spec);
      double t = atof(spec);
      g_ev = (ev_t*)realloc(g_ev, (g_ev_len + 1) * sizeof *g_ev);
      if (!g_ev) die("out of memory");
      g_ev[g_ev_len].cycle = (uint64_t)(t * (double)g_freq / 1000.0);
      g_ev[g_ev_len].action = strdup(colon + 1);
      ++g_ev_len;
    } else if (!strcmp(a, "-h") || !strcmp(a, "--help")) usage();
    else if (a[0] == '-') die("unknown option '%s'", a);
    else elf = a;
#undef NEXT
  }
  if (!mcu || !elf) usage();
  i2c_models_init();
  g_twi_trace = getenv("CC_SIMAVR_TWI_TRACE") != 0;
  if (i2c_list) i2c_enable(i2c_list);
  qsort(g_ev, g_ev_len, sizeof *g_ev, ev_cmp);

  /* stdout belongs to the firmware's UART; libsimavr's printf()s go to stderr */
  int uart_fd = dup(1);
  if (uart_fd < 0 || dup2(2, 1) < 0) die("dup: %s", strerror(errno));
  g_uart_out = uart_path ? fopen(uart_path, "wb") : fdopen(uart_fd, "wb");
  if (!g_uart_out) die("cannot open uart output: %s", strerror(errno));
  FILE* report = report_path ? fopen(report_path, "w") : stderr;
  if (!report) die("cannot open report: %s", strerror(errno));

  board_setup(mcu, elf, esc_mode, ready_us, cs_spec, verbose);
  core_put(0x0130, 2, (uint32_t)al0);
  core_put(0x0440, 2, wd0 ? 1u : 0u);
  const uint64_t end = (uint64_t)(ms * (double)g_freq / 1000.0);
  const double t0 = now_wall();
  const char* why = board_run(end, wall_limit);
  const char* stop = why ? why : "time";
  const double wall = now_wall() - t0;
  fflush(g_uart_out);

  /* ---- report (JSON) */
  fprintf(report, "{\n  \"mcu\": \"%s\", \"freq\": %llu, \"elf\": \"%s\",\n", mcu,
          (unsigned long long)g_freq, elf);
  fprintf(report, "  \"stop\": \"%s\", \"cycles\": %llu, \"sim_ms\": %.3f, \"wall_s\": %.3f,"
                  " \"sim_mhz\": %.2f,\n",
          stop, (unsigned long long)g_avr->cycle, cyc_ms(g_avr->cycle), wall,
          wall > 0 ? (double)g_avr->cycle / wall / 1e6 : 0.0);
  fprintf(report, "  \"resets\": %u, \"reset_ms\": [", g_resets);
  for (uint32_t i = 0; i < g_resets && i < MAX_RESETS; ++i)
    fprintf(report, "%s%.3f", i ? ", " : "", cyc_ms(g_reset_cycle[i]));
  fprintf(report, "], \"watchdog_fired_msgs\": %u, \"boot_handovers\": %u,\n", g_wd_log_msgs,
          g_boot_handovers);
  fprintf(report, "  \"uart_bytes\": %llu,\n", (unsigned long long)g_uart_bytes);

  int hot = -1;
  for (int i = 0; i < g_wdr_sites; ++i)
    if (hot < 0 || g_wdr[i].count > g_wdr[hot].count) hot = i;
  fprintf(report, "  \"wdr_sites\": [");
  for (int i = 0; i < g_wdr_sites; ++i)
    fprintf(report, "%s{\"pc\": \"0x%05X\", \"count\": %llu, \"first_ms\": %.3f, \"last_ms\": %.3f}",
            i ? ", " : "", g_wdr[i].pc, (unsigned long long)g_wdr[i].count, cyc_ms(g_wdr[i].first),
            cyc_ms(g_wdr[i].last));
  fprintf(report, "],\n");
  if (hot >= 0 && g_wdr[hot].iv_len > 0) {
    wdr_site_t* s = &g_wdr[hot];
    uint64_t sum = 0;
    for (size_t k = 0; k < s->iv_len; ++k) sum += s->iv[k];
    size_t over2 = 0, over10 = 0;
    for (size_t k = 0; k < s->iv_len; ++k) {
      over2 += s->iv[k] > g_freq / 500u;
      over10 += s->iv[k] > g_freq / 100u;
    }
    /* main-loop iterations ended in each simulated millisecond, for comparisons over the
       same window as a firmware STA line (win_ms ending at its MS stamp) */
    const size_t nms = (size_t)(cyc_ms(g_avr->cycle)) + 1;
    uint32_t* per_ms = (uint32_t*)calloc(nms, sizeof *per_ms);
    if (per_ms) {
      uint64_t t = s->first;
      for (size_t k = 0; k < s->iv_len; ++k) {
        t += s->iv[k];
        size_t b = (size_t)(t * 1000u / g_freq);
        if (b < nms) ++per_ms[b];
      }
    }
    qsort(s->iv, s->iv_len, sizeof *s->iv, u64_cmp);
    size_t n = s->iv_len;
    double span_s = (double)(s->last - s->first) / (double)g_freq;
    fprintf(report,
            "  \"loop\": {\"pc\": \"0x%05X\", \"iterations\": %llu, \"first_ms\": %.3f,"
            " \"rate_hz\": %.1f, \"interval_us\": {\"min\": %.2f, \"p50\": %.2f, \"p99\": %.2f,"
            " \"max\": %.2f, \"mean\": %.2f}, \"over_2ms\": %zu, \"over_10ms\": %zu,",
            s->pc, (unsigned long long)s->count, cyc_ms(s->first),
            span_s > 0 ? (double)n / span_s : 0.0, cyc_us(s->iv[0]), cyc_us(s->iv[n / 2]),
            cyc_us(s->iv[(n * 99) / 100 < n ? (n * 99) / 100 : n - 1]), cyc_us(s->iv[n - 1]),
            cyc_us(sum) / (double)n, over2, over10);
    fprintf(report, " \"long_end_ms\": [");
    for (size_t k = 0; k < s->long_n; ++k) fprintf(report, "%s%.3f", k ? ", " : "", cyc_ms(s->long_end[k]));
    fprintf(report, "], \"per_ms\": [");
    for (size_t k = 0; per_ms && k < nms; ++k) fprintf(report, "%s%u", k ? "," : "", per_ms[k]);
    fprintf(report, "]},\n");
    free(per_ms);
  } else {
    fprintf(report, "  \"loop\": null,\n");
  }
  report_profile(report, &g_fw.f);
  fprintf(report, "  \"i2c\": {\"starts\": %u, \"addr_attempts\": {", g_twi_starts);
  int first = 1;
  for (int a = 0; a < 128; ++a)
    if (g_twi_addr_count[a]) {
      fprintf(report, "%s\"0x%02X\": %u", first ? "" : ", ", a, g_twi_addr_count[a]);
      first = 0;
    }
  fprintf(report, "}, \"addr_acked\": {");
  first = 1;
  for (int a = 0; a < 128; ++a)
    if (g_twi_addr_acked[a]) {
      fprintf(report, "%s\"0x%02X\": %u", first ? "" : ", ", a, g_twi_addr_acked[a]);
      first = 0;
    }
  fprintf(report, "}, \"sla_nack_fixed\": %u, \"sla_ack_fixed\": %u, \"twint_cleared\": %llu,"
                  " \"timing\": \"%s\", \"scl_cycles\": %u, \"retimed\": %llu, \"bytes_timed\": %llu,"
                  " \"stops_timed\": %llu, \"transactions\": %llu, \"transaction_us\": %.2f,"
                  " \"twsr\": {",
          g_twi_fixed, g_twi_sla_ack_fixed, (unsigned long long)g_twint_cleared,
          g_twi_real ? "real" : "simavr", twi_scl_cycles(g_avr), (unsigned long long)g_twi_retimed,
          (unsigned long long)g_twi_bytes_timed, (unsigned long long)g_twi_stops_timed,
          (unsigned long long)g_twi_txns, g_twi_txns ? cyc_us(g_twi_txn_cycles) / (double)g_twi_txns : 0.0);
  first = 1;
  for (int a = 0; a < 256; ++a)
    if (g_twi_status[a]) {
      fprintf(report, "%s\"0x%02X\": %u", first ? "" : ", ", a, g_twi_status[a]);
      first = 0;
    }
  fprintf(report, "}},\n");
  report_i2c_models(report);
  fprintf(report, "  \"spi\": {\"fast\": %s, \"cycles_per_byte\": %u, \"bytes\": %llu},\n",
          g_fast_spi ? "true" : "false", g_fast_spi ? g_spi_cycles : 1600u,
          (unsigned long long)g_spi_fast_bytes);
  static const char* mode_names[] = {"none", "ff", "lan9252"};
  fprintf(report,
          "  \"esc\": {\"mode\": \"%s\", \"spi_bytes\": %llu, \"transactions\": %llu,"
          " \"digital_resets\": %llu, \"byte_test_reads\": %llu, \"byte_test_ok_reads\": %llu,"
          " \"hwcfg_ready_reads\": %llu, \"csr_reads\": %llu, \"csr_writes\": %llu,"
          " \"al_reads\": %llu, \"pram_reads\": %llu, \"pram_writes\": %llu, \"bad_cmds\": %llu,"
          " \"heartbeats\": %llu, \"al\": \"0x%04X\",\n",
          mode_names[esc_mode], (unsigned long long)g_lan.bytes,
          (unsigned long long)g_lan.transactions, (unsigned long long)g_esc.digitalResets(),
          (unsigned long long)g_esc.byteTestReads(), (unsigned long long)g_esc.byteTestOkReads(),
          (unsigned long long)g_esc.hwCfgReadyReads(), (unsigned long long)g_esc.csrReads(),
          (unsigned long long)g_esc.csrWrites(), (unsigned long long)g_esc.alStatusReads(),
          (unsigned long long)g_esc.pramReads(), (unsigned long long)g_esc.pramWrites(),
          (unsigned long long)g_esc.protocolErrors(), (unsigned long long)g_lan.hb_count,
          core_get(0x0130, 2));
  const emu::EmuEsc::PramWrite& last = g_esc.lastPramWrite();
  fprintf(report, "    \"inputs\": {\"addr\": \"0x%04X\", \"len\": %u, \"ms\": %.3f, \"hex\": \"",
          last.addr, last.len, (double)last.atNs / 1e6);
  for (uint32_t k = 0; k < last.len && k < sizeof last.data; ++k) fprintf(report, "%02X", last.data[k]);
  fprintf(report, "\"}}\n}\n");
  if (report != stderr) fclose(report);
  if (g_uart_out) fclose(g_uart_out);
  if (g_uart_times) fclose(g_uart_times);
  return strcmp(stop, "crashed") == 0 ? 3 : 0;
}
#endif  /* !CC_SIMAVR_LIB */
