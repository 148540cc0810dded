// cranecat input slave: Arduino Mega 2560 + EasyCAT (LAN9252), AS5600 x3 behind a
// TCA9548A, VL53L0X, MPU9250. Thin glue only: construct the adapters, arm the watchdog,
// call InputApp::poll().
#include <Arduino.h>
#include <avr/wdt.h>

#include "arduino_glue.h"
#include "avr_twi_async.h"
#include "avr_twi_bus.h"
#include "cranecat_pdo.h"
#include "diag_channel.h"
#include "input_app.h"
#include "lan9252.h"
#include "tilt_filter.h"

namespace {

cc::ArduinoClock g_clock;
cc::ArduinoSpi g_spi(9);  // EasyCAT chip select
cc::UartSerialPort g_port;  // USART0 = USB serial (diag)
// Polled TWI master at 400 kHz (no Wire library). The 450 us timeout bounds every single
// wait (START, one address / data byte, STOP), not a whole transaction: 20x a 22.5 us
// byte and more than the whole 390 us IMU burst, so a slave may stretch each byte by up
// to ~400 us; a hung bus costs one 450 us wait plus the bus clear, inside the 2 ms loop.
cc::AvrTwiBus g_wire(SDA, SCL, 400000UL, 450UL);
// The sample sets as transfer lists from the TWI interrupt (same bus, same bound).
cc::AvrTwiAsync g_twiList(450UL);
cc::Lan9252 g_esc(g_spi, g_clock);
cc::EepromStore g_eeprom;

cc::diag::Identity g_id;
cc::diag::StaticChannel<1024>* g_diag = 0;
cc::InputApp* g_app = 0;

}  // namespace

void setup() {
  wdt_enable(WDTO_250MS);
  g_port.begin(115200);
  g_spi.begin();
  g_wire.begin();

  g_id.device = CC_DIAG_F("input_slave");
  g_id.board = CC_DIAG_F("mega2560");
  g_id.fw_version = CC_DIAG_F("0.1.0");
  g_id.git_describe = CC_DIAG_F(CC_GIT_DESCRIBE);
  g_id.build_flags = CC_DIAG_F("tilt:" CC_TILT_FILTER_NAME);
  g_id.vendor_id = CC_VENDOR_ID;
  g_id.product_code = CC_INPUT_SLAVE_PRODUCT_CODE;
  g_id.revision = CC_INPUT_SLAVE_REVISION;
  static cc::diag::StaticChannel<1024> diag(g_port, g_id);
  g_diag = &diag;
  // VAL line spread over loop iterations, 4 fields per iteration (tools/fwbench:
  // a whole line would cost one iteration ~2 ms on the Mega, ~0.75 ms on the Uno).
  g_diag->setValFieldsPerCall(4);
  cc::InputApp::Config cfg = cc::InputApp::defaultConfig();
  static cc::InputApp app(g_wire, g_twiList, g_esc, g_eeprom, g_clock, g_diag, cfg);
  g_app = &app;

  g_diag->begin(millis());
  if (cc::resetCause() & _BV(WDRF))
    g_diag->event(millis(), cc::diag::Source::Watchdog, cc::diag::State::Fail);
  g_app->begin();  // never waits for a sensor: a missing one is flagged and retried
}

void loop() {
  g_app->poll();
  wdt_reset();
}
