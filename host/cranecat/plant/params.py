"""Plant parameters: loaded from TOML, validated, and perturbable for robustness tests."""
from __future__ import annotations


from cranecat.errors import InputError
import math
import random
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path

JOINT_VALVES = ("slew", "boom", "jib", "telescope")   # valves that drive q1, q2, q3, q4


class PlantParamsError(InputError, ValueError):
    """Invalid plant parameter file; the message names the file and the key."""


@dataclass(frozen=True)
class ValveParams:
    sign: int
    centre: float
    deadband_pos: float
    deadband_neg: float
    span_pos: float
    span_neg: float
    exponent: float
    vmax_pos: float
    vmax_neg: float
    vmax_q4_drop: float
    deadband_shift_q4: float
    hoist_side: int

    # Discrete choices and the absolute spool centre are not magnitudes: perturbing them by
    # 30 % would not describe a crane (350 counts * 1.3 is outside the servo range).
    NOT_PERTURBED = ("sign", "hoist_side", "centre")


@dataclass(frozen=True)
class SensorParams:
    encoder_bits: int
    tof_noise_mm: float
    tof_period_s: float
    accel_noise_deg: float
    gyro_noise_dps: float
    gyro_bias_dps: float

    NOT_PERTURBED = ("encoder_bits",)


@dataclass(frozen=True)
class PlantParams:
    servo_time_constant_s: float
    servo_rate_counts_per_s: float
    flow_time_constant_s: float
    flow_time_constant_q4_gain: float
    valves: dict[str, ValveParams]
    stops: tuple[tuple[float, float], ...]
    initial_q: tuple[float, float, float, float]
    sensors: SensorParams
    source: str = field(default="<defaults>", compare=False)

    @classmethod
    def load(cls, path: str | Path | None) -> "PlantParams":
        """Read a plant TOML file; None loads the packaged default_plant.toml."""
        if path is None:
            text = resources.files("cranecat.plant").joinpath("default_plant.toml").read_text()
            source = "default_plant.toml"
        else:
            try:
                text = Path(path).read_text()
            except OSError as exc:
                raise PlantParamsError(f"{path}: cannot read plant file ({exc.strerror})") from exc
            source = str(path)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise PlantParamsError(f"{source}: not valid TOML ({exc})") from exc
        return cls.from_dict(data, source)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> "PlantParams":
        reader = TomlReader(data, source, PlantParamsError)
        valves = {name: read_valve(reader, f"valve.{name}") for name in JOINT_VALVES}
        stops = []
        for joint in ("q1", "q2", "q3", "q4"):
            lo, hi = reader.pair("stops", joint)
            stops.append((lo, hi))
        initial = reader.vector("initial", "q", 4)
        for i, (lo, hi) in enumerate(stops):
            if not lo <= initial[i] <= hi:
                raise PlantParamsError(f"{source}: initial.q[{i}] = {initial[i]} outside stops [{lo}, {hi}]")
        sensors = SensorParams(
            encoder_bits=int(reader.number("sensors", "encoder_bits", 8, 16)),
            tof_noise_mm=reader.number("sensors", "tof_noise_mm", 0, 20),
            tof_period_s=reader.number("sensors", "tof_period_s", 0.001, 1),
            accel_noise_deg=reader.number("sensors", "accel_noise_deg", 0, 10),
            gyro_noise_dps=reader.number("sensors", "gyro_noise_dps", 0, 10),
            gyro_bias_dps=reader.number("sensors", "gyro_bias_dps", -10, 10),
        )
        params = cls(
            servo_time_constant_s=reader.number("servo", "time_constant_s", 0, 1),
            servo_rate_counts_per_s=reader.number("servo", "rate_counts_per_s", 10, 1e6),
            flow_time_constant_s=reader.number("hydraulics", "flow_time_constant_s", 0, 2),
            flow_time_constant_q4_gain=reader.number("hydraulics", "flow_time_constant_q4_gain", 0, 10),
            valves=valves,
            stops=tuple(stops),
            initial_q=tuple(initial),
            sensors=sensors,
            source=source,
        )
        reader.check_all_used()
        return params

    def perturbed(self, seed: int, fraction: float = 0.3, extremes: bool = False) -> "PlantParams":
        """Copy with every magnitude scaled by an independent factor in [1-fraction, 1+fraction]
        (`extremes`: exactly 1-fraction or 1+fraction, the corners of that box).

        Signs, discrete choices, spool centres, end stops and the initial pose stay; the
        deadband *offsets* around the centre are scaled, which is what a different valve is.
        """
        rng = random.Random(seed)

        def scale(value: float) -> float:
            if extremes:
                return value * (1.0 + rng.choice((-fraction, fraction)))
            return value * (1.0 + rng.uniform(-fraction, fraction))

        def scaled_dataclass(obj):
            changes = {}
            for f in fields(obj):
                if f.name in obj.NOT_PERTURBED:
                    continue
                changes[f.name] = scale(getattr(obj, f.name))
            return replace(obj, **changes)

        valves = {name: scaled_dataclass(v) for name, v in self.valves.items()}
        return replace(
            self,
            servo_time_constant_s=scale(self.servo_time_constant_s),
            servo_rate_counts_per_s=scale(self.servo_rate_counts_per_s),
            flow_time_constant_s=scale(self.flow_time_constant_s),
            flow_time_constant_q4_gain=scale(self.flow_time_constant_q4_gain),
            valves=valves,
            sensors=scaled_dataclass(self.sensors),
            source=f"{self.source} perturbed(seed={seed}, ±{fraction:.0%}{', extremes' if extremes else ''})",
        )

    def with_initial(self, q: tuple[float, float, float, float]) -> "PlantParams":
        return replace(self, initial_q=tuple(float(v) for v in q))

    def to_toml(self) -> str:
        """Serialise back to the file format (used to write perturbed plants for --plant)."""
        lines = [
            "[servo]",
            f"time_constant_s = {self.servo_time_constant_s!r}",
            f"rate_counts_per_s = {self.servo_rate_counts_per_s!r}",
            "",
            "[hydraulics]",
            f"flow_time_constant_s = {self.flow_time_constant_s!r}",
            f"flow_time_constant_q4_gain = {self.flow_time_constant_q4_gain!r}",
        ]
        for name, valve in self.valves.items():
            lines += ["", f"[valve.{name}]"]
            lines += [f"{f.name} = {getattr(valve, f.name)!r}" for f in fields(valve)]
        lines += ["", "[stops]"]
        lines += [f"q{i + 1} = [{lo!r}, {hi!r}]" for i, (lo, hi) in enumerate(self.stops)]
        lines += ["", "[initial]", f"q = [{', '.join(repr(v) for v in self.initial_q)}]", "", "[sensors]"]
        lines += [f"{f.name} = {getattr(self.sensors, f.name)!r}" for f in fields(self.sensors)]
        return "\n".join(lines) + "\n"


def read_valve(reader: "TomlReader", section: str) -> ValveParams:
    """A [valve.NAME] table; shared by the plant and the controller's inverse valve model."""
    return ValveParams(
        sign=reader.choice(section, "sign", (-1, 1)),
        centre=reader.number(section, "centre", 250, 450),
        deadband_pos=reader.number(section, "deadband_pos", 0, 100),
        deadband_neg=reader.number(section, "deadband_neg", 0, 100),
        span_pos=reader.number(section, "span_pos", 1, 200),
        span_neg=reader.number(section, "span_neg", 1, 200),
        exponent=reader.number(section, "exponent", 0.5, 4),
        vmax_pos=reader.number(section, "vmax_pos", 1e-4, 10),
        vmax_neg=reader.number(section, "vmax_neg", 1e-4, 10),
        vmax_q4_drop=reader.number(section, "vmax_q4_drop", 0, 0.9),
        deadband_shift_q4=reader.number(section, "deadband_shift_q4", -50, 50),
        hoist_side=reader.choice(section, "hoist_side", (-1, 0, 1)),
    )


class TomlReader:
    """Typed access to a parsed TOML document; errors name the file and the key."""

    def __init__(self, data: dict, source: str, error: type[ValueError] = ValueError):
        self.data = data
        self.source = source
        self.error = error
        self.used: set[str] = set()

    def mark(self, dotted: str) -> None:
        """Record a key read directly from `data` (so check_all_used accepts it)."""
        self.used.add(dotted)

    def check_all_used(self) -> None:
        """Reject keys nobody read: a typo in a gain must not silently fall back to nothing."""
        unknown = sorted(k for k in _leaf_keys(self.data) if k not in self.used)
        if unknown:
            raise self.error(f"{self.source}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}")

    def flag(self, section: str, key: str) -> bool:
        value = self._get(section, key)
        if not isinstance(value, bool):
            raise self.error(f"{self.source}: {section}.{key} must be true or false, got {value!r}")
        return value

    def _get(self, section: str, key: str):
        node = self.data
        for part in section.split("."):
            if not isinstance(node, dict) or part not in node:
                raise self.error(f"{self.source}: missing section [{section}]")
            node = node[part]
        if key not in node:
            raise self.error(f"{self.source}: missing key {section}.{key}")
        self.used.add(f"{section}.{key}")
        return node[key]

    def number(self, section: str, key: str, lo: float, hi: float) -> float:
        value = self._get(section, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(f"{self.source}: {section}.{key} must be a number, got {value!r}")
        if not lo <= value <= hi:
            raise self.error(f"{self.source}: {section}.{key} = {value} outside [{lo}, {hi}]")
        return float(value)

    def choice(self, section: str, key: str, allowed: tuple[int, ...]) -> int:
        value = self._get(section, key)
        if isinstance(value, bool) or value not in allowed:
            raise self.error(f"{self.source}: {section}.{key} must be one of {allowed}, got {value!r}")
        return int(value)

    def vector(self, section: str, key: str, length: int) -> list[float]:
        value = self._get(section, key)
        if (not isinstance(value, list) or len(value) != length
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise self.error(f"{self.source}: {section}.{key} must be a list of {length} numbers")
        return [float(v) for v in value]

    def pair(self, section: str, key: str) -> tuple[float, float]:
        lo, hi = self.vector(section, key, 2)
        if lo >= hi:
            raise self.error(f"{self.source}: {section}.{key} needs min < max, got [{lo}, {hi}]")
        return lo, hi


def _leaf_keys(data: dict, prefix: str = ""):
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _leaf_keys(value, dotted + ".")
        else:
            yield dotted
