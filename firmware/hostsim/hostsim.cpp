// C ABI around the firmware's own application code, built for the host (one shared
// library per input-slave tilt-filter build). The emulator (host/cranecat/emu) drives it
// with ctypes: it sets the devices' physical inputs, runs the firmware loop on a virtual
// clock up to a given time, and reads the PCA9685's LED registers back.
//
// Everything below the ABI is the firmware as on the boards: InputApp / OutputApp, the
// drivers and the Lan9252 driver, talking to the emu_i2c device models and the emu_esc
// LAN9252 PDI model. The PDI model either keeps its own ESC memory (`cranecat sim`: the
// host plays an ideal master through ccs_master_*) or works on memory the caller owns
// (the emulated EtherCAT segment: the Python ESC's memory, read and written by SOEM).
#include <new>
#include <stdint.h>
#include <string.h>

#include "cranecat_pdo.h"
#include "diag_channel.h"
#include "emu_bus.h"
#include "emu_devices.h"
#include "emu_esc.h"
#include "backend_common.h"
#include "input_app.h"
#include "lan9252.h"
#include "nv_store.h"
#include "output_app.h"
#include "pca9685.h"
#include "recovering_i2c_bus.h"
#include "tilt_filter.h"
#include "virtual_clock.h"
#include "zero_store.h"

#define CCS_API extern "C" __attribute__((visibility("default")))

namespace {

// Bumped whenever a signature below changes; the Python side refuses another value.
const int kAbiVersion = 3;
// CPU time of one loop iteration beyond the modelled bus traffic (as the native tests).
const uint32_t kRestOfLoopUs = 50;

// The board's USB serial port as the diag channel sees it: a TX buffer of the size of
// HardwareSerial's (64 bytes) that the host drains (ccs_diag_read) and an RX buffer the host
// fills (ccs_diag_write). Draining is the wire; no baud rate is modelled.
class HostSerial : public cc::SerialPort {
 public:
  enum : size_t { kTx = 64, kRx = 64 };
  size_t availableForWrite() const override { return kTx - txLen_; }
  size_t write(const uint8_t* data, size_t len) override {
    const size_t n = len < availableForWrite() ? len : availableForWrite();
    memcpy(tx_ + txLen_, data, n);
    txLen_ += n;
    return n;
  }
  int available() const override { return (int)(rxLen_ - rxPos_); }
  int read() override { return rxPos_ < rxLen_ ? rx_[rxPos_++] : -1; }

  uint32_t drain(uint8_t* out, uint32_t cap) {
    const uint32_t n = txLen_ < cap ? (uint32_t)txLen_ : cap;
    memcpy(out, tx_, n);
    memmove(tx_, tx_ + n, txLen_ - n);
    txLen_ -= n;
    return n;
  }
  uint32_t feed(const uint8_t* in, uint32_t len) {
    if (rxPos_ == rxLen_) rxPos_ = rxLen_ = 0;
    const uint32_t room = (uint32_t)(kRx - rxLen_);
    const uint32_t n = len < room ? len : room;   // a full RX buffer drops, as a UART's does
    memcpy(rx_ + rxLen_, in, n);
    rxLen_ += n;
    return n;
  }

 private:
  uint8_t tx_[kTx];
  size_t txLen_ = 0;
  uint8_t rx_[kRx];
  size_t rxLen_ = 0, rxPos_ = 0;
};

struct Slave {
  explicit Slave(uint32_t timeoutUs)
      : bus(clock, 400000u, timeoutUs), escDev(clock), esc(escDev, clock) {}
  virtual ~Slave() {}
  virtual void begin() = 0;
  virtual void poll() = 0;
  uint32_t millis() const { return (uint32_t)(clock.nanos() / 1000000u); }
  // Completed sample sets that carry a new ToF range (input slave).
  virtual uint32_t sets() const { return 0; }
  uint32_t setOverheadUs = 0;                   // extra time after each such set

  emu::VirtualClock clock{0};
  emu::EmuBus bus;
  emu::EmuEsc escDev;
  cc::Lan9252 esc;
  bool external = false;
  // The diag channel as on the board (main.cpp), when ccs_enable_diag asked for it.
  HostSerial serial;
  cc::diag::Identity id;
  cc::diag::Channel* diag = 0;
};

// Mega 2560: TCA9548A 0x70 with AS5600 on channels 1..3, VL53L0X and MPU9250 upstream;
// Wire at 400 kHz with a 600 us timeout (firmware/input_slave/main.cpp).
struct InputSlave : Slave {
  InputSlave() : Slave(600u) {
    bus.attach(mux);
    for (uint8_t i = 0; i < 3; ++i) bus.attach(enc[i], mux, (uint8_t)(i + 1));
    bus.attach(tof);
    bus.attach(imu);
  }
  ~InputSlave() override {
    if (app) app->~InputApp();
    if (diag) diag->~Channel();
  }
  void enableDiag() {
    id.device = CC_DIAG_F("input_slave");
    id.board = CC_DIAG_F("host");
    id.fw_version = CC_DIAG_F("0.1.0");
    id.git_describe = CC_DIAG_F(CC_GIT_DESCRIBE);
    id.build_flags = CC_DIAG_F("tilt:" CC_TILT_FILTER_NAME);
    id.vendor_id = CC_VENDOR_ID;
    id.product_code = CC_INPUT_SLAVE_PRODUCT_CODE;
    id.revision = CC_INPUT_SLAVE_REVISION;
    diag = new (diagStore) cc::diag::StaticChannel<1024>(serial, id);
    diag->setValFieldsPerCall(4);
  }
  void begin() override {
    app = new (appStore) cc::InputApp(bus, esc, nv, clock, diag);
    if (diag) diag->begin(millis());
    app->begin();
  }
  void poll() override { app->poll(); }
  uint32_t sets() const override {
    if (!app) return 0;
    if (app->cycles() != lastCycles_) {
      lastCycles_ = app->cycles();
      if (app->tx().health & CC_INPUT_SLAVE_TX_HEALTH_TOF_FRESH_MASK) ++freshSets_;
    }
    return freshSets_;
  }
  mutable uint32_t lastCycles_ = 0, freshSets_ = 0;

  emu::EmuTca9548a mux;
  emu::EmuAs5600 enc[3];
  emu::EmuVl53l0x tof;
  emu::EmuMpu9250 imu;
  hostsim::RamNv nv;
  cc::InputApp* app = 0;
  alignas(cc::InputApp) unsigned char appStore[sizeof(cc::InputApp)];
  alignas(cc::diag::StaticChannel<1024>) unsigned char diagStore[sizeof(cc::diag::StaticChannel<1024>)];
};

// Uno: PCA9685 0x40 behind a RecoveringI2cBus, TWI at 400 kHz with a 1 ms timeout
// (firmware/output_slave/main.cpp).
struct OutputSlave : Slave {
  OutputSlave() : Slave(1000u), rbus(bus, clock), pca(rbus, clock) { bus.attach(pcaDev); }
  ~OutputSlave() override {
    if (app) app->~OutputApp();
    if (diag) diag->~Channel();
  }
  void enableDiag() {
    id.device = CC_DIAG_F("output_slave");
    id.board = CC_DIAG_F("host");
    id.fw_version = CC_DIAG_F("0.1.0");
    id.git_describe = CC_DIAG_F(CC_GIT_DESCRIBE);
    id.build_flags = CC_DIAG_F("servos:6");
    id.vendor_id = CC_VENDOR_ID;
    id.product_code = CC_OUTPUT_SLAVE_PRODUCT_CODE;
    id.revision = CC_OUTPUT_SLAVE_REVISION;
    diag = new (diagStore) cc::diag::StaticChannel<320>(serial, id);
    diag->setValFieldsPerCall(4);
  }
  void begin() override {
    app = new (appStore) cc::OutputApp(esc, pca, clock, diag);
    if (diag) diag->begin(millis());
    app->begin();
  }
  void poll() override { app->poll(); }

  emu::EmuPca9685 pcaDev;
  cc::RecoveringI2cBus rbus;
  cc::Pca9685 pca;
  cc::OutputApp* app = 0;
  alignas(cc::OutputApp) unsigned char appStore[sizeof(cc::OutputApp)];
  alignas(cc::diag::StaticChannel<320>) unsigned char diagStore[sizeof(cc::diag::StaticChannel<320>)];
};

InputSlave* asInput(Slave* s) { return static_cast<InputSlave*>(s); }
OutputSlave* asOutput(Slave* s) { return static_cast<OutputSlave*>(s); }

// Device numbers of ccs_set_fault: input slave 0..2 encoders, 3 ToF, 4 IMU, 5 mux;
// output slave 0 = PCA9685.
emu::Device* device(Slave* s, int kind, int which) {
  if (kind == 0) {
    InputSlave* in = asInput(s);
    if (which >= 0 && which < 3) return &in->enc[which];
    if (which == 3) return &in->tof;
    if (which == 4) return &in->imu;
    if (which == 5) return &in->mux;
    return 0;
  }
  return which == 0 ? &asOutput(s)->pcaDev : 0;
}

struct Handle {
  int kind;  // 0 input slave, 1 output slave
  Slave* slave;
};

}  // namespace

CCS_API int ccs_abi_version() { return kAbiVersion; }

CCS_API const char* ccs_tilt_filter() { return CC_TILT_FILTER_NAME; }

CCS_API uint32_t ccs_pdo_sizes(int kind) { return hostsim::pdoSizes(kind); }

CCS_API Handle* ccs_create(int kind) {
  if (kind != 0 && kind != 1) return 0;
  Handle* h = new (std::nothrow) Handle;
  if (!h) return 0;
  h->kind = kind;
  h->slave = kind == 0 ? static_cast<Slave*>(new (std::nothrow) InputSlave)
                       : static_cast<Slave*>(new (std::nothrow) OutputSlave);
  if (!h->slave) {
    delete h;
    return 0;
  }
  return h;
}

CCS_API void ccs_destroy(Handle* h) {
  if (!h) return;
  delete h->slave;
  delete h;
}

// The ESC memory SOEM sees (size bytes from ESC address 0); call before ccs_begin.
CCS_API void ccs_attach_esc_memory(Handle* h, uint8_t* mem, uint32_t size) {
  h->slave->escDev.attachMemory(mem, size);
  h->slave->external = true;
}

// Encoder zero offsets persisted in the input slave's EEPROM (a calibrated crane), written
// with the firmware's own ZeroStore; call before ccs_begin.
CCS_API int ccs_store_zero(Handle* h, const int32_t* offsets) {
  if (h->kind != 0) return 0;
  return hostsim::writeZeroRecord(asInput(h->slave)->nv, offsets) ? 1 : 0;
}

// The firmware's diag channel on a host serial port (as main.cpp sets it up on the board);
// call before ccs_begin. Without it the apps run with no diag channel.
CCS_API void ccs_enable_diag(Handle* h) {
  if (h->slave->diag) return;
  if (h->kind == 0) {
    asInput(h->slave)->enableDiag();
  } else {
    asOutput(h->slave)->enableDiag();
  }
}

// Bytes the firmware wrote to its serial port since the last call (at most cap).
CCS_API uint32_t ccs_diag_read(Handle* h, uint8_t* out, uint32_t cap) {
  return h->slave->serial.drain(out, cap);
}

// Bytes arriving on the firmware's serial port (requests); returns how many fitted.
CCS_API uint32_t ccs_diag_write(Handle* h, const uint8_t* data, uint32_t len) {
  return h->slave->serial.feed(data, len);
}

CCS_API void ccs_begin(Handle* h) { h->slave->begin(); }

CCS_API uint64_t ccs_now_ns(Handle* h) { return h->slave->clock.nanos(); }

// Run loop iterations until the virtual clock reaches t_ns; returns how many ran.
CCS_API uint32_t ccs_run_until_ns(Handle* h, uint64_t t_ns) {
  Slave* s = h->slave;
  uint32_t n = 0;
  while (s->clock.nanos() < t_ns) {
    const uint32_t before = s->setOverheadUs ? s->sets() : 0;
    s->poll();
    s->bus.idle(kRestOfLoopUs);
    if (s->setOverheadUs && s->sets() != before) s->bus.idle(s->setOverheadUs);
    ++n;
  }
  return n;
}

// Time passes without the loop running (a hung MCU): devices still tick.
CCS_API void ccs_stall_until_ns(Handle* h, uint64_t t_ns) {
  Slave* s = h->slave;
  if (s->clock.nanos() < t_ns) s->clock.advanceNs(t_ns - s->clock.nanos());
  s->bus.tickDevices();
}

// ---- ideal master (own ESC memory only) -------------------------------------------------
CCS_API void ccs_master_set_al(Handle* h, uint8_t state, uint32_t watchdog_us) {
  h->slave->escDev.setAlState(state);
  h->slave->escDev.setWatchdogTimeUs(watchdog_us);
  h->slave->escDev.setWatchdogOk(true);
}

CCS_API void ccs_master_write_outputs(Handle* h, const uint8_t* data, uint16_t len) {
  h->slave->escDev.masterWriteOutputs(data, len);
}

CCS_API void ccs_master_read_inputs(Handle* h, uint8_t* data, uint16_t len) {
  h->slave->escDev.masterReadInputs(data, len);
}

CCS_API uint32_t ccs_pram_writes(Handle* h) { return h->slave->escDev.pramWrites(); }

// ---- input slave physics -----------------------------------------------------------------
CCS_API void ccs_set_inputs(Handle* h, const uint16_t* encoder_raw, uint16_t tof_mm,
                            const float* accel_g, const float* gyro_dps) {
  InputSlave* in = asInput(h->slave);
  for (int i = 0; i < 3; ++i) in->enc[i].setRaw(encoder_raw[i]);
  in->tof.setDistanceMm(tof_mm);
  in->imu.setAccelG(accel_g[0], accel_g[1], accel_g[2]);
  in->imu.setGyroDps(gyro_dps[0], gyro_dps[1], gyro_dps[2]);
}

// Time spent after every completed sample set with a new ToF range (e.g. a blocking debug
// print): paces the input slave like a sketch whose every pass reads all sensors and then
// does more than the firmware's loop.
CCS_API void ccs_set_set_overhead_us(Handle* h, uint32_t us) { h->slave->setOverheadUs = us; }

CCS_API void ccs_set_tof_measurement_us(Handle* h, uint32_t us) {
  if (h->kind == 0) asInput(h->slave)->tof.setMeasurementUs(us);
}

// ---- output slave: what the PCA9685 drives -----------------------------------------------
// Pulse length in PCA ticks of PCA channel first + i (i < count); 0 = no pulse (asleep,
// full off/on). Returns the number of channels written.
CCS_API int ccs_pca_ticks(Handle* h, uint8_t first, uint8_t count, uint16_t* ticks) {
  if (h->kind != 1) return 0;
  const emu::EmuPca9685& p = asOutput(h->slave)->pcaDev;
  for (uint8_t i = 0; i < count; ++i) ticks[i] = p.present() ? p.pulseTicks((uint8_t)(first + i)) : 0;
  return count;
}

CCS_API uint8_t ccs_output_first_channel() { return cc::OutputApp::kFirstPcaChannel; }

// The output slave's heartbeat timeout as built (OutputApp::defaultConfig()).
CCS_API uint32_t ccs_heartbeat_timeout_us() {
  return cc::OutputApp::defaultConfig().heartbeatTimeoutUs;
}

// ---- faults --------------------------------------------------------------------------------
// fault 0: device absent (on = absent); 1: address NACK on every transaction.
CCS_API int ccs_set_fault(Handle* h, int which, int fault, int on) {
  emu::Device* d = device(h->slave, h->kind, which);
  if (!d) return 0;
  if (fault == 0) {
    d->setPresent(!on);
  } else if (fault == 1) {
    d->faults.addrNack = on ? emu::Faults::kForever : 0;
  } else {
    return 0;
  }
  return 1;
}
