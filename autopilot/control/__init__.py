"""Flight control core: pure math (no I/O, no clocks, never imports vehicle_sim).

Public API: `make_controller`, `CONTROLLER_NAMES`, `AirframeModel`, `Mixer`, `Controller`,
`control_tick` (controller → mixer → controller, one tick), and the boundary types in `types`.
"""

from .airframe import AirframeModel, ConfigError
from .base import Controller
from .chain import control_tick
from .mixer import Mixer
from .registry import CONTROLLER_NAMES, make_controller

__all__ = ["AirframeModel", "ConfigError", "Controller", "Mixer", "CONTROLLER_NAMES",
           "control_tick", "make_controller"]
