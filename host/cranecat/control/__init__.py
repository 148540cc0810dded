"""cranecat.control — modes, joystick, seed and cranecat Cartesian controllers."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .base import AUTO, IDLE, MANUAL, ControlOutput, Controller, select_mode
from .config import CONTROLLERS, ConfigError, ControlConfig
from .cranecat_controller import CranecatController
from .joystick import OperatorInput, raw_for
from .seed_controller import SeedController

_CLASSES: dict[str, Callable[..., Controller]] = {"seed": SeedController, "cranecat": CranecatController}


def make_controller(name: str, config: str | Path | ControlConfig | None = None, dt: float = 0.01) -> Controller:
    """Controller `name` with its packaged config, a config file, or a loaded ControlConfig."""
    if name not in _CLASSES:
        raise ConfigError(f"unknown controller {name!r}; choose one of {CONTROLLERS}")
    if not isinstance(config, ControlConfig):
        config = ControlConfig.load(config, name)
    return _CLASSES[name](config, dt=dt)


__all__ = ["AUTO", "CONTROLLERS", "ConfigError", "ControlConfig", "ControlOutput", "Controller",
           "CranecatController", "IDLE", "MANUAL", "OperatorInput", "SeedController",
           "make_controller", "raw_for", "select_mode"]
