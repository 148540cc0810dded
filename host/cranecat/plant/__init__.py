"""cranecat.plant — the simulated crane (hydraulics, tilt) and what its sensors see.

The slaves themselves are the firmware, built for the host (cranecat.emu.firmware_lib).
"""
from .crane import CHANNELS, CranePlant, valve_velocity
from .devices import SensorPhysics
from .params import PlantParams, PlantParamsError, ValveParams
from .tilt import HandWaveTilt, SineTilt

__all__ = ["CHANNELS", "CranePlant", "HandWaveTilt", "PlantParams", "PlantParamsError", "SensorPhysics",
           "SineTilt", "ValveParams", "valve_velocity"]
