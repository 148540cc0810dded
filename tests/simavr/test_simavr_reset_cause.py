"""The watchdog-reset event of the REAL images behind each bootloader's hand-over.

The harness resets the core as the watchdog does (``--at MS:wdreset``: MCUSR = WDRF) and
then leaves MCUSR, r2 and the last flash word as the bootloader would (``--boot``):

* no bootloader (ISP-flashed): MCUSR keeps WDRF -> one EVT ``src=watchdog state=fail``;
* Optiboot >= 4.6: MCUSR cleared, the flags in r2 -> the same event;
* stock Uno Optiboot 4.4 and the Mega's stk500v2: MCUSR cleared, nothing passed (r2 holds
  a WDRF pattern the application left) -> no event: the firmware must not trust r2 there
  (the documented limitation, docs/firmware-apps.md).

A power-on (PORF) never reports a watchdog reset.
"""
from __future__ import annotations

import pytest

SIM_MS = 1200
RESET_MS = 400


def _watchdog_events(run):
    return [e for e in run.events if e.fields["src"] == "watchdog"]


@pytest.mark.parametrize("env", ["input_slave", "output_slave"])
@pytest.mark.parametrize("boot,reported", [("none", True), ("optiboot", True),
                                           ("optiboot44", False), ("stk500v2", False)])
def test_watchdog_reset_event_as_the_bootloader_hands_over(sim, env, boot, reported):
    run = sim.run(env, SIM_MS, "none", at=(f"{RESET_MS}:wdreset",), extra=("--boot", boot))
    rep = run.report
    assert rep["stop"] == "time" and rep["resets"] == 1, run.explain()
    assert rep["boot_handovers"] == (0 if boot == "none" else 2), rep["boot_handovers"]
    ev = _watchdog_events(run)
    if reported:
        assert [e.fields["state"] for e in ev] == ["fail"], (boot, [e.raw for e in ev])
        # sent by the rebooted firmware, early in its setup()
        assert ev[0].ms < 100, ev[0].raw
    else:
        assert ev == [], (boot, [e.raw for e in ev])


@pytest.mark.parametrize("env", ["input_slave", "output_slave"])
@pytest.mark.parametrize("boot", ["optiboot", "optiboot44", "stk500v2"])
def test_power_on_is_not_a_watchdog_reset(sim, env, boot):
    run = sim.run(env, 600, "none", extra=("--boot", boot))
    assert run.report["resets"] == 0, run.explain()
    assert _watchdog_events(run) == [], [e.raw for e in _watchdog_events(run)]
