// libcc_simavr.so: the simavr back end of the emulator. The same harness as the command
// line (cc_simavr.cpp: real TWI byte timing, TWI status fixes, fast SPI, the shared device
// models), compiled once more without main(), behind a C ABI that mirrors the host build's
// ccs_* functions (firmware/hostsim/hostsim.cpp) as far as a real .elf allows, so that
// host/cranecat/emu/firmware_slaves.py drives either.
//
// Each board runs in a thread of its own (the harness state is thread_local): ccs_run_until_ns
// only moves the board's target time and returns; the thread runs the AVR towards it in
// slices of kSliceUs and, between slices, applies what the caller asked for (sensor inputs,
// faults, serial bytes) and publishes what the caller reads (PCA9685 pulses, the last
// inputs image, serial output, counters). The caller never touches a model directly, so
// no lock is held while the AVR runs. When the AVR is slower than wall-clock time it lags
// its target; ccs_now_ns says by how much.
#define CC_SIMAVR_LIB 1
#include "cc_simavr.cpp"

#include <condition_variable>
#include <mutex>
#include <thread>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <avr_eeprom.h>

#include "backend_common.h"
#include "output_app.h"

#define CCS_API extern "C" __attribute__((visibility("default")))

namespace {

const int kAbiVersion = 1;
const uint32_t kSliceUs = 250;  // simulated time between two exchanges with the caller
const int kBoardNice = 5;

struct Fault {
  int which, fault, on;
};

// Everything the caller and the board thread exchange, guarded by `mu`.
struct Exchange {
  std::mutex mu;
  std::condition_variable wake;
  bool stop = false;
  bool started = false;            // ccs_begin: the AVR may run
  bool ready = false;              // the board thread finished its set-up (ok or not)
  char error[256] = "";
  uint64_t targetNs = 0;
  // caller -> board
  bool haveInputs = false;
  uint16_t raw[3] = {0, 0, 0};
  uint16_t tofMm = 0;
  float accel[3] = {0, 0, 1}, gyro[3] = {0, 0, 0};
  int64_t tofMeasurementUs = -1;   // -1: unchanged; 0: the programmed timing budget
  std::vector<Fault> faults;
  std::vector<uint8_t> rx;
  // board -> caller
  uint64_t nowNs = 0;
  uint64_t wdrs = 0;
  uint32_t pramWrites = 0;
  uint16_t ticks[16] = {};
  emu::EmuEsc::PramWrite image = {};
  uint32_t images = 0;             // completed input images seen
  std::vector<uint8_t> tx;
  bool diag = false;
};

struct Handle {
  int kind = 0;                    // 0 input slave (ATmega2560), 1 output slave (ATmega328P)
  uint8_t* memory = 0;             // the caller's ESC memory
  uint32_t memorySize = 0;
  hostsim::RamNv nv;               // EEPROM contents at power-on
  bool haveNv = false;
  uint64_t wdrsRead = 0;
  Exchange x;
  std::thread thread;
};

// ---- board thread ------------------------------------------------------------------------

emu::Device* device(int kind, int which) {
  if (kind == 1) return which == 0 ? &g_pca : 0;
  if (which >= 0 && which < N_ENC) return &g_enc[which];
  if (which == 3) return &g_tof;
  if (which == 4) return &g_mpu;
  if (which == 5) return &g_mux;
  return 0;
}

void applyInputs(Handle* h) {
  Exchange& x = h->x;
  if (x.haveInputs) {
    for (int i = 0; i < N_ENC; ++i) g_enc[i].setRaw(x.raw[i]);
    g_tof.setDistanceMm(g_tof_mm = x.tofMm);
    g_mpu.setAccelG(x.accel[0], x.accel[1], x.accel[2]);
    g_mpu.setGyroDps(x.gyro[0], x.gyro[1], x.gyro[2]);
    x.haveInputs = false;
  }
  if (x.tofMeasurementUs >= 0) {
    g_tof.setMeasurementUs((uint32_t)x.tofMeasurementUs);
    x.tofMeasurementUs = -1;
  }
  for (const Fault& f : x.faults) {
    emu::Device* d = device(h->kind, f.which);
    if (!d) continue;
    if (f.fault == 0) d->setPresent(!f.on);
    else d->faults.addrNack = f.on ? emu::Faults::kForever : 0;
  }
  x.faults.clear();
  if (!x.rx.empty()) {  // serial RX at the UART's pace (one byte per 100 us)
    uint64_t t = g_avr->cycle;
    if (g_rx_len > g_rx_pos && g_rx[g_rx_len - 1].cycle > t) t = g_rx[g_rx_len - 1].cycle;
    for (uint8_t b : x.rx) {
      if (g_rx_len == g_rx_cap) {
        g_rx_cap = g_rx_cap ? 2 * g_rx_cap : 256;
        g_rx = (rx_byte_t*)realloc(g_rx, g_rx_cap * sizeof *g_rx);
        if (!g_rx) die("out of memory");
      }
      t += g_freq / 10000;
      g_rx[g_rx_len].cycle = t;
      g_rx[g_rx_len].byte = b;
      ++g_rx_len;
    }
    x.rx.clear();
  }
}

void publish(Handle* h, std::vector<uint8_t>& uart) {
  Exchange& x = h->x;
  x.nowNs = g_avr->cycle * 1000000000ull / g_freq;
  x.wdrs = g_wdr_total;
  x.pramWrites = g_esc.pramWrites();
  if (h->kind == 1) {
    g_pca.tick(x.nowNs);
    for (uint8_t ch = 0; ch < 16; ++ch)
      x.ticks[ch] = g_pca.faults.addrNack || !g_pca.present() ? 0 : g_pca.pulseTicks(ch);
  }
  const emu::EmuEsc::PramWrite& w = g_esc.lastPramWrite();
  if (w.len && w.atNs != x.image.atNs) {
    x.image = w;
    ++x.images;
  }
  if (x.diag) x.tx.insert(x.tx.end(), uart.begin(), uart.end());
  uart.clear();
}

// The first cycle at or after t_ns: a board that reached it has reached t_ns.
uint64_t cycleOf(uint64_t ns) { return (ns * g_freq + 999999999ull) / 1000000000ull; }

// A board thread never competes with the emulator's frame handling: whatever scheduling the
// creating thread has (cranecat-emu runs SCHED_FIFO), an AVR runs at normal priority, niced,
// and lags wall-clock time rather than delay a frame.
void demote() {
  sched_param sp;
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), kBoardNice);
}

void boardThread(Handle* h, std::string mcu, std::string elf, std::string i2c) {
  Exchange& x = h->x;
  demote();
  std::vector<uint8_t> uart;
  try {
    g_loop_stats = 0;
    g_uart_capture = &uart;
    i2c_models_init();
    i2c_enable(i2c.c_str());
    board_setup(mcu.c_str(), elf.c_str(), ESC_LAN9252, 1000, 0, 0);
    if (h->memory) g_esc.attachMemory(h->memory, h->memorySize);
    if (h->haveNv) {
      avr_eeprom_desc_t ee;
      ee.ee = h->nv.mem;
      ee.offset = 0;
      ee.size = (uint16_t)(g_avr->e2end + 1 < sizeof h->nv.mem ? g_avr->e2end + 1 : sizeof h->nv.mem);
      avr_ioctl(g_avr, AVR_IOCTL_EEPROM_SET, &ee);
    }
  } catch (const BoardError& e) {
    std::lock_guard<std::mutex> lock(x.mu);
    snprintf(x.error, sizeof x.error, "%s", e.what);
    x.ready = true;
    x.wake.notify_all();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(x.mu);
    x.ready = true;
    x.wake.notify_all();
  }
  const uint64_t slice = (uint64_t)kSliceUs * g_freq / 1000000u;
  for (;;) {
    uint64_t targetCycle;
    {
      std::unique_lock<std::mutex> lock(x.mu);
      applyInputs(h);
      publish(h, uart);
      x.wake.notify_all();
      const uint64_t cycle = g_avr->cycle;
      x.wake.wait(lock, [&] { return x.stop || (x.started && cycleOf(x.targetNs) > cycle); });
      if (x.stop) break;
      targetCycle = cycleOf(x.targetNs);
    }
    const char* why = board_run(std::min(targetCycle, g_avr->cycle + slice), 0);
    if (why) {  // the core stopped (crash): say so and end the thread
      std::lock_guard<std::mutex> lock(x.mu);
      snprintf(x.error, sizeof x.error, "simavr: the AVR stopped (%s)", why);
      x.stop = true;
      x.wake.notify_all();
    }
  }
  avr_terminate(g_avr);
}

}  // namespace

// ---- C ABI -------------------------------------------------------------------------------

CCS_API int ccs_abi_version() { return kAbiVersion; }

CCS_API uint32_t ccs_pdo_sizes(int kind) { return hostsim::pdoSizes(kind); }

CCS_API Handle* ccs_create(int kind) {
  if (kind != 0 && kind != 1) return 0;
  Handle* h = new (std::nothrow) Handle;
  if (h) h->kind = kind;
  return h;
}

// The ESC memory SOEM sees (size bytes from ESC address 0); before ccs_load_elf.
CCS_API void ccs_attach_esc_memory(Handle* h, uint8_t* mem, uint32_t size) {
  h->memory = mem;
  h->memorySize = size;
}

// The encoder zero record in the input slave's EEPROM; before ccs_load_elf.
CCS_API int ccs_store_zero(Handle* h, const int32_t* offsets) {
  if (h->kind != 0) return 0;
  h->haveNv = hostsim::writeZeroRecord(h->nv, offsets);
  return h->haveNv ? 1 : 0;
}

// Load the image into a new AVR in the board's thread, with the crane's devices on its TWI
// and the LAN9252 behind CS D9. 1 = ok; 0 = failed, the reason in err (cap bytes).
CCS_API int ccs_load_elf(Handle* h, const char* elf, char* err, uint32_t cap) {
  const char* mcu = h->kind == 0 ? "atmega2560" : "atmega328p";
  const char* i2c = h->kind == 0 ? "tca9548a,as5600,mpu9250,vl53l0x" : "pca9685";
  h->thread = std::thread(boardThread, h, std::string(mcu), std::string(elf), std::string(i2c));
  std::unique_lock<std::mutex> lock(h->x.mu);
  h->x.wake.wait(lock, [&] { return h->x.ready; });
  if (h->x.error[0]) {
    snprintf(err, cap, "%s", h->x.error);
    lock.unlock();
    h->thread.join();
    return 0;
  }
  return 1;
}

CCS_API void ccs_destroy(Handle* h) {
  if (!h) return;
  if (h->thread.joinable()) {
    {
      std::lock_guard<std::mutex> lock(h->x.mu);
      h->x.stop = true;
      h->x.wake.notify_all();
    }
    h->thread.join();
  }
  delete h;
}

CCS_API void ccs_begin(Handle* h) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  h->x.started = true;
  h->x.wake.notify_all();
}

// The firmware always talks on UART0; this only starts handing its bytes to the caller.
CCS_API void ccs_enable_diag(Handle* h) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  h->x.diag = true;
}

CCS_API uint32_t ccs_diag_read(Handle* h, uint8_t* out, uint32_t cap) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  const uint32_t n = (uint32_t)std::min<size_t>(cap, h->x.tx.size());
  memcpy(out, h->x.tx.data(), n);
  h->x.tx.erase(h->x.tx.begin(), h->x.tx.begin() + n);
  return n;
}

CCS_API uint32_t ccs_diag_write(Handle* h, const uint8_t* data, uint32_t len) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  h->x.rx.insert(h->x.rx.end(), data, data + len);
  return len;
}

// The AVR's simulated time (it may lag the target when simavr is slower than wall-clock).
CCS_API uint64_t ccs_now_ns(Handle* h) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  return h->x.nowNs;
}

// Let the AVR run until t_ns (simulated) and return at once; the count is of main-loop
// watchdog resets (WDR) executed since the previous call: the firmware's loop iterations.
CCS_API uint32_t ccs_run_until_ns(Handle* h, uint64_t t_ns) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  if (t_ns > h->x.targetNs) h->x.targetNs = t_ns;
  h->x.wake.notify_all();
  const uint32_t n = (uint32_t)(h->x.wdrs - h->wdrsRead);
  h->wdrsRead = h->x.wdrs;
  return n;
}

// Wait until the AVR has reached the target (for tests and benchmarks); 0 on a stopped AVR.
CCS_API int ccs_wait_ns(Handle* h, uint64_t t_ns) {
  std::unique_lock<std::mutex> lock(h->x.mu);
  if (t_ns > h->x.targetNs) h->x.targetNs = t_ns;
  h->x.wake.notify_all();
  h->x.wake.wait(lock, [&] { return h->x.stop || h->x.nowNs >= t_ns; });
  return h->x.stop ? 0 : 1;
}

// Why the AVR stopped ("" while it runs).
CCS_API const char* ccs_error(Handle* h) { return h->x.error; }

CCS_API uint32_t ccs_pram_writes(Handle* h) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  return h->x.pramWrites;
}

// The last input image the firmware completed (a whole process RAM write, never a torn
// one); returns how many images have completed so far.
CCS_API uint32_t ccs_inputs_image(Handle* h, uint8_t* data, uint16_t len) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  const uint16_t n = std::min<uint16_t>(len, h->x.image.len);
  memcpy(data, h->x.image.data, n);
  return h->x.images;
}

CCS_API void ccs_set_inputs(Handle* h, const uint16_t* encoder_raw, uint16_t tof_mm,
                            const float* accel_g, const float* gyro_dps) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  Exchange& x = h->x;
  memcpy(x.raw, encoder_raw, sizeof x.raw);
  x.tofMm = tof_mm;
  memcpy(x.accel, accel_g, sizeof x.accel);
  memcpy(x.gyro, gyro_dps, sizeof x.gyro);
  x.haveInputs = true;
}

CCS_API void ccs_set_tof_measurement_us(Handle* h, uint32_t us) {
  std::lock_guard<std::mutex> lock(h->x.mu);
  h->x.tofMeasurementUs = us;
}

CCS_API int ccs_pca_ticks(Handle* h, uint8_t first, uint8_t count, uint16_t* ticks) {
  if (h->kind != 1 || (uint32_t)first + count > 16) return 0;
  std::lock_guard<std::mutex> lock(h->x.mu);
  memcpy(ticks, h->x.ticks + first, count * sizeof *ticks);
  return count;
}

CCS_API uint8_t ccs_output_first_channel() { return cc::OutputApp::kFirstPcaChannel; }

// As the host build: fault 0 = device absent, 1 = address NACK; devices numbered as there.
CCS_API int ccs_set_fault(Handle* h, int which, int fault, int on) {
  if ((fault != 0 && fault != 1) || which < 0 || which > (h->kind == 0 ? 5 : 0)) return 0;
  std::lock_guard<std::mutex> lock(h->x.mu);
  h->x.faults.push_back(Fault{which, fault, on});
  return 1;
}
