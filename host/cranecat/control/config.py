"""Controller configuration: one TOML file holds every gain and limit, validated on load."""
from __future__ import annotations

from cranecat.errors import InputError
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from cranecat.pdo.servo import COUNT_MAX, COUNT_MIN
from cranecat.tomlreader import TomlReader
from cranecat.valve import JOINT_VALVES, ValveParams, read_valve

CONTROLLERS = ("seed", "cranecat")
JOYSTICK_AXES = ("left_x", "left_y", "right_x", "right_y")
SERVO_MAPPED = ("slew", "jib", "rotator", "boom", "telescope")


class ConfigError(InputError, ValueError):
    """Invalid controller configuration; the message names the file and the key."""


@dataclass(frozen=True)
class JoystickConfig:
    deadband: float
    calibration: dict[str, tuple[float, float, float]]   # axis -> (min, neutral, max)
    cartesian_speed: float


@dataclass(frozen=True)
class ServoConfig:
    mapping: dict[str, tuple[float, float, float, float]]  # valve -> (end_pos, start_pos, start_neg, end_neg)
    claw_neutral: int
    telescope_button_neutral: int
    button_step: int
    idle: tuple[int, ...]


@dataclass(frozen=True)
class SeedGains:
    kp: tuple[float, ...]         # per joint q1..q3
    ki: tuple[float, ...]
    kd: tuple[float, ...]
    integral_limit: float
    telescope_max_velocity: float
    k_out: float
    k_in: float
    tilt_on_deg: float
    tilt_max_deg: float
    stale_cycles: int


@dataclass(frozen=True)
class CranecatGains:
    kp: tuple[float, ...]
    ki: tuple[float, ...]
    integral_limit: tuple[float, ...]
    velocity_limit: tuple[float, ...]
    preview_s: float
    reach_ratio: float
    telescope_rate_limit: float
    telescope_margin: float
    valves: dict[str, ValveParams]
    deadband_fraction: float
    blend_velocity: tuple[float, ...]
    adapt: bool
    adapt_range: tuple[float, float]
    adapt_travel_ratio: float
    adapt_floor: tuple[float, ...]
    adapt_shrink_per_s: float
    adapt_grow_per_s: float
    identify: bool
    identify_start: float
    identify_range: tuple[float, float]
    identify_rate: float
    identify_filter_s: float
    nominal_servo_lag_s: float
    nominal_flow_lag_s: float
    nominal_flow_lag_q4_gain: float
    gain_estimate: bool
    gain_lag_s: float
    gain_filter_s: float
    gain_threshold: tuple[float, ...]
    gain_rate_per_s: float
    gain_range: tuple[float, float]
    tilt_limit_deg: float
    lead_s: float
    stale_timeout_s: float
    tof_timeout_s: float
    ride_through_cycles: int
    tof_alpha: float
    tof_beta: float


@dataclass(frozen=True)
class ControlConfig:
    controller: str
    joystick: JoystickConfig
    workspace: tuple[tuple[float, float], ...]
    joint_limits: tuple[tuple[float, float], ...]
    servo: ServoConfig
    r2a: tuple[float, float, float]
    path_speed: float
    seed: SeedGains | None
    cranecat: CranecatGains | None
    source: str

    @classmethod
    def load(cls, path: str | Path | None, controller: str | None = None) -> "ControlConfig":
        """Load a config file; None = the packaged `<controller>.toml`."""
        if path is None:
            if controller not in CONTROLLERS:
                raise ConfigError(f"unknown controller {controller!r}; choose one of {CONTROLLERS}")
            source = f"{controller}.toml"
            text = resources.files("cranecat.control").joinpath(source).read_text()
        else:
            source = str(path)
            try:
                text = Path(path).read_text()
            except OSError as exc:
                raise ConfigError(f"{path}: cannot read config ({exc.strerror})") from exc
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{source}: not valid TOML ({exc})") from exc
        config = cls.from_dict(data, source)
        if controller is not None and config.controller != controller:
            raise ConfigError(f"{source}: is a {config.controller!r} config, not for controller {controller!r}")
        return config

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> "ControlConfig":
        r = TomlReader(data, source, ConfigError)
        kind = data.get("controller")
        r.mark("controller")
        if kind not in CONTROLLERS:
            raise ConfigError(f"{source}: controller must be one of {CONTROLLERS}, got {kind!r}")
        calibration = {}
        for axis in JOYSTICK_AXES:
            lo, neutral, hi = r.vector("joystick", axis, 3)
            if not lo < neutral < hi:
                raise ConfigError(f"{source}: joystick.{axis} needs min < neutral < max, got {[lo, neutral, hi]}")
            calibration[axis] = (lo, neutral, hi)
        joystick = JoystickConfig(
            deadband=r.number("joystick", "deadband", 0, 10000),
            calibration=calibration,
            cartesian_speed=r.number("joystick", "cartesian_speed", 0, 0.5),
        )
        mapping = {}
        for valve in SERVO_MAPPED:
            end_pos, start_pos, start_neg, end_neg = r.vector("servo", valve, 4)
            if not end_neg <= start_neg <= start_pos <= end_pos:
                raise ConfigError(f"{source}: servo.{valve} needs end_neg <= start_neg <= start_pos <= end_pos")
            mapping[valve] = (end_pos, start_pos, start_neg, end_neg)
        idle = r.vector("servo", "idle", 6)
        servo = ServoConfig(
            mapping=mapping,
            claw_neutral=int(r.number("servo", "claw_neutral", COUNT_MIN, COUNT_MAX)),
            telescope_button_neutral=int(r.number("servo", "telescope_button_neutral", COUNT_MIN, COUNT_MAX)),
            button_step=int(r.number("servo", "button_step", 0, 200)),
            idle=tuple(int(v) for v in idle),
        )
        for i, v in enumerate(idle):
            if not COUNT_MIN <= v <= COUNT_MAX:
                raise ConfigError(f"{source}: servo.idle[{i}] = {v} outside the servo range "
                                  f"[{COUNT_MIN}, {COUNT_MAX}] (esi/slaves.yaml)")
        workspace = tuple(r.pair("workspace", axis) for axis in ("x", "y", "z"))
        joint_limits = tuple(r.pair("joint_limits", f"q{i}") for i in range(1, 5))
        common = dict(
            controller=kind, joystick=joystick, workspace=workspace, joint_limits=joint_limits,
            servo=servo, r2a=tuple(r.vector("heave", "r2a", 3)),
            path_speed=r.number("path", "speed", 0, 0.5), source=source,
        )
        if kind == "seed":
            config = cls(seed=_seed_gains(r), cranecat=None, **common)
        else:
            config = cls(seed=None, cranecat=_cranecat_gains(r), **common)
        r.check_all_used()
        return config


def _gain_vector(r: TomlReader, section: str, key: str, n: int, lo: float, hi: float) -> tuple[float, ...]:
    values = r.vector(section, key, n)
    for i, v in enumerate(values):
        if not lo <= v <= hi:
            raise ConfigError(f"{r.source}: {section}.{key}[{i}] = {v} outside [{lo}, {hi}]")
    return tuple(values)


def _seed_gains(r: TomlReader) -> SeedGains:
    tilt_on = r.number("heave", "tilt_on_deg", 0, 45)
    tilt_max = r.number("heave", "tilt_max_deg", 0, 45)
    if tilt_on >= tilt_max:
        raise ConfigError(f"{r.source}: heave.tilt_on_deg must be below heave.tilt_max_deg")
    return SeedGains(
        kp=_gain_vector(r, "pid", "kp", 3, 0, 1000),
        ki=_gain_vector(r, "pid", "ki", 3, 0, 1000),
        kd=_gain_vector(r, "pid", "kd", 3, 0, 100),
        integral_limit=r.number("pid", "integral_limit", 0, 100),
        telescope_max_velocity=r.number("telescope", "max_velocity", 1e-4, 1),
        k_out=r.number("telescope", "k_out", 0, 100),
        k_in=r.number("telescope", "k_in", 0, 100),
        tilt_on_deg=tilt_on,
        tilt_max_deg=tilt_max,
        stale_cycles=int(r.number("sensors", "stale_cycles", 1, 100000)),
    )


def _cranecat_gains(r: TomlReader) -> CranecatGains:
    strategy = r.data.get("telescope", {}).get("strategy")
    r.mark("telescope.strategy")
    if strategy != "reach":
        raise ConfigError(f"{r.source}: telescope.strategy must be 'reach', got {strategy!r}")
    return CranecatGains(
        kp=_gain_vector(r, "loop", "kp", 4, 0, 200),
        ki=_gain_vector(r, "loop", "ki", 4, 0, 1000),
        integral_limit=_gain_vector(r, "loop", "integral_limit", 4, 0, 1),
        velocity_limit=_gain_vector(r, "loop", "velocity_limit", 4, 1e-4, 10),
        preview_s=r.number("loop", "preview_s", 0, 2),
        reach_ratio=r.number("telescope", "reach_ratio", 0.3, 1.0),
        telescope_rate_limit=r.number("telescope", "rate_limit", 1e-4, 1),
        telescope_margin=r.number("telescope", "soft_margin", 1e-4, 0.1),
        valves={name: read_valve(r, f"valve.{name}") for name in JOINT_VALVES},
        deadband_fraction=r.number("deadband_compensation", "fraction", 0, 1.5),
        blend_velocity=_gain_vector(r, "deadband_compensation", "blend_velocity", 4, 0, 1),
        adapt=r.flag("deadband_compensation", "adapt"),
        adapt_range=r.pair("deadband_compensation", "adapt_range"),
        adapt_travel_ratio=r.number("deadband_compensation", "adapt_travel_ratio", 1, 100),
        adapt_floor=_gain_vector(r, "deadband_compensation", "adapt_floor", 4, 0, 1),
        adapt_shrink_per_s=r.number("deadband_compensation", "adapt_shrink_per_s", 0, 100),
        adapt_grow_per_s=r.number("deadband_compensation", "adapt_grow_per_s", 0, 100),
        identify=r.flag("deadband_compensation", "identify"),
        identify_start=r.number("deadband_compensation", "identify_start", 0, 2),
        identify_range=r.pair("deadband_compensation", "identify_range"),
        identify_rate=r.number("deadband_compensation", "identify_rate", 0, 100),
        identify_filter_s=r.number("deadband_compensation", "identify_filter_s", 0.001, 10),
        nominal_servo_lag_s=r.number("valve_dynamics", "servo_lag_s", 0, 1),
        nominal_flow_lag_s=r.number("valve_dynamics", "flow_lag_s", 0, 2),
        nominal_flow_lag_q4_gain=r.number("valve_dynamics", "flow_lag_q4_gain", 0, 10),
        gain_estimate=r.flag("valve_gain", "estimate"),
        gain_lag_s=r.number("valve_gain", "lag_s", 0, 2),
        gain_filter_s=r.number("valve_gain", "filter_s", 0.001, 10),
        gain_threshold=_gain_vector(r, "valve_gain", "threshold", 4, 0, 100),
        gain_rate_per_s=r.number("valve_gain", "rate_per_s", 0, 100),
        gain_range=r.pair("valve_gain", "range"),
        tilt_limit_deg=r.number("heave", "tilt_limit_deg", 0, 45),
        lead_s=r.number("heave", "lead_s", 0, 1),
        stale_timeout_s=r.number("sensors", "stale_timeout_s", 0.001, 10),
        tof_timeout_s=r.number("sensors", "tof_timeout_s", 0.001, 10),
        ride_through_cycles=r.choice("sensors", "ride_through_cycles", (0, 1, 2)),
        tof_alpha=r.number("sensors", "tof_alpha", 0, 1),
        tof_beta=r.number("sensors", "tof_beta", 0, 1),
    )
