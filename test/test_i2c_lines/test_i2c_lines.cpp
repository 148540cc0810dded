// i2c_lines::recover (the bus clear of AvrTwiBus on both boards) on the host, against a
// line model of the pins: clocks until the slave releases SDA, waits (bounded) for SCL to
// rise while a slave stretches the clock, gives up at once when SCL stays low, ends with
// a STOP. Only the pin primitives are faked here.
#include <gtest/gtest.h>

#ifndef ARDUINO
#define ARDUINO 10808
#endif
#include "../../firmware/lib/i2c_twowire/i2c_lines.cpp"

namespace fake {
Lines lines;
}

// ---- pin model (what i2c_lines_avr.cpp does with the port registers) ---------------------
namespace {
// SCL went from low to high: the slave counts the clock (and may let SDA go).
void settle() {
  fake::Lines& l = fake::lines;
  if (!l.sclWasHigh && l.scl()) {
    ++l.sclRisingEdges;
    if (l.slaveHoldsSda && l.releaseAfter && l.sclRisingEdges >= l.releaseAfter) {
      l.slaveHoldsSda = false;
    }
  }
  l.sclWasHigh = l.scl();
}
}  // namespace

namespace cc {
namespace i2c_lines {
void drive(uint8_t pin, bool low) {
  fake::Lines& l = fake::lines;
  const bool sdaBefore = l.sda();
  if (pin == SCL) {
    if (l.sclDrivenLow && !low && l.stretchUs) l.stretchLeftUs = l.stretchUs;  // slave stretches
    l.sclDrivenLow = low;
  }
  if (pin == SDA) l.sdaDrivenLow = low;
  settle();
  // A STOP is the master releasing SDA while SCL is high.
  if (pin == SDA && !sdaBefore && l.sda() && l.scl()) ++l.stops;
}
bool high(uint8_t pin) { return pin == SDA ? fake::lines.sda() : fake::lines.scl(); }
}  // namespace i2c_lines
}  // namespace cc
void delayMicroseconds(unsigned int us) {
  fake::Lines& l = fake::lines;
  l.delayUs += us;
  l.stretchLeftUs = l.stretchLeftUs > us ? l.stretchLeftUs - us : 0;
  settle();
}

namespace {

bool clear() { return cc::i2c_lines::recover(SDA, SCL); }

TEST(I2cLines, ClearOnIdleBusJustStops) {
  fake::lines = fake::Lines();
  EXPECT_TRUE(clear());
  EXPECT_EQ(0u, fake::lines.sclRisingEdges);
  EXPECT_EQ(1u, fake::lines.stops);
}

TEST(I2cLines, ClocksUntilSlaveReleasesSda) {
  fake::lines = fake::Lines();
  fake::lines.slaveHoldsSda = true;
  fake::lines.releaseAfter = 4;
  EXPECT_TRUE(clear());
  EXPECT_EQ(4u, fake::lines.sclRisingEdges);  // stopped as soon as SDA went high
  EXPECT_EQ(1u, fake::lines.stops);
  EXPECT_TRUE(fake::lines.sda());
  EXPECT_LE(fake::lines.delayUs, 200u);  // bounded bit-bang
}

TEST(I2cLines, GivesUpAfterNineClocks) {
  fake::lines = fake::Lines();
  fake::lines.slaveHoldsSda = true;
  fake::lines.releaseAfter = 0;  // permanent
  EXPECT_FALSE(clear());
  EXPECT_EQ(9u, fake::lines.sclRisingEdges);
}

// A slave that stretches every clock by 30 us: each clock counts only once SCL is really
// high, so the slave sees its 4 clocks and lets SDA go.
TEST(I2cLines, WaitsForClockStretching) {
  fake::lines = fake::Lines();
  fake::lines.slaveHoldsSda = true;
  fake::lines.releaseAfter = 4;
  fake::lines.stretchUs = 30;
  EXPECT_TRUE(clear());
  EXPECT_EQ(4u, fake::lines.sclRisingEdges);
  EXPECT_EQ(1u, fake::lines.stops);
  EXPECT_GE(fake::lines.delayUs, 4u * 30u);  // it did wait for each stretched clock
  EXPECT_LE(fake::lines.delayUs, 4u * (30u + 20u) + 20u);
}

// Stretching longer than the bound is a stuck SCL: give up, bounded.
TEST(I2cLines, StretchBeyondTheBoundIsStuck) {
  fake::lines = fake::Lines();
  fake::lines.slaveHoldsSda = true;
  fake::lines.releaseAfter = 2;
  fake::lines.stretchUs = 5000;
  EXPECT_FALSE(clear());
  EXPECT_LE(fake::lines.delayUs, 300u);
}

// SCL held low for good (a slave or a short): no clock can be generated, give up after
// one bounded wait, not nine.
TEST(I2cLines, SclStuckLowGivesUpWithinTheBound) {
  fake::lines = fake::Lines();
  fake::lines.slaveHoldsScl = true;
  fake::lines.slaveHoldsSda = true;
  EXPECT_FALSE(clear());
  EXPECT_EQ(0u, fake::lines.sclRisingEdges);
  EXPECT_LE(fake::lines.delayUs, 150u);
}

}  // namespace
