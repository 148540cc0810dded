"""The operator's control box on the crane's bus (seed-facts §2): EL3255 joysticks and
EK1818 selectors/buttons in, the two lamps out. Signal -> field mapping from
esi/segment.yaml (generated_segment.SIGNALS).

Lost wire: a joystick channel whose EL3255 status says error / underrange / overrange, or
whose terminal did not answer this cycle, reads raw = 0 — the seed's lost-wire value, so
its deflection is 0 — and Auto is not selectable while any wire is lost. A coupler that did
not answer gives no selector at all (Idle). Lamps: red while either selector is on, green
otherwise; both off when the loop stops.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from cranecat.control.joystick import OperatorInput

AXES = ("left_x", "left_y", "right_x", "right_y")
SWITCHES = ("auto_selector", "manual_selector", "button_right_front", "button_left_front",
            "button_left", "button_right")
BUTTONS = ("button_right_front", "button_left_front", "button_left", "button_right")


@dataclass(frozen=True)
class BoxReading:
    manual: bool = False
    auto: bool = False                    # Auto selected and no wire lost
    auto_switch: bool = False             # the Auto selector as switched
    joystick_raw: tuple[int, int, int, int] = (0, 0, 0, 0)
    buttons: tuple[bool, bool, bool, bool] = (False, False, False, False)
    lost: tuple[str, ...] = AXES          # signals read as lost wires this cycle


class ControlBox:
    def __init__(self, layout=None):
        if layout is None:
            from cranecat.pdo import generated_segment as layout
        self.signals = layout.SIGNALS
        self.keys = tuple(sorted({s["position"] for s in self.signals.values()}))
        self.reading = BoxReading()
        self.lost_cycles = 0              # cycles with at least one lost wire

    def update(self, inputs: dict) -> BoxReading:
        """Decoded input records by position key (None: no valid data this cycle)."""
        raw, lost = [], []
        for axis in AXES:
            sig = self.signals[axis]
            record = inputs.get(sig["position"])
            if record is None or any(record[bit] for bit in sig["lost_when"]):
                raw.append(0)
                lost.append(axis)
            else:
                raw.append(int(record[sig["field"]]))
        switch = {}
        for name in SWITCHES:
            sig = self.signals[name]
            record = inputs.get(sig["position"])
            if record is None:
                lost.append(name)
            switch[name] = bool(record[sig["field"]]) if record is not None else False
        auto = switch["auto_selector"] and not lost
        self.reading = BoxReading(manual=switch["manual_selector"], auto=auto,
                                  auto_switch=switch["auto_selector"], joystick_raw=(raw[0], raw[1], raw[2], raw[3]),
                                  buttons=(switch[BUTTONS[0]], switch[BUTTONS[1]], switch[BUTTONS[2]],
                                           switch[BUTTONS[3]]), lost=tuple(lost))
        self.lost_cycles += bool(lost)
        return self.reading

    def operator(self, base: OperatorInput) -> OperatorInput:
        """`base` (the HMI switches: path, start path, heave) with the box's hands on it."""
        r = self.reading
        return replace(base, manual=r.manual, auto=r.auto, joystick_raw=r.joystick_raw,
                       **dict(zip(BUTTONS, r.buttons)))

    def lamp_outputs(self, on: bool = True) -> dict[str, dict]:
        """Output records per position: red while either selector is on, green otherwise."""
        r = self.reading
        red = on and (r.manual or r.auto_switch)
        values = {"lamp_red": red, "lamp_green": on and not red}
        out: dict[str, dict] = {}
        for name, value in values.items():
            sig = self.signals[name]
            out.setdefault(sig["position"], {})[sig["field"]] = value
        return out
