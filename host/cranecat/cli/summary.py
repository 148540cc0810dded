"""The one summary layout `cranecat sim`, `run` and `demo` print, and the bus-fault verdict.

    cranecat controller, scenario heave, 6001 cycles at 10 ms (60.0 s), in-process simulation
      task error (ground frame, true tool point): rms 1.23 mm, max 4.56 mm over 5000 cycles
      tracking error (reference - measured, Auto): n/a (no Auto cycles)
      bus: cycles 6001, WKC errors 0, lost frames 0, frames later than one period 0
      bus: round trip (us): ...
      wrote out/sim/heave_cranecat.csv
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from cranecat.errors import BusFault

#: Default for --max-bus-errors: cycles with a wrong working counter (lost frames included)
#: a session may have and still exit 0. A loaded host loses the odd frame (Auto rides through one); more is a bus fault.
DEFAULT_MAX_BUS_ERRORS = 10
#: Fewer cycles than this give no error figure: the cycle entering Auto anchors the reference
#: at the measured point, so one or two samples would print a meaningless 0.00 mm.
MIN_ERROR_SAMPLES = 10


def error_line(label: str, stats: dict | None, what_missing: str) -> str:
    """'label: rms 1.23 mm, max 4.56 mm over N cycles', or 'label: n/a (...)' with no samples."""
    samples = (stats or {}).get("samples") or 0
    rms = ((stats or {}).get("rms_m") or {}).get("overall")
    worst = ((stats or {}).get("max_m") or {}).get("overall")
    if not samples or rms is None or worst is None or not (math.isfinite(rms) and math.isfinite(worst)):
        return f"  {label}: n/a ({what_missing})"
    if samples < MIN_ERROR_SAMPLES:
        return f"  {label}: n/a (only {samples} cycle{'s' if samples > 1 else ''}, fewer than {MIN_ERROR_SAMPLES})"
    return f"  {label}: rms {rms * 1000:.2f} mm, max {worst * 1000:.2f} mm over {samples} cycles"


def print_summary(summary: dict, *, transport: str, basis: str, bus=None,
                  events: Iterable[str] = (), files: Sequence[Path | str] = ()) -> None:
    """Print a session summary (cranecat.sim.log.summary) in the one layout."""
    dt_ms = summary["dt"] * 1000
    print(f"{summary['controller']} controller, scenario {summary['scenario']}, {summary['cycles']} cycles "
          f"at {dt_ms:g} ms ({summary['duration_s']:.1f} s), {transport}")
    print(error_line(f"task error (ground frame, {basis})", summary.get("task_error"),
                     "the run ended before the scenario's task started"))
    print(error_line("tracking error (reference - measured, Auto)", summary.get("tracking_error"),
                     "no Auto cycles"))
    if bus is not None:
        for line in bus.lines():
            print(f"  bus: {line}")
    for event in events:
        print(f"  event: {event}")
    for f in files:
        print(f"  wrote {f}")


def check_bus_faults(bus, limit: int) -> None:
    """BusFault (exit 3) when more than `limit` cycles had a wrong working counter."""
    if bus is not None and bus.wkc_errors > limit:
        raise BusFault(f"{bus.wkc_errors} WKC errors ({bus.lost_frames} lost frames) in {bus.cycles} "
                       f"cycles: more than --max-bus-errors {limit}")


def finite(value):
    """JSON has no NaN: null instead (for summary.json and --json)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value
