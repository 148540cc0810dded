// Input slave application (Arduino Mega 2560 + EasyCAT): three AS5600 encoders behind a
// TCA9548A (channels 1..3), a VL53L0X time-of-flight sensor and an MPU9250 IMU on the
// upstream I2C bus.
//
// Plain C++ on interfaces (I2cBus, I2cAsync, Esc, NvStore, Clock, optional diag
// channel), so the same code runs on the Mega and in the native tests.
//
// The sample set (3 x [mux select + the AS5600's planned read: plain angle, STATUS +
// angle, or pointer anchoring], the 14-byte IMU burst, and the VL53L0X's ranging step
// when due) is a background transfer list. Up to three lists are in flight: one runs, two
// wait in the TWI driver and start the moment the one before ends, so the bus runs back
// to back while the CPU catches up. poll() is one cooperative, never-blocking iteration:
//   - process-data exchange with the ESC when there is something new: a completed set
//     (every one: the host control loop's error grows with the age of the data it reads),
//     changed health, error counters or command ack (a fault shows in the next PDO), and
//     at least every maxPublishGapUs (commands, ESC status, PDI bring-up);
//   - master command handling (command/command_seq -> command_ack/command_result);
//   - the sensors: every list that has run (one, a second in a short iteration) goes to
//     the drivers and is a completed set (IMU sample through the tilt filter), then the
//     queue is refilled. A sensor that needs a synchronous step (ToF init, IMU init /
//     health check, a mux backing off) stops the listing; once the bus is idle the step
//     runs and listing resumes;
//   - health bits and error counters every iteration; the measured values (angles,
//     tilt, ToF range), sample_counter and cycle_us are the last completed set's, filled
//     into the TxPDO when it is published, so it always carries one coherent set;
//   - diagnostics (VAL chunk, STA, ESC line, at most one EVT) only in an iteration that
//     is still shorter than diagStartUs (after kMaxDiagSkips skips: 1.25 x diagStartUs);
//     events wait while a VAL line is in progress (an EVT would complete it at once).
// The bus is wrapped in a RecoveringI2cBus: a hung transaction triggers one bus clear.
#pragma once
#include <stdint.h>

#include "as5600.h"
#include "clock.h"
#include "cranecat_pdo.h"
#include "esc.h"
#include "i2c_async.h"
#include "mpu9250.h"
#include "nv_store.h"
#include "recovering_i2c_bus.h"
#include "tca9548a.h"
#include "tilt_filter.h"
#include "vl53l0x.h"
#include "zero_store.h"

namespace cc {
namespace diag {
class Channel;
enum class Source : uint8_t;
}

class InputApp {
 public:
  static const uint8_t kEncoders = 3;
  enum Command : uint8_t { kCmdNone = 0, kCmdZeroEncoders = 1, kCmdReinitSensors = 2 };
  enum Result : uint8_t { kResultOk = 0, kResultFailed = 1, kResultUnknown = 2 };

  struct Config {
    uint32_t tofPollUs;       // VL53L0X poll interval while ranging (it ranges every ~33 ms)
    uint32_t maxPublishGapUs; // ESC exchange at least this often, fresh data or not
    uint32_t diagStartUs;     // diag work only while the iteration is shorter than this
    float tiltTauS;           // complementary filter time constant
  };
  static Config defaultConfig() {
    Config c;
    c.tofPollUs = 4000;
    c.maxPublishGapUs = 2000;
    c.diagStartUs = 500;
    c.tiltTauS = 0.5f;
    return c;
  }

  // async moves the sample sets' bytes on the same bus as `bus` (which the synchronous
  // steps use while no list is in flight).
  InputApp(I2cBus& bus, I2cAsync& async, Esc& esc, NvStore& nv, const Clock& clock,
           diag::Channel* diag = 0, const Config& config = defaultConfig());

  void begin();
  void poll();
  const cc_input_slave_tx_t& tx() const { return tx_; }
  const As5600& encoder(uint8_t i) const { return *enc_[i]; }
  const Vl53l0x& tof() const { return tof_; }
  const Mpu9250& imu() const { return imu_; }
  const RecoveringI2cBus& bus() const { return bus_; }
  bool zeroValid() const { return zeroValid_; }
  int32_t zeroOffset(uint8_t i) const { return offset_[i]; }
  uint32_t lastIterationUs() const { return lastIterUs_; }
  uint32_t worstIterationUs() const { return worstIterUs_; }
  uint32_t cycles() const { return cycles_; }  // completed sample sets
  void resetWorst() { worstIterUs_ = 0; }

 private:
  struct Slot {
    I2cXfer x[kEncoders * 2 + 2];
    uint8_t n;
    uint8_t enc[kEncoders];      // index of the encoder's select in x, 0xFF = not in it
    uint8_t encKind[kEncoders];  // As5600::planRead()'s kind
    uint8_t encReg[kEncoders];
    uint8_t encBuf[kEncoders][3];
    uint8_t imu;                 // index of the burst in x, 0xFF = not in it
    uint8_t imuBuf[14];
    uint8_t tof;                 // index of the ToF ranging step in x, 0xFF = not in it
    uint8_t tofW[2];
    uint8_t tofBuf[2];
    bool full;                   // x holds the usual layout: all encoders, then the IMU
  };
  enum Step : uint8_t { kStepEnc1, kStepEnc2, kStepEnc3, kStepImu, kStepTof };

  void handleCommand(uint32_t now);
  void finishSave(uint32_t now);
  void reinitSensors();
  void runStep(uint8_t step, uint32_t now);
  void pollSensorsAsync(uint32_t t0);
  void finishDone(uint32_t t0, uint32_t now);
  void startLists(uint32_t now);
  bool needsSlowStep(uint32_t now) const;
  bool slowStep(uint32_t now);
  bool planSlot(Slot& s, uint32_t now);
  bool finishSlot(Slot& s, uint32_t now);
  bool startList(Slot& s);
  void imuSample(uint32_t now);
  void accelAngles(int16_t ax, int16_t ay, int16_t az);
  uint32_t msAt(uint32_t us);
  void setDone(uint32_t now);
  void fillValues();
  void fillStatus();
  uint16_t health() const;
  void reportChanges(uint32_t ms, uint16_t health);
  bool reportOk(uint32_t ms, uint16_t health, uint16_t mask, diag::Source src, I2cStatus err,
                uint16_t errors);

  RecoveringI2cBus bus_;
  Esc& esc_;
  const Clock& clock_;
  diag::Channel* diag_;
  Config cfg_;
  Tca9548a mux_;
  As5600 enc1_, enc2_, enc3_;
  As5600* enc_[kEncoders];
  Vl53l0x tof_;
  Mpu9250 imu_;
  TiltFilter tilt_;
  ZeroStore zeros_;

  cc_input_slave_tx_t tx_;
  // health .. command_result of the TxPDO last handed to the ESC
  uint8_t sentStatus_[sizeof(cc_input_slave_tx_t) - CC_INPUT_SLAVE_TX_OFFSET_HEALTH];
  cc_input_slave_rx_t rx_;
  int32_t offset_[kEncoders];
  bool offsetSet_[kEncoders];
  bool zeroValid_ = false;

  // command handling
  bool seqSeen_ = false;
  uint8_t lastSeq_ = 0;
  uint8_t pendingSeq_ = 0;
  bool saving_ = false;

  // sample set
  uint32_t cycleStartUs_ = 0;
  uint32_t lastTofPollUs_ = 0;
  uint32_t lastPublishUs_ = 0;
  bool statusPending_ = true;  // health .. command_result differ from the last PDO
  bool setPending_ = false;    // a set completed since the last PDO
  uint8_t diagSkipped_ = 0;  // consecutive iterations without diag work
  uint8_t eventDefers_ = 0;  // consecutive diag calls with events held back
  uint32_t lastImuUs_ = 0;
  bool imuHaveTime_ = false;
  bool freshThisSet_ = false;
  bool valuesDue_ = false;  // a set completed since fillValues()
  bool tofFresh_ = false;
  float tofMm_ = 0.0f;
  RangeFilter range_;  // MA-32 build: the seed's average of the ranges
  float tiltDeg_ = 0.0f, rollDeg_ = 0.0f, pitchDeg_ = 0.0f, rateDps_ = 0.0f;
  float dpsPerLsb_ = 0.0f;
  // accelerometer samples summed for the next filter correction
  int32_t sumAx_ = 0, sumAy_ = 0, sumAz_ = 0;
  float accDt_ = 0.0f;
  uint8_t accN_ = 0;
  uint32_t samples_ = 0;
  uint32_t cycles_ = 0;
  uint16_t cycleUs_ = 0;

  // background sample sets, one running and up to two queued behind it
  I2cAsync* async_;
  static const uint8_t kSlots = 1 + I2cAsync::kMaxQueued;
  Slot slot_[kSlots];
  uint8_t head_ = 0;      // oldest slot in flight
  uint8_t inFlight_ = 0;  // lists started and not yet finished (0..kSlots)
  uint8_t listsSeen_ = 0; // async_->listsDone() at the last look
  uint8_t muxMask_[kEncoders];
  bool encSkipped_[kEncoders];  // planRead() gave nothing in the last plan
  bool tofListed_ = false;     // a ToF step is in a list in flight
  bool planStopped_ = false;
  bool hungPending_ = false;
  bool diagTurn_ = false;  // this iteration owes diag its turn: kept light
  uint8_t recheck_ = 0;  // bit per encoder, then the IMU: not reached by a hung list  // a list left the bus hung: clear it once none is in flight  // a sensor needs a synchronous step: no new list until it ran
  uint8_t slowNext_ = 0;  // round robin over the sensors that need a synchronous step

  uint32_t ms_ = 0, msUs_ = 0;  // msAt(): ms_ = msUs_ / 1000
  uint32_t lastIterUs_ = 0;
  uint32_t worstIterUs_ = 0;
  uint32_t busUsThisIter_ = 0;
  uint32_t listUsThisIter_ = 0;  // time inside async_->startList() this iteration
  uint16_t lastHealth_ = 0;
  // *_ok bits whose state the host knows: set by the sensor's first success (silent) or
  // its first failure (a Fail event); until then a sensor is still coming up.
  uint16_t okKnown_ = 0;
  bool healthKnown_ = false;
};

}  // namespace cc
