"""Flight control core: pure math (no I/O, no clocks, never imports vehicle_sim).

Public API: `make_controller`, `CONTROLLER_NAMES`, `AirframeModel`, `Mixer`, `Controller`,
`control_tick` (controller → mixer → controller, one tick), `attitude_tick` (the same on an
`AttitudeTarget`: the inner loop alone), and the boundary types in `types`.
"""

from .airframe import AirframeModel, ConfigError
from .base import Controller
from .chain import attitude_tick, control_tick
from .mixer import Mixer
from .registry import CONTROLLER_NAMES, make_controller

__all__ = ["AirframeModel", "ConfigError", "Controller", "Mixer", "CONTROLLER_NAMES",
           "attitude_tick", "control_tick", "make_controller"]
