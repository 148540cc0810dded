"""Structured plant perturbations for robustness sweeps: parameter groups at +-fraction.

`PlantParams.perturbed()` scales every magnitude independently (random or random corners);
here each *group* of physically related magnitudes moves together, so 2^k corners of k groups
cover the combinations that matter (e.g. slow hydraulics with a smaller valve deadband than
the controller's model: more loop lag while the deadband jump over-compensates).
"""
from __future__ import annotations

import itertools
from dataclasses import replace

from cranecat.plant import PlantParams

# Group -> valve fields scaled (valves), plant fields scaled (top level), sensor fields scaled.
GROUPS = {
    "lag": ((), ("servo_time_constant_s", "flow_time_constant_s", "flow_time_constant_q4_gain"), ()),
    "deadband": (("deadband_pos", "deadband_neg", "deadband_shift_q4"), (), ()),
    "span": (("span_pos", "span_neg"), (), ()),
    "vmax": (("vmax_pos", "vmax_neg", "vmax_q4_drop"), (), ()),
    "exponent": (("exponent",), (), ()),
    "sensors": ((), (), ("tof_noise_mm", "tof_period_s", "accel_noise_deg", "gyro_noise_dps", "gyro_bias_dps")),
}


def group_perturbed(base: PlantParams, signs: dict[str, int], fraction: float = 0.3) -> PlantParams:
    """Copy of `base` with each group in `signs` scaled by 1 + sign * fraction (sign -1, 0, +1)."""
    valve_scale: dict[str, float] = {}
    plant_scale: dict[str, float] = {}
    sensor_scale: dict[str, float] = {}
    for group, sign in signs.items():
        valves, plant, sensors = GROUPS[group]
        factor = 1.0 + sign * fraction
        valve_scale.update(dict.fromkeys(valves, factor))
        plant_scale.update(dict.fromkeys(plant, factor))
        sensor_scale.update(dict.fromkeys(sensors, factor))
    scaled_valves = {name: replace(v, **{f: getattr(v, f) * s for f, s in valve_scale.items()})
                     for name, v in base.valves.items()}
    label = ", ".join(f"{g}{'+' if s > 0 else '-' if s < 0 else '0'}" for g, s in signs.items())
    return replace(
        base,
        valves=scaled_valves,
        sensors=replace(base.sensors, **{f: getattr(base.sensors, f) * s for f, s in sensor_scale.items()}),
        source=f"{base.source} groups({label}, ±{fraction:.0%})",
        **{f: getattr(base, f) * s for f, s in plant_scale.items()},
    )


def group_corners(base: PlantParams, fraction: float = 0.3, groups=tuple(GROUPS)):
    """All 2^k corners of the groups: [(label, plant)]."""
    out = []
    for signs in itertools.product((-1, 1), repeat=len(groups)):
        choice = dict(zip(groups, signs))
        label = "".join("+" if s > 0 else "-" for s in signs)
        out.append((label, group_perturbed(base, choice, fraction)))
    return out
