"""Plant parameters: loaded from TOML, validated, and perturbable for robustness tests."""
from __future__ import annotations


from cranecat.errors import InputError
from cranecat.tomlreader import TomlReader
from cranecat.valve import JOINT_VALVES, ValveParams, read_valve
import random
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path



class PlantParamsError(InputError, ValueError):
    """Invalid plant parameter file; the message names the file and the key."""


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
    initial_q: tuple[float, ...]          # q1..q4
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


