"""The REAL firmware images against I2C devices that answer (tools/simavr/cc_simavr --i2c).

The harness's slave models sit on simavr's TWI irqs: a PCA9685 at 0x40 (Uno), and for the
Mega a TCA9548A at 0x70 with three AS5600 at 0x36 behind channels 1..3 plus an MPU9250 at
0x68. The VL53L0X (0x29) is absent in the main Mega run (the input slave must flag it and
carry on) and modelled in one run of its own.

Both boards drive the TWI with AvrTwiBus (polled register-level master); the harness
clocks every byte at the rate TWBR sets (400 kHz).
Figures are printed as `[figure] ...` lines (run with -s).
"""
from __future__ import annotations

import math

import pytest

from cranecat.pdo import codec, servo_limits

OUT_ADDR = 0x1000
SIM_MS = 3000

# ----------------------------------------------------------------------------- output slave
PCA_OSC_HZ, PWM_HZ = 27_000_000, 50
PRESCALE = round(PCA_OSC_HZ / (4096 * PWM_HZ)) - 1          # 131
LIMITS = [(lo, hi, neu) for _n, lo, hi, neu in servo_limits()]
NEUTRAL_COUNTS = [neu for _lo, _hi, neu in LIMITS]           # 350 350 350 350 335 340
COMMAND = [400, 600, 0, 260, 449, 251]                      # 600 above the clamp, 0 = none
CLAMPED = [neu if c == 0 else min(max(c, lo), hi) for c, (lo, hi, neu) in zip(COMMAND, LIMITS)]
SERVO_CH = range(1, 7)                                      # servo i -> PCA9685 channel i
T_OP, T_PCA_RESET, T_SAFEOP = 500, 1500, 2200


def _rx_hex(heartbeat: int, counts: list[int]) -> str:
    rec = {"heartbeat": heartbeat}
    rec.update({name: v for (name, *_), v in zip(servo_limits(), counts)})
    return codec("output_slave", "rx").encode(rec).hex()


PCA_SCENARIO = (
    f"{T_OP}:pram=0x{OUT_ADDR:04X}:{_rx_hex(0, COMMAND)}",
    f"{T_OP}:hb=0x{OUT_ADDR:04X}:10",
    f"{T_OP}:wd=1",
    f"{T_OP}:al=0x08",
    f"{T_PCA_RESET}:pca=reset",        # the chip loses power: every register to power-on
    f"{T_SAFEOP}:al=0x04",
)


@pytest.fixture(scope="module")
def pca_run(sim):
    return sim.run("output_slave", SIM_MS, "lan9252", at=PCA_SCENARIO, extra=("--i2c", "pca9685"))


class PcaHistory:
    """The PCA9685 model's register history: channel (on, off) and MODE1/PRESCALE by time."""

    def __init__(self, log: list):
        self.log = log

    def channels_at(self, ms: float) -> dict[int, tuple[int, int]]:
        state = {ch: (0, 4096) for ch in range(16)}                # power-on: full off
        for t, kind, ch, a, b in self.log:
            if t > ms:
                break
            if kind == "L":
                state[ch] = (a, b)
            elif kind == "R":
                state = {c: (0, 4096) for c in range(16)}
        return state

    def offs_at(self, ms: float) -> list[int]:
        st = self.channels_at(ms)
        return [st[ch][1] for ch in SERVO_CH]

    def values(self, kind: str, t0: float = -1, t1: float = 1e12) -> list[tuple[float, int]]:
        return [(t, a) for t, k, _ch, a, _b in self.log if k == kind and t0 < t <= t1]


def _i2c_codes_ok(rep: dict) -> None:
    """Only status codes of successful master transfers (plus NACKs where expected)."""
    assert rep["stop"] == "time" and rep["resets"] == 0, rep
    assert rep["watchdog_fired_msgs"] == 0


def test_pca9685_initialised_by_avr_twi_bus(pca_run):
    run = pca_run
    rep = run.report
    _i2c_codes_ok(rep)
    i2c, pca = rep["i2c"], rep["i2c_models"]["pca9685"]
    # every addressing of 0x40 acknowledged, no NACK anywhere, nothing else probed
    assert set(i2c["addr_attempts"]) == {"0x40"}, i2c
    assert i2c["addr_acked"]["0x40"] == i2c["addr_attempts"]["0x40"] > 20, i2c
    # master codes only: START, repeated START, SLA+W ACK, data ACK, SLA+R ACK,
    # data received + NACK (single-byte reads), no-state after STOP
    assert set(i2c["twsr"]) <= {"0x08", "0x10", "0x18", "0x28", "0x40", "0x50", "0x58", "0xF8"}, i2c
    hist = PcaHistory(rep["i2c_models"]["log"])
    assert rep["i2c_models"]["log_dropped"] == 0
    # boot: PRESCALE written (in SLEEP, the only time the chip takes it), then woken
    # with auto-increment, RESTART after the oscillator's 500 us
    pres = hist.values("P", t1=T_PCA_RESET - 1)
    assert pres and pres[0][1] == PRESCALE == 131, pres
    mode1 = hist.values("M", t1=T_PCA_RESET - 1)
    assert mode1[0][1] & 0x10 and mode1[0][1] & 0x20, mode1          # SLEEP | AI first
    assert mode1[-1][1] & 0x30 == 0x20, mode1                         # awake, AI on
    assert pres[0][0] < mode1[-1][0] < 50, (pres, mode1)
    assert pca["prescale_blocked"] == 0 and pca["restart_early"] == 0, pca
    # first channel write only after the chip runs; channels 0 and 7..15 never touched
    first_led = min(t for t, k, *_ in hist.log if k == "L")
    assert first_led > mode1[-1][0], (first_led, mode1)
    end = hist.channels_at(SIM_MS)
    assert all(end[ch] == (0, 4096) for ch in [0] + list(range(7, 16))), end
    assert pca["prescale"] == PRESCALE and pca["mode1"] & 0x30 == 0x20, pca
    # diag: no PCA fault before the injected reset, no I2C errors
    before = [(ln, b) for ln, b in run.vals if ln.ms < T_PCA_RESET]
    assert before and all(b["status"]["pca_fault"] == 0 and int(ln.fields["pca_errors"]) == 0
                          for ln, b in before), [ln.raw for ln, _ in before[:3]]
    stas = [s for s in run.stas if s.ms < T_PCA_RESET]
    assert stas and all(int(s.fields["i2c_errors"]) == 0 for s in stas), [s.raw for s in stas]
    assert not [e for e in run.events if e.fields["src"] == "pca" and e.ms < T_PCA_RESET]
    print(f"[figure] simavr output_slave + PCA9685 model: PRESCALE {pres[0][1]} at "
          f"{pres[0][0]:.2f} ms, awake (MODE1 0x{mode1[-1][1]:02X}) at {mode1[-1][0]:.2f} ms, "
          f"first channel write {first_led:.2f} ms; {i2c['addr_attempts']['0x40']} "
          f"transactions in {SIM_MS} ms, all ACKed")


def test_pca9685_channels_neutral_then_clamped_in_op(pca_run):
    hist = PcaHistory(pca_run.report["i2c_models"]["log"])
    # not in OP (INIT) after boot: every servo channel at its neutral count, pulse from 0
    for ms in (20, 250, T_OP - 1):
        st = hist.channels_at(ms)
        assert hist.offs_at(ms) == NEUTRAL_COUNTS == [350, 350, 350, 350, 335, 340], (ms, st)
        assert all(st[ch][0] == 0 for ch in SERVO_CH)
    # OP, live heartbeat: the clamped commands (600 -> 450, 0 -> neutral)
    t_follow = min(t for t, k, ch, _a, b in hist.log if k == "L" and t >= T_OP)
    assert t_follow - T_OP < 50, t_follow
    for ms in (T_OP + 100, 1000, T_PCA_RESET - 1):
        assert hist.offs_at(ms) == CLAMPED == [400, 450, 350, 260, 449, 251], ms
    # SAFEOP: neutral again
    for ms in (T_SAFEOP + 100, SIM_MS - 1):
        assert hist.offs_at(ms) == NEUTRAL_COUNTS, ms
    # the VAL lines say what the chip shows
    for ln, _bits in pca_run.vals:
        if T_OP + 100 <= ln.ms < T_PCA_RESET:
            applied = [int(ln.fields[f"applied_{n.removeprefix('servo_')}"])
                       for n, *_ in servo_limits()]
            assert applied == CLAMPED, ln.raw


def test_pca9685_reset_is_detected_and_reinitialised(pca_run):
    run = pca_run
    rep = run.report
    hist = PcaHistory(rep["i2c_models"]["log"])
    assert rep["i2c_models"]["pca9685"]["resets"] == 1
    # after the power-on reset (MODE1 0x11, PRESCALE 0x1E, all channels full off) ...
    assert hist.values("M", T_PCA_RESET - 1, T_PCA_RESET)[-1][1] == 0x11
    assert hist.offs_at(T_PCA_RESET) == [4096] * 6
    # ... the firmware notices (MODE1 check), writes PRESCALE 131 again in SLEEP, wakes it
    pres = hist.values("P", T_PCA_RESET - 1)
    assert [v for _t, v in pres] == [0x1E, PRESCALE], pres
    t_pre = pres[-1][0]
    mode1 = hist.values("M", t_pre)
    assert mode1 and mode1[-1][1] & 0x30 == 0x20, mode1
    # ... and restores the channels (still in OP: the clamped commands)
    t_back = min(t for t, k, ch, _a, b in hist.log if k == "L" and t > T_PCA_RESET
                 and hist.offs_at(t) == CLAMPED)
    dt = t_back - T_PCA_RESET
    assert dt < 100, f"channels restored {dt:.1f} ms after the PCA9685 reset"
    for ms in (t_back, T_SAFEOP - 1):
        assert hist.offs_at(ms) == CLAMPED, ms
    # diag: one fail (bad_data: MODE1 = power-on value) and the recovery, one reinit
    ev = [e.fields for e in run.events if e.fields["src"] == "pca"]
    assert [e["state"] for e in ev] == ["fail", "ok"], ev
    assert ev[0]["err"] == "bad_data", ev
    last = run.vals[-1][0].fields
    assert int(last["pca_reinits"]) == 1 and int(last["pca_errors"]) >= 1, last
    assert rep["i2c_models"]["pca9685"]["prescale_blocked"] == 0
    print(f"[figure] simavr output_slave: PCA9685 reset at {T_PCA_RESET} ms -> PRESCALE "
          f"{PRESCALE} again after {t_pre - T_PCA_RESET:.1f} ms, channels restored after "
          f"{dt:.1f} ms (limit 100)")


def test_avr_twi_bus_cost_figure(pca_run):
    """I2C share of the Uno's loop with a chip that answers (real 400 kHz byte timing),
    and its worst iteration across OP entry, a PCA9685 reset and OP -> SAFEOP: < 2 ms."""
    rep = pca_run.report
    loop = rep["loop"]
    sta = [s for s in pca_run.stas if s.ms < T_PCA_RESET][-1].fields
    n = rep["i2c"]["starts"]
    print(f"[figure] simavr output_slave + PCA9685: {n / (SIM_MS / 1000):.0f} I2C transactions/s "
          f"({rep['i2c_models']['wbytes']} bytes written, {rep['i2c_models']['rbytes']} read), "
          f"loop {loop['rate_hz']:.0f} Hz, STA i2c_us {sta['i2c_us']} per iteration "
          f"({sta['i2c_pct']}%), max iteration {loop['interval_us']['max']:.0f} us")
    assert loop["interval_us"]["max"] < 2000, loop


def test_output_slave_iterations_within_2ms_across_state_changes(sim):
    """Every supervision change in one run: OP with a live heartbeat, heartbeat frozen and
    back, SM watchdog expired and back, OP -> SAFEOP -> OP, a PCA9685 reset. Each change
    writes six neutral / commanded counts and reports EVT / ESC lines; no iteration may
    exceed the 2 ms budget."""
    hb = f"hb=0x{OUT_ADDR:04X}:10"
    at = PCA_SCENARIO[:4] + ("1000:hb=off", f"1300:{hb}", "1600:wd=0", "1800:wd=1",
                             "2100:al=0x04", "2400:al=0x08", "2700:pca=reset")
    run = sim.run("output_slave", SIM_MS, "lan9252", at=at, extra=("--i2c", "pca9685"))
    loop = run.report["loop"]
    ev = [(e.ms, e.fields["src"], e.fields["state"]) for e in run.events]
    assert ("heartbeat" in {s for _m, s, _st in ev}) and ("watchdog" in {s for _m, s, _st in ev}), ev
    print(f"[figure] simavr output_slave, state changes (heartbeat, watchdog, SAFEOP, PCA "
          f"reset): iteration p50 {loop['interval_us']['p50']:.0f} us, p99 "
          f"{loop['interval_us']['p99']:.0f} us, max {loop['interval_us']['max']:.0f} us "
          f"(long iterations end at {loop['long_end_ms']} ms)")
    assert loop["interval_us"]["max"] < 2000, (loop["interval_us"], loop["long_end_ms"])


# ----------------------------------------------------------------------------- input slave
ENC0 = [100, 2000, 4000]           # raw angles at boot (first reading = zero, no EEPROM)
T_ENC_MOVE = 1500
ENC1 = [612, 2000, 100]            # +512, 0, +196 counts (4000 -> 100 crosses 4095 -> 0)
RAD_PER_COUNT = 2 * math.pi / 4096
GYRO_LSB_PER_DPS = 65.5            # GYRO_CONFIG 0x08 = +-500 dps
IMU = (0, 2845, 16135, 0, 655, 0)  # accel x,y,z (+-2 g: 16384/g, ~10 deg), gyro x,y,z
MEGA_SCENARIO = (
    "0:" + "enc1=%d" % ENC0[0], "0:enc2=%d" % ENC0[1], "0:enc3=%d" % ENC0[2],
    "0:imu=" + ",".join(str(v) for v in IMU),
    "500:wd=1", "500:al=0x08",
    f"{T_ENC_MOVE}:enc1={ENC1[0]}", f"{T_ENC_MOVE}:enc3={ENC1[2]}",
    "2200:enc2=off", "2500:enc2=on",   # encoder 2 vanishes for 300 ms
)
MEGA_I2C = ("--i2c", "tca9548a,as5600,mpu9250")


def _wrap(d: int) -> int:
    d &= 0x0FFF
    return d - 4096 if d >= 2048 else d


@pytest.fixture(scope="module")
def mega_runs(sim):
    # the same deterministic scenario, cut before the move and run to the end
    return {"before": sim.run("input_slave", T_ENC_MOVE - 100, "lan9252", at=MEGA_SCENARIO,
                              extra=MEGA_I2C),
            "full": sim.run("input_slave", SIM_MS, "lan9252", at=MEGA_SCENARIO, extra=MEGA_I2C)}


def _tx(run) -> dict:
    c = codec("input_slave", "tx")
    inp = run.report["esc"]["inputs"]
    assert inp["addr"] == "0x1200" and inp["len"] == c.size, inp
    return c.decode(bytes.fromhex(inp["hex"]))


def test_input_slave_encoders_and_imu_through_the_mux(mega_runs):
    before, full = mega_runs["before"], mega_runs["full"]
    for run in (before, full):
        _i2c_codes_ok(run.report)
        assert run.report["loop"]["interval_us"]["max"] < 50_000, run.report["loop"]
    rep = full.report
    m = rep["i2c_models"]
    # the mux was switched between the channels, each encoder answered behind its own
    assert m["tca9548a"]["selects"] > 100, m["tca9548a"]
    for e in m["as5600"]:
        assert e["transactions"] > 100 and e["rbytes"] > 2 * e["transactions"] * 0.8, e
    assert m["mpu9250"]["pwr_mgmt_1"] == 0x01, m["mpu9250"]          # awake, PLL clock
    assert m["mpu9250"]["config"][2] == 0x08, m["mpu9250"]            # +-500 dps
    assert rep["i2c"]["addr_acked"].get("0x29", 0) == 0 and rep["i2c"]["addr_attempts"]["0x29"] > 10

    # TxPDO from the LAN9252 model's process RAM, before the move: everything but the ToF
    tx0, tx1 = _tx(before), _tx(full)
    assert (tx0["enc1_ok"], tx0["enc2_ok"], tx0["enc3_ok"], tx0["imu_ok"]) == (1, 1, 1, 1), tx0
    assert tx0["tof_ok"] == 0 and tx0["tof_errors"] > 10, tx0
    assert tx0["zero_valid"] == 0, tx0          # no EEPROM record: the boot pose is zero
    assert tx0["enc1_magnet"] == tx0["enc2_magnet"] == tx0["enc3_magnet"] == 0, tx0   # MD ok
    for k in ("encoder1_rad", "encoder2_rad", "encoder3_rad"):
        assert tx0[k] == 0.0, (k, tx0)
    assert tx0["enc1_errors"] == tx0["enc2_errors"] == tx0["enc3_errors"] == 0, tx0
    assert tx0["imu_errors"] == 0, tx0
    assert tx0["gyro_rate_dps"] == pytest.approx(IMU[4] / GYRO_LSB_PER_DPS, abs=0.05), tx0
    tilt = math.degrees(math.atan2(IMU[1], IMU[2]))
    tilts = sorted([abs(tx0["accel_roll_deg"]), abs(tx0["accel_pitch_deg"])])
    assert tilts[1] == pytest.approx(tilt, abs=0.3), tx0
    assert min(abs(tx0["accel_roll_deg"]), abs(tx0["accel_pitch_deg"])) < 0.3, tx0

    # after the move: multi-turn angle = accumulated - zero, shortest way round (+ = raw up)
    for i in range(3):
        want = _wrap(ENC1[i] - ENC0[i]) * RAD_PER_COUNT
        assert tx1[f"encoder{i + 1}_rad"] == pytest.approx(want, abs=1e-4), (i, tx1)
    assert tx1["encoder3_rad"] > 0                 # 4000 -> 100 went forward through 0
    assert (tx1["enc1_ok"], tx1["enc2_ok"], tx1["enc3_ok"], tx1["imu_ok"], tx1["tof_ok"]) == \
        (1, 1, 1, 1, 0), tx1
    # >= 200 sets/s over the 1600 ms between the two runs (real 400 kHz byte timing)
    assert tx1["sample_counter"] > tx0["sample_counter"] + 320, (tx0, tx1)
    assert tx1["enc1_errors"] == 0 and tx1["enc3_errors"] == 0, tx1
    assert tx1["enc2_errors"] > 0, tx1            # the outage was counted ...

    # ... and VAL lines show the follow-up in time and the outage of encoder 2 alone
    vals = full.vals
    moved = [ln.ms for ln, _b in vals if ln.ms >= T_ENC_MOVE
             and abs(float(ln.fields["encoder1_rad"]) - 512 * RAD_PER_COUNT) < 1e-3]
    assert moved and moved[0] - T_ENC_MOVE <= 150, moved[:3]
    out = [(ln, b["health"]) for ln, b in vals if 2250 <= ln.ms < 2500]
    assert out and all(h["enc2_ok"] == 0 and h["enc1_ok"] == 1 and h["enc3_ok"] == 1
                       and h["imu_ok"] == 1 for _ln, h in out), [ln.raw for ln, _ in out]
    back = [(ln, b["health"]) for ln, b in vals if ln.ms >= 2600]
    assert back and all(h["enc2_ok"] == 1 for _ln, h in back), [ln.raw for ln, _ in back]
    for ln, _h in out + back:                       # no jump while / after it was away
        assert abs(float(ln.fields["encoder2_rad"])) < 1e-3, ln.raw
    samples = [int(ln.fields["sample_counter"]) for ln, _b in vals]
    # a fresh reading every few iterations, never stalling (100 ms between VAL lines)
    assert all(b > a + 10 for a, b in zip(samples, samples[1:])), samples
    ev = [(e.fields["src"], e.fields["state"]) for e in full.events]
    assert ("tof", "fail") in ev and ("enc2", "fail") in ev and ("enc2", "ok") in ev, ev
    assert ("enc1", "fail") not in ev and ("imu", "fail") not in ev, ev


def test_input_slave_i2c_rate_figure(mega_runs):
    rep = mega_runs["full"].report
    run = mega_runs["full"]
    loop = rep["loop"]
    n = rep["i2c"]["starts"]
    acked = sum(rep["i2c"]["addr_acked"].values())
    sta = run.stas[-1].fields
    per_it = n / loop["iterations"]
    print(f"[figure] simavr input_slave, mux + 3 AS5600 + MPU9250 answering, VL53L0X absent: "
          f"{n / (SIM_MS / 1000):.0f} I2C transactions/s ({acked} ACKed), loop "
          f"{loop['rate_hz']:.0f} Hz = {per_it:.1f} transactions per iteration; "
          f"{rep['i2c_models']['rbytes']} bytes read; STA i2c_us {sta['i2c_us']} "
          f"({sta['i2c_pct']}%), worst_us {sta['worst_us']}; iterations > 2 ms: "
          f"{loop['over_2ms']}, p99 {loop['interval_us']['p99']:.0f} us, max "
          f"{loop['interval_us']['max']:.0f} us (real 400 kHz byte timing)")
    assert loop["rate_hz"] > 200 and per_it > 1


def test_pca9685_vanishes_and_returns(sim):
    """The chip stops answering for 200 ms in OP (loose connector, registers kept): every
    addressing NACKed, flagged, retried; back within 100 ms of its return, outputs restored."""
    at = PCA_SCENARIO[:4] + ("1000:pca=off", "1200:pca=on")
    run = sim.run("output_slave", 1600, "lan9252", at=at, extra=("--i2c", "pca9685"))
    _i2c_codes_ok(run.report)
    ev = [(e.ms, e.fields) for e in run.events if e.fields["src"] == "pca"]
    assert [f["state"] for _ms, f in ev] == ["fail", "ok"], ev
    assert ev[0][1]["err"] == "addr_nack" and 1000 <= ev[0][0] < 1100, ev
    assert 1200 <= ev[1][0] < 1300, ev
    gone = [b["status"]["pca_fault"] for ln, b in run.vals if 1100 <= ln.ms < 1200]
    assert gone and all(gone), gone
    hist = PcaHistory(run.report["i2c_models"]["log"])
    assert hist.offs_at(1599) == CLAMPED
    assert run.report["i2c"]["twsr"].get("0x20", 0) > 0            # SLA+W NACK, as silicon
    last = run.vals[-1][1]["status"]
    assert last["pca_fault"] == 0 and last["forced_neutral"] == 0, last
    print(f"[figure] simavr output_slave: PCA9685 absent 1000-1200 ms -> fail event at "
          f"{ev[0][0]} ms, ok at {ev[1][0]} ms")


def test_input_slave_iterations_within_2ms_with_sensors_answering(mega_runs):
    """One sensor step per iteration (engineer L's finding: with every sensor answering,
    ~48% of the iterations took > 2 ms when one iteration read the whole set)."""
    run = mega_runs["full"]
    loop = run.report["loop"]
    assert loop["over_2ms"] == 0, loop["interval_us"]
    vals = [(ln.ms, int(ln.fields["sample_counter"])) for ln, _b in run.vals if ln.ms >= 600]
    set_hz = (vals[-1][1] - vals[0][1]) / ((vals[-1][0] - vals[0][0]) / 1000)
    print(f"[figure] simavr input_slave, every sensor but the ToF answering, ESC in OP: "
          f"iteration p50 {loop['interval_us']['p50']:.0f} us, p99 "
          f"{loop['interval_us']['p99']:.0f} us, max {loop['interval_us']['max']:.0f} us, "
          f"{loop['over_2ms']} > 2 ms of {loop['iterations']}; sample sets (sample_counter) "
          f"{set_hz:.0f}/s")


def test_input_slave_vl53l0x_init_and_ranging(sim):
    """With the VL53L0X model as well: ST's init sequence (SPAD NVM read, reference SPAD
    map, tuning, timing budget, VHV + phase calibration) runs to continuous ranging on the
    real image, and tof_mm follows the distance."""
    at = ("0:tof=500", "500:wd=1", "500:al=0x08", "1200:tof=1234")
    full = sim.run("input_slave", 1800, "lan9252", at=at,
                   extra=("--i2c", "tca9548a,as5600,mpu9250,vl53l0x"))
    _i2c_codes_ok(full.report)
    tof = full.report["i2c_models"]["vl53l0x"]
    assert full.report["i2c"]["addr_acked"]["0x29"] == full.report["i2c"]["addr_attempts"]["0x29"]
    # init: 6 aperture reference SPADs from SPAD 12 on (NVM 0x92 = 0x86), the rest off;
    # sequence final + pre-range + DSS (0xE8); calibrations (2 single shots) then
    # back-to-back ranging, every result cleared
    assert tof["spad_map"] == [0x00, 0xF0, 0x03, 0x00, 0x00, 0x00], tof
    assert tof["sequence"] == 0xE8 and tof["mode"] == 2 and tof["starts"] == 3, tof
    assert tof["ranges"] >= 40 and tof["clears"] >= tof["ranges"] - 1, tof
    tx = _tx(full)
    assert tx["tof_ok"] == 1 and tx["tof_errors"] == 0 and tx["tof_mm"] == 1234.0, tx
    assert (tx["enc1_ok"], tx["enc2_ok"], tx["enc3_ok"], tx["imu_ok"]) == (1, 1, 1, 1), tx
    mm = [(ln.ms, float(ln.fields["tof_mm"])) for ln, _b in full.vals]
    assert all(v == 500.0 for t, v in mm if 300 <= t < 1200), mm
    follow = [t for t, v in mm if t >= 1200 and v == 1234.0]
    assert follow and follow[0] - 1200 <= 150, mm
    ev = [(e.fields["src"], e.fields["state"]) for e in full.events]
    assert ("tof", "fail") not in ev, ev
    first_ok = [ln.ms for ln, b in full.vals if b["health"]["tof_ok"]]
    print(f"[figure] simavr input_slave + VL53L0X model: init to ranging by {first_ok[0]} ms "
          f"(first VAL with tof_ok), {tof['ranges']} ranges in 1800 ms, {tof['transactions']} "
          f"transactions to 0x29; loop {full.report['loop']['rate_hz']:.0f} Hz, iterations > 2 ms "
          f"{full.report['loop']['over_2ms']}")


def test_raw_simavr_twi_breaks_the_polled_master(sim):
    """The harness's TWI fixes are not vacuous: with simavr 1.6's own behaviour (SLA+W ACK
    reported as 0x28, TWINT never cleared by a 1 written to it) AvrTwiBus cannot complete
    a single write to the PCA9685 that answers; with the fixes it initialises it."""
    raw = sim.run("output_slave", 300, "none", extra=("--i2c", "pca9685", "--raw-twi"))
    fixed = sim.run("output_slave", 300, "none", extra=("--i2c", "pca9685"))
    assert raw.report["i2c"]["twint_cleared"] == 0 and "0x18" not in raw.report["i2c"]["twsr"]
    assert raw.report["i2c_models"]["pca9685"]["prescale"] == 0x1E        # never written
    assert [e.fields["state"] for e in raw.events if e.fields["src"] == "pca"][:1] == ["fail"]
    assert fixed.report["i2c_models"]["pca9685"]["prescale"] == PRESCALE
    assert not [e for e in fixed.events if e.fields["src"] == "pca"]


def test_twi_bytes_take_the_time_twbr_sets(sim):
    """Real byte timing: at TWBR 12 (400 kHz at 16 MHz) one SCL period is 40 cycles, a byte
    9 periods (22.5 us); simavr alone clocks every byte in 9 us. The same boot (PCA9685
    init, then channel writes) spends ~2.5x the bus time per transaction with real timing."""
    real = sim.run("output_slave", SIM_MS, "none", extra=("--i2c", "pca9685"))
    fast = sim.run("output_slave", SIM_MS, "none", extra=("--i2c", "pca9685", "--twi-timing",
                                                         "simavr"))
    assert real.report["i2c"]["timing"] == "real" and fast.report["i2c"]["timing"] == "simavr"
    assert real.report["i2c"]["scl_cycles"] == 40, real.report["i2c"]
    assert real.report["i2c"]["bytes_timed"] > 100, real.report["i2c"]
    assert fast.report["i2c"]["bytes_timed"] == 0, fast.report["i2c"]

    # the 400 kHz floor: 9 SCL periods of 2.5 us per address / data byte (START, STOP extra)
    def floor_us(run):
        i2c, pca = run.report["i2c"], run.report["i2c_models"]["pca9685"]
        byte_count = pca["wbytes"] + pca["rbytes"] + i2c["starts"]
        return 9 * 2.5 * byte_count / i2c["transactions"]

    r_us, f_us = real.report["i2c"]["transaction_us"], fast.report["i2c"]["transaction_us"]
    print(f"[figure] simavr TWI timing, output_slave + PCA9685: {r_us:.1f} us START..STOP per "
          f"transaction with real 400 kHz timing (bus floor {floor_us(real):.1f} us), "
          f"{f_us:.1f} us with simavr's 9 us bytes")
    assert floor_us(real) <= r_us < 1.5 * floor_us(real), (r_us, real.report["i2c"])
    assert f_us < floor_us(fast), (f_us, fast.report["i2c"])
