// Output slave application (Arduino Uno + EasyCAT + PCA9685 valve servos).
//
// Plain C++ on interfaces (Esc, Pca9685 over any I2cBus, Clock, optional diag channel),
// so the same code runs on the Uno and in the native tests. poll() is one cooperative,
// bounded loop iteration:
//   1. process-data exchange with the ESC (publishes the previous status, reads commands),
//   2. comm supervision: all channels neutral while the ESC is not in OP, the SM watchdog
//      has expired, or the master heartbeat has not changed for heartbeatTimeoutUs,
//   3. per-channel clamp to the YAML limits from cranecat_pdo.h (0 = neutral),
//   4. PCA9685 upkeep (init / reset detection / retry) and a burst write of the six
//      counts when they changed, after a re-init, or every refreshUs,
//   5. status word and counters every iteration; diagnostics (at most one EVT line, ESC
//      line, VAL chunk) only in an iteration that is still short.
#pragma once
#include <stdint.h>

#include "clock.h"
#include "cranecat_pdo.h"
#include "esc.h"
#include "pca9685.h"

namespace cc {
namespace diag {
class Channel;
}

class OutputApp {
 public:
  static const uint8_t kServos = CC_OUTPUT_SLAVE_RX_SERVO_COUNT;
  static const uint8_t kFirstPcaChannel = 1;  // servo i -> PCA9685 channel i (1..6), as wired

  struct Config {
    uint32_t heartbeatTimeoutUs;  // heartbeat unchanged this long -> neutral (see below)
    uint32_t refreshUs;           // rewrite the channels this often even if unchanged
  };
  static Config defaultConfig() {
    Config c;
    // Spec: the servo pulses are neutral within 100 ms of the master's last heartbeat
    // change. The PCA9685 applies new LEDn values only at its next PWM period (up to
    // 21.6 ms at 50 Hz: prescale 131 on the 25 MHz nominal oscillator), and detection
    // plus the write take up to one loop iteration (~2 ms): 70 + 2 + 21.6 < 100 ms.
    c.heartbeatTimeoutUs = 70000;
    c.refreshUs = 100000;
    return c;
  }

  OutputApp(Esc& esc, Pca9685& pca, const Clock& clock, diag::Channel* diag = 0,
            const Config& config = defaultConfig());

  void begin();
  void poll();

  // Clamp one commanded count for channel ch (0..5): 0 -> neutral, else into [min, max].
  // *clamped is set when the command was outside [min, max] (0 is not "outside").
  static uint16_t clampCount(uint8_t ch, uint16_t cmd, bool* clamped);
  static uint16_t neutral(uint8_t ch);

  const cc_output_slave_tx_t& tx() const { return tx_; }
  const cc_output_slave_rx_t& rx() const { return rx_; }
  const uint16_t* applied() const { return target_; }  // counts last sent to the PCA9685
  bool forcedNeutral() const { return (tx_.status & CC_OUTPUT_SLAVE_TX_STATUS_FORCED_NEUTRAL_MASK) != 0; }
  bool pcaInSync() const { return pcaInSync_; }  // PCA holds exactly applied()
  uint32_t lastIterationUs() const { return lastIterUs_; }
  uint32_t worstIterationUs() const { return worstIterUs_; }
  uint32_t iterations() const { return iterations_; }

 private:
  uint16_t supervise(uint32_t now);
  void drivePca(uint32_t now, bool changed);
  void fillTx(uint16_t status);
  void reportDiag(uint32_t now, uint16_t status);

  Esc& esc_;
  Pca9685& pca_;
  const Clock& clock_;
  diag::Channel* diag_;
  Config cfg_;

  cc_output_slave_rx_t rx_;
  cc_output_slave_tx_t tx_;
  uint16_t target_[kServos];

  uint32_t lastHbChangeUs_ = 0;
  uint32_t lastWriteUs_ = 0;
  uint32_t lastIterUs_ = 0;
  uint32_t worstIterUs_ = 0;
  uint32_t iterations_ = 0;
  uint16_t lastHb_ = 0;
  uint16_t pcaGeneration_ = 0;
  uint16_t lastStatus_ = 0;
  bool hbSeen_ = false;     // a valid frame arrived since the last comm loss
  bool hbAlive_ = false;    // the heartbeat changed within the timeout
  bool pcaInSync_ = false;
  bool statusKnown_ = false;
  bool pcaReported_ = false;  // the PCA9685 state the host was last told: true = Fail
  // Boot burst: ID + ESC + EVT + VAL (~500 B) overflowed the Uno's 320-byte diag queue
  // plus the 64-byte UART buffer, so the first VAL line was always dropped (dropped=1
  // from boot). VAL lines start kValHoldOffMs after boot (one default VAL period), when
  // the boot lines (11.5 B/ms at 115200 baud) have left.
  static const uint32_t kValHoldOffMs = 100;
  bool valStarted_ = false;
  // Diag work (EVT / ESC / VAL chunk, up to ~0.5 ms on the Uno) runs in an iteration that
  // has used less than kDiagStartUs so far, or after kMaxDiagSkips skips in a row; events
  // wait while a VAL line is in progress, at most kMaxEventDefers diag calls.
  static const uint32_t kDiagStartUs = 700;
  static const uint8_t kMaxDiagSkips = 3;
  static const uint8_t kMaxEventDefers = 16;
  uint8_t diagSkipped_ = 0;
  uint8_t eventDefers_ = 0;
};

}  // namespace cc
